"""The director node: the in-process session over the bus (cues + director + planner -> ``plan``)."""

from __future__ import annotations

import bisect
import collections
import dataclasses
import math
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ..stages import InstructorSource
from .common import DT, Heartbeat, Peers, _now


class BusSource(InstructorSource):
    """A session cue source that reads the ``instructor`` and ``clock`` topics.

    Lockstep (``lockstep=True``): ``poll(t)`` waits until the sensors' clock has reached ``t``
    and every frame it announced has arrived, then returns the frames of the ticks up to ``t``,
    oldest first; a sensors node that restarts is re-based so session time keeps going.
    Live: ``poll(t)`` returns what arrived since the last call, stamped ``t``, and the session
    paces itself to the wall clock.  Malformed frames are counted in ``stats`` and dropped.
    """

    provides_cues = False

    def __init__(self, bus, *, lockstep: bool = True, duration: float | None = None, wait_s: float = 5.0,
                 name: str = "zenoh"):
        self.lockstep = lockstep
        self.live = not lockstep
        self.duration = duration
        self.wait_s = float(wait_s)
        self.name = name
        self.scenario = None
        self.stats = collections.Counter()
        self._cv = threading.Condition()
        self._frames: collections.deque = collections.deque()
        self._clock: dict[str, dict] = {}   # run -> latest clock
        self._seen: dict[str, int] = {}     # run -> highest frame seq received
        self._offset: dict[str, float] = {}  # run -> session time - sensors time
        self._exp: dict[str, tuple[list, list]] = {}  # run -> (clock times, expected shot)
        self._run: str | None = None
        self._expected = None
        self._t = 0.0
        self.polled = False
        self.ended = False
        self.last_sent: float | None = None
        #: sensors publish -> director receipt (s), the latest few thousand frames
        self.latency: collections.deque = collections.deque(maxlen=5000)
        bus.subscribe("instructor", self._on_frame)
        bus.subscribe("clock", self._on_clock)

    # -- bus side
    def _on_frame(self, topic: str, msg: dict) -> None:
        from ...cues.state import InstructorState

        try:
            state = InstructorState.from_dict(msg)
            tp = float(msg.get("tp", state.t))
            seq = int(msg.get("seq", 0))
            run = str(msg.get("run", "?"))
        except (KeyError, TypeError, ValueError):
            self.stats["dropped_malformed"] += 1
            return
        sent = msg.get("sent")
        if isinstance(sent, (int, float)):
            self.latency.append(_now() - float(sent))
        with self._cv:
            self._frames.append((run, seq, tp, state, sent))
            self._seen[run] = max(self._seen.get(run, 0), seq)
            self.stats["received"] += 1
            self._cv.notify_all()

    def _on_clock(self, topic: str, msg: dict) -> None:
        try:
            t = float(msg["t"])
            run = str(msg.get("run", "?"))
            int(msg.get("seq", 0))
        except (KeyError, TypeError, ValueError):
            self.stats["dropped_malformed"] += 1
            return
        if not math.isfinite(t):
            self.stats["dropped_malformed"] += 1
            return
        with self._cv:
            prev = self._clock.get(run)
            if prev is None or t >= float(prev["t"]):
                self._clock[run] = msg
                exp = self._exp.setdefault(run, ([], []))
                exp[0].append(t)
                exp[1].append(msg.get("expected"))
            self._cv.notify_all()

    # -- session side
    def _current_run(self) -> str | None:
        """The run whose clock is newest; a new one is re-based onto the session clock."""
        if not self._clock:
            return None
        newest = max(self._clock, key=lambda r: float(self._clock[r].get("sent") or 0.0))
        if newest != self._run:
            if self._run is not None:
                first = min((tp for r, _, tp, _, _ in self._frames if r == newest), default=float(self._clock[newest]["t"]))
                self._offset[newest] = self._t - first
                self.stats["sensor_restarts"] += 1
            else:
                self._offset[newest] = 0.0
            self._run = newest
        return newest

    def poll(self, t: float):
        self.polled = True
        self._t = t
        with self._cv:
            if self.lockstep:
                deadline = time.monotonic() + self.wait_s
                while True:
                    run = self._current_run()
                    if run is not None:
                        c = self._clock[run]
                        off = self._offset.get(run, 0.0)
                        if c.get("end") and float(c["t"]) + off <= t + 1e-9:
                            self.ended = True
                        reached = float(c["t"]) + off >= t - 1e-9 or c.get("end")
                        if reached and self._seen.get(run, 0) >= int(c.get("seq", 0)):
                            break
                    left = deadline - time.monotonic()
                    if left <= 0:
                        self.stats["stalls"] += 1
                        break
                    self._cv.wait(min(left, 0.1))
                out = []
                keep = collections.deque()
                for item in self._frames:
                    r, seq, tp, state, sent = item
                    off = self._offset.get(r)
                    if r == self._run and tp + off <= t + 1e-9:
                        if off:
                            state = dataclasses.replace(state, t=state.t + off)
                        out.append((seq, state, sent))
                    elif r == self._run or off is None and r not in self._clock:
                        keep.append(item)
                    else:
                        self.stats["dropped_stale"] += 1
                self._frames = keep
                out.sort(key=lambda x: x[0])
                if self._run is not None:
                    ts, vals = self._exp.get(self._run, ([], []))
                    k = bisect.bisect_right(ts, t - self._offset.get(self._run, 0.0) + 1e-9) - 1
                    self._expected = vals[k] if k >= 0 else None
                    if k > 200:  # keep the history short
                        del ts[:k - 100], vals[:k - 100]
                if out and out[-1][2] is not None:
                    self.last_sent = out[-1][2]
                return [s for _, s, _ in out]
            out = [(s, sent) for _, _, _, s, sent in self._frames]
            self._frames.clear()
            run = self._current_run()
            if run is not None:
                self._expected = self._clock[run].get("expected")
            if out and out[-1][1] is not None:
                self.last_sent = out[-1][1]
            return [dataclasses.replace(s, t=t) for s, _ in out]

    def wait_first_clock(self, timeout: float | None = None, stop=None) -> dict | None:
        t0 = time.monotonic()
        with self._cv:
            while not self._clock:
                if (timeout is not None and time.monotonic() - t0 > timeout) or (stop is not None and stop()):
                    return None
                self._cv.wait(0.1)
            return dict(next(iter(self._clock.values())))

    def latency_ms(self) -> dict:
        """p50 / p95 of the sensors -> director frame latency, in ms (None before any frame)."""
        xs = np.asarray(self.latency, float) * 1000.0
        if not len(xs):
            return {"p50": None, "p95": None}
        return {"p50": round(float(np.percentile(xs, 50)), 3), "p95": round(float(np.percentile(xs, 95)), 3)}

    def truth(self, t: float):
        return None

    def expected(self, t: float):
        return self._expected

    def close(self) -> None:
        pass


class BusMonitor:
    """The session's monitor interface, on the bus: ``publish`` -> topics, ``controls`` <- ``control``."""

    TOPICS = {"tick": "tick", "shot": "shot", "cues": "cues", "tree": "tree", "event": "event"}
    #: the director has no camera: the session renders no preview frames for it (the monitor
    #: node draws its own, :class:`MonitorNode`)
    wants_frames = False

    def __init__(self, bus):
        self.bus = bus
        self._lock = threading.Lock()
        self._controls: list[dict] = []
        self.tree: dict | None = None
        self.stats = collections.Counter()
        bus.subscribe("control", self._on_control)

    def _on_control(self, topic: str, msg: dict) -> None:
        from ..monitor.server import parse_control

        try:
            c = parse_control(msg)
        except ValueError:
            self.stats["dropped_malformed"] += 1
            return
        with self._lock:
            self._controls.append(c)

    def publish(self, kind: str, data) -> None:
        topic = self.TOPICS.get(kind)
        if topic is None:
            return  # frames (the session sends none, see wants_frames)
        if kind == "tree":
            self.tree = data
        self.bus.publish(topic, data if isinstance(data, dict) else {"value": data})

    def controls(self) -> list:
        with self._lock:
            out, self._controls = self._controls, []
        return out


class PublishingPlanner:
    """Wraps a planner: each solution also goes out on ``plan`` for the robot node.

    ``shadow`` is the director's model of the robot (:class:`ShadowBackend`); ``commanded``
    returns the session's guarded stream once the take runs (its smoother is the commanded
    state the planner starts from, and whether it is stopped is the plan's ``hold``)::

        planner = PublishingPlanner(make_planner("mpc", kin), bus, source, shadow=backend)
        session = build_session(cfg, planner=planner, backend=backend, ...)
        planner.commanded = lambda: session.stream
    """

    def __init__(self, planner, bus, source: BusSource | None = None, *, shadow: "ShadowBackend | None" = None,
                 commanded=None):
        self.inner = planner
        self.bus = bus
        self.source = source
        self.shadow = shadow
        self.commanded = commanded or (lambda: None)
        self.seq = 0
        self.resyncs = 0
        self._last_src = None
        self.follows_horizon = bool(getattr(planner, "follows_horizon", True))
        from ..stages import planner_period

        self.period = planner_period(planner)

    def reset(self, q) -> None:
        self.inner.reset(q)

    #: live mode: the commanded state is re-synced to the measured robot when they differ this much (rad)
    resync_tol = 0.05

    def update(self, inp):
        inp = self._resync(inp)
        res = self.inner.update(inp)
        try:
            self.publish(inp.t, res, zoom=getattr(inp.request, "zoom", None))
        except Exception as err:  # the take goes on without the robot; its watchdog stops it
            print(f"director: plan not published: {err}", file=sys.stderr)
        return res

    def _resync(self, inp):
        """Live mode: when the robot stopped or restarted on its own, plan from where it really is."""
        shadow, stream = self.shadow, self.commanded()
        if shadow is None or stream is None or not shadow.use_remote or shadow.remote is None:
            return inp
        r = shadow.remote
        if _now() - r["received"] > 0.5 or np.max(np.abs(r["q"] - np.asarray(inp.q))) <= self.resync_tol:
            return inp
        try:
            stream.reset(r["q"], r["dq"])
            self.resyncs += 1
        except Exception:
            return inp
        return dataclasses.replace(inp, q=r["q"].copy(), dq=r["dq"].copy())

    def publish(self, t: float, res, zoom: float | None = None) -> None:
        if res is None or not (np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.dq))):
            return
        self.seq += 1
        stream = self.commanded()
        src_sent = None if self.source is None else self.source.last_sent
        if src_sent == self._last_src:
            src_sent = None  # no new frame since the previous plan: no sensors -> command latency
        else:
            self._last_src = src_sent
        msg = {
            "t": float(t), "seq": self.seq, "q": np.asarray(res.q, float).tolist(), "dq": np.asarray(res.dq, float).tolist(),
            "dt": float(res.dt), "status": res.status, "hold": bool(stream is not None and stream.stopped),
            "sent": _now(), "src_sent": src_sent,
        }
        if zoom is not None and math.isfinite(float(zoom)):
            msg["zoom"] = float(zoom)  # the shot's digital zoom, for camera previews
        # the whole horizon when the session's own (shadow) smoother follows it, so the robot does too
        traj = res.trajectory
        if traj is not None and len(traj) > 2 and self.follows_horizon:
            traj = np.asarray(traj, float)
            if np.all(np.isfinite(traj)):
                msg["trajectory"] = traj.tolist()
        self.bus.publish("plan", msg)


class ShadowBackend:
    """The director's model of the robot: the commanded state (exact, for lockstep), or in live
    mode the robot node's latest measured ``robot/state`` for the camera pose."""

    name = "shadow"

    def __init__(self, bus=None, use_remote: bool = False):
        from ...robot.backend import JointState

        self._JS = JointState
        self._q = np.zeros(7)
        self._dq = np.zeros(7)
        self._t = 0.0
        self.remote: dict | None = None
        self.use_remote = use_remote
        if bus is not None:
            bus.subscribe("robot/state", self._on_state)

    def _on_state(self, topic: str, msg: dict) -> None:
        try:
            q = np.asarray(msg["q"], float)
            dq = np.asarray(msg.get("dq", np.zeros(7)), float)
        except (KeyError, TypeError, ValueError):
            return
        if q.shape == (7,) and dq.shape == (7,) and np.all(np.isfinite(q)) and np.all(np.isfinite(dq)):
            self.remote = {"q": q, "dq": dq, "received": _now()}

    def start(self, q0) -> None:
        self._q = np.asarray(q0, float).copy()

    def command(self, q, dq) -> None:
        self._q, self._dq = q, dq
        self._t += DT

    def state(self):
        r = self.remote
        if self.use_remote and r is not None and _now() - r["received"] < 0.5:
            return self._JS(self._t, r["q"], r["dq"])
        return self._JS(self._t, np.asarray(self._q, float).copy(), np.asarray(self._dq, float).copy())

    def render(self, fov_deg: float = 60.0, width: int = 640, height: int = 360):
        return None

    def set_instructor(self, state) -> None:
        pass

    def stop(self) -> None:
        pass


class DirectorNode:
    """Cues + director + planner as a node: the in-process session over a :class:`BusSource`."""

    def __init__(self, bus, tree, *, out=None, lockstep: bool = True, duration: float | None = None,
                 planner: str = "mpc", watchdog=None, wait_s: float = 5.0, quiet: bool = False,
                 realtime_planner: bool | None = None):
        self.bus = bus
        self.tree = tree
        self.out = out
        self.lockstep = lockstep
        self.duration = duration
        self.planner_kind = planner
        self.watchdog = watchdog
        self.quiet = quiet
        self.realtime_planner = (not lockstep) if realtime_planner is None else realtime_planner
        self.source = BusSource(bus, lockstep=lockstep, duration=duration, wait_s=wait_s)
        self.monitor = BusMonitor(bus)
        self.heartbeat = Heartbeat(bus, "director", extra=self._hb)
        self.session = None
        self.publisher: PublishingPlanner | None = None
        self._tmp = None

    def _hb(self) -> dict:
        return {"ready": bool(self.source.polled), "lockstep": self.lockstep, "session_t": self.source._t}

    def build(self):
        from ...robot.kinematics import default_kinematics
        from ...planner.registry import make_planner
        from ..build import build_session
        from ..config import SessionConfig
        from ..watchdog import WatchdogConfig

        out = self.out
        if out is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="stargazer-director-")
            out = self._tmp.name
        cfg = SessionConfig(tree=str(self.tree), out=Path(out), backend="shadow", video=False, timeline=False,
                            progress=False, duration=self.duration, scenario_name=self.source.scenario,
                            watchdog=self.watchdog or WatchdogConfig())
        kin = default_kinematics()
        backend = ShadowBackend(self.bus, use_remote=not self.lockstep)
        planner = PublishingPlanner(make_planner(self.planner_kind, kin, realtime=self.realtime_planner), self.bus,
                                    self.source, shadow=backend)
        self.publisher = planner
        self.session = build_session(cfg, source=self.source, backend=backend, planner=planner,
                                     monitor=self.monitor)
        session = self.session
        planner.commanded = lambda: session.stream
        return self.session

    def run(self, stop: threading.Event | None = None):
        """Wait for the sensors (lockstep: to learn the take's duration), then run the session."""
        stop = stop or threading.Event()
        self.heartbeat.start()
        tree_beat = threading.Thread(target=self._republish_tree, args=(stop,), daemon=True)
        try:
            if self.session is None:
                self.build()
            if not self.lockstep:  # start from where the robot is (e.g. a restarted director)
                t0 = time.monotonic()
                while self.session.backend.remote is None and time.monotonic() - t0 < 2.0 and not stop.is_set():
                    time.sleep(0.05)
                if self.session.backend.remote is not None:
                    self.session.q0 = self.session.backend.remote["q"].copy()
            if self.lockstep and self.duration is None:
                if not self.quiet:
                    print("director: waiting for the sensors node ...", file=sys.stderr, flush=True)
                peers = Peers(self.bus)
                hb = peers.wait("sensors", stop=stop.is_set)
                if hb is None:
                    return None
                d = hb.get("duration")
                self.session.cfg.duration = float(d) if d is not None else None
                self.session.cfg.scenario_name = hb.get("scenario")
                self.source.scenario = hb.get("scenario")
            tree_beat.start()
            if not self.quiet:
                print("director: running", file=sys.stderr, flush=True)
            return self.session.run()
        finally:
            stop.set()
            self.heartbeat.stop()
            if self._tmp is not None:
                self._tmp.cleanup()

    def planner_seq(self) -> int:
        """How many plans went out on ``plan``."""
        return self.publisher.seq if self.publisher is not None else 0

    def _republish_tree(self, stop: threading.Event) -> None:
        while not stop.wait(2.0):
            if self.monitor.tree is not None:
                try:
                    self.bus.publish("tree", self.monitor.tree)
                except Exception:
                    pass
