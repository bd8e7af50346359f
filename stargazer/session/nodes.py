"""The stages as separate processes that talk over Zenoh (``stargazer node ...``).

Four nodes share one key-expression prefix (``--prefix``, default ``stargazer/default``); the
topics and payloads are listed in :data:`~stargazer.session.transport.TOPICS` and in
``stargazer/session/NODES.md``::

    bus = ZenohBus(prefix="stargazer/lab1", listen=["tcp/0.0.0.0:7447"])
    SensorsNode(bus, ScenarioSource("smoke")).run()           # -> instructor, clock
    DirectorNode(bus, tree="trees/stargazer.yaml").run()      # instructor -> cues, tick, shot, plan
    RobotNode(bus, backend=PyBulletBackend()).run()           # plan -> 1 kHz smoother -> robot/state
    MonitorNode(bus, port=8080).run()                         # tick, shot, cues -> web page -> control

The director node *is* the in-process :class:`~stargazer.session.session.Session`, with three
of its stages swapped: its source reads the ``instructor`` topic (:class:`BusSource`), its
monitor writes the bus (:class:`BusMonitor`), and its planner publishes every solution on
``plan`` (:class:`PublishingPlanner`).  Its own smoother is a *shadow* of the robot's
(:class:`ShadowBackend`), so the planner starts from the commanded state exactly as it does in
process.  In **lockstep** mode (the default for a scenario) the sensors node stamps frames with
scenario time and closes every director tick with a ``clock`` message; the director ticks only
once it has every frame of that tick, in order, so its shot decisions equal the in-process
run's, however slow or fast either side is.

The robot node runs the jerk-limited smoother, the safety gate and the backend at 1 kHz on
the wall clock toward the latest ``plan``.  If no plan arrives for ``plan_timeout`` seconds
(the director was killed, the network went away) or the director asks it to hold, it brakes to
rest along a jerk-limited path (:meth:`JointSmoother.stop`), and resumes when plans return.
A plan's age is counted in the robot's own samples since it arrived, so a stall of the robot
loop itself (a loaded machine, a slow first call) is not mistaken for a silent director.
"""

from __future__ import annotations

import bisect
import collections
import dataclasses
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np

DT = 0.001


def _now() -> float:
    return time.time()


class Heartbeat:
    """Publishes ``{node, run, t, ...}`` on ``heartbeat`` every ``period`` s from a thread."""

    def __init__(self, bus, node: str, period: float = 0.5, extra=None):
        self.bus, self.node, self.period = bus, node, period
        self.run_id = uuid.uuid4().hex[:8]
        self.extra = extra or (lambda: {})
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=f"heartbeat-{node}", daemon=True)

    def start(self) -> "Heartbeat":
        self._thread.start()
        return self

    def beat(self) -> None:
        try:
            self.bus.publish("heartbeat", {"node": self.node, "run": self.run_id, "t": _now(), "pid": os.getpid(),
                                           **self.extra()})
        except Exception:  # a closing session
            pass

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.beat()
            self._stop.wait(self.period)

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)


class Peers:
    """The latest heartbeat of every node seen on the bus."""

    def __init__(self, bus):
        self._lock = threading.Lock()
        self.latest: dict[str, dict] = {}
        bus.subscribe("heartbeat", self._on)

    def _on(self, topic: str, msg: dict) -> None:
        node = msg.get("node")
        if isinstance(node, str):
            with self._lock:
                self.latest[node] = dict(msg, received=_now())

    def get(self, node: str) -> dict | None:
        with self._lock:
            return self.latest.get(node)

    def wait(self, node: str, pred=lambda m: True, timeout: float | None = None, stop=None) -> dict | None:
        t0 = _now()
        while timeout is None or _now() - t0 < timeout:
            m = self.get(node)
            if m is not None and pred(m):
                return m
            if stop is not None and stop():
                return None
            time.sleep(0.02)
        return None


def _stop_flag():
    """A flag set by SIGTERM / SIGINT (in the main thread), so a node ends cleanly."""
    flag = threading.Event()

    def handler(signum, frame):
        flag.set()

    for sig in (signal.SIGTERM, signal.SIGINT):
        try:
            signal.signal(sig, handler)
        except ValueError:  # not the main thread
            pass
    return flag


def _director_ticks(rate: float):
    """Session times of the director ticks, exactly as :class:`Session` schedules them (1 ms grid)."""
    n = 0
    while True:
        yield int(round(n * 1000.0 / rate)) * DT
        n += 1


# ============================================================================ sensors
class SensorsNode:
    """Publishes a source's InstructorState frames on ``instructor`` and a ``clock`` per tick.

    ``source`` is a :class:`~stargazer.session.sources.ScenarioSource` (scenario time, lockstep)
    or a live one (``UdpSource``).  ``pace``: 1.0 follows the wall clock, 0 publishes as fast as
    possible (lockstep still keeps the director exact).  With ``wait_director`` the node first
    waits for a director that is ready, so it gets every frame from the first.
    """

    def __init__(self, bus, source, *, rate: float = 30.0, pace: float = 1.0, wait_director: bool = True,
                 duration: float | None = None, log=None, quiet: bool = False):
        self.bus = bus
        self.source = source
        self.rate = float(rate)
        self.pace = float(pace)
        self.wait_director = wait_director
        d = duration if duration is not None else getattr(source, "duration", None)
        self.duration = None if d is None or math.isinf(d) else float(d)
        self.lockstep = not getattr(source, "live", False)
        self.stats = collections.Counter()
        self.quiet = quiet
        self.heartbeat = Heartbeat(bus, "sensors", extra=self._hb)
        self.peers = Peers(bus)
        self._t = 0.0
        self._stop = None

    def _hb(self) -> dict:
        return {"scenario": getattr(self.source, "name", None), "duration": self.duration, "lockstep": self.lockstep,
                "session_t": self._t, "frames": self.stats["frames"]}

    def run(self, stop: threading.Event | None = None) -> dict:
        self._stop = stop = stop or _stop_flag()
        self.heartbeat.start()
        try:
            if self.wait_director:
                if not self.quiet:
                    print("sensors: waiting for a director node ...", file=sys.stderr, flush=True)
                if self.peers.wait("director", lambda m: m.get("ready"), stop=stop.is_set) is None:
                    return dict(self.stats)
                if not self.quiet:
                    print("sensors: director ready, publishing", file=sys.stderr, flush=True)
            wall0 = time.perf_counter()
            seq = 0
            run_id = self.heartbeat.run_id
            for t in _director_ticks(self.rate):
                if stop.is_set() or (self.duration is not None and t >= self.duration - 1e-9):
                    break
                if self.pace > 0:
                    lag = t / self.pace - (time.perf_counter() - wall0)
                    if lag > 0:
                        if stop.wait(lag):
                            break
                self._t = t
                try:
                    frames = self.source.poll(t)
                except Exception as err:  # a broken sensor never ends the take
                    self.stats["source_errors"] += 1
                    print(f"sensors: source error: {type(err).__name__}: {err}", file=sys.stderr)
                    frames = []
                for f in frames:
                    seq += 1
                    d = f.to_dict()
                    d.update(seq=seq, tp=t, run=run_id, sent=_now())
                    self.bus.publish("instructor", d)
                    self.stats["frames"] += 1
                exp = None
                try:
                    exp = self.source.expected(t)
                except Exception:
                    pass
                self.bus.publish("clock", {"t": t, "seq": seq, "run": run_id, "expected": exp, "sent": _now(),
                                           "duration": self.duration})
                self.stats["ticks"] += 1
            else:  # pragma: no cover  (the generator is endless)
                pass
            if not stop.is_set():
                self.bus.publish("clock", {"t": self.duration if self.duration is not None else self._t, "seq": seq,
                                           "run": run_id, "end": True, "sent": _now(), "duration": self.duration})
            return dict(self.stats)
        finally:
            self.heartbeat.stop()
            try:
                self.source.close()
            except Exception:
                pass


# ============================================================================ director
class BusSource:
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
        from ..cues.state import InstructorState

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
        from .monitor import parse_control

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
    """Wraps a planner: each solution also goes out on ``plan`` for the robot node."""

    def __init__(self, planner, bus, source: BusSource | None = None):
        self.inner = planner
        self.bus = bus
        self.source = source
        self.session = None
        self.seq = 0
        self.resyncs = 0
        self._last_src = None

    def __getattr__(self, name):
        return getattr(self.inner, name)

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
        backend = getattr(self.session, "backend", None)
        if not getattr(backend, "use_remote", False) or backend.remote is None:
            return inp
        r = backend.remote
        if _now() - r["received"] > 0.5 or np.max(np.abs(r["q"] - np.asarray(inp.q))) <= self.resync_tol:
            return inp
        try:
            self.session.smoother.reset(r["q"], r["dq"])
            self.resyncs += 1
        except Exception:
            return inp
        return dataclasses.replace(inp, q=r["q"].copy(), dq=r["dq"].copy())

    def publish(self, t: float, res, zoom: float | None = None) -> None:
        if res is None or not (np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.dq))):
            return
        self.seq += 1
        sm = getattr(self.session, "smoother", None)
        src_sent = getattr(self.source, "last_sent", None)
        if src_sent == self._last_src:
            src_sent = None  # no new frame since the previous plan: no sensors -> command latency
        else:
            self._last_src = src_sent
        msg = {
            "t": float(t), "seq": self.seq, "q": np.asarray(res.q, float).tolist(), "dq": np.asarray(res.dq, float).tolist(),
            "dt": float(res.dt), "status": res.status, "hold": bool(sm is not None and sm.stopped),
            "sent": _now(), "src_sent": src_sent,
        }
        if zoom is not None and math.isfinite(float(zoom)):
            msg["zoom"] = float(zoom)  # the shot's digital zoom, for camera previews
        # the whole horizon when the session's own (shadow) smoother follows it, so the robot does too
        traj = getattr(res, "trajectory", None)
        cfg = getattr(self.session, "cfg", None)
        if traj is not None and len(traj) > 2 and getattr(cfg, "planner", "mpc") != "baseline":
            traj = np.asarray(traj, float)
            if np.all(np.isfinite(traj)):
                msg["trajectory"] = traj.tolist()
        self.bus.publish("plan", msg)


class ShadowBackend:
    """The director's model of the robot: the commanded state (exact, for lockstep), or in live
    mode the robot node's latest measured ``robot/state`` for the camera pose."""

    name = "shadow"

    def __init__(self, bus=None, use_remote: bool = False):
        from ..robot.backend import JointState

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
        self._tmp = None

    def _hb(self) -> dict:
        return {"ready": bool(self.source.polled), "lockstep": self.lockstep, "session_t": self.source._t}

    def build(self):
        from ..robot.kinematics import default_kinematics
        from .session import SessionConfig, build_session, make_planner
        from .watchdog import WatchdogConfig

        out = self.out
        if out is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="stargazer-director-")
            out = self._tmp.name
        cfg = SessionConfig(tree=str(self.tree), out=Path(out), backend="shadow", video=False, timeline=False,
                            progress=False, duration=self.duration, scenario_name=self.source.scenario,
                            watchdog=self.watchdog or WatchdogConfig())
        kin = default_kinematics()
        planner = PublishingPlanner(make_planner(self.planner_kind, kin, realtime=self.realtime_planner), self.bus,
                                    self.source)
        backend = ShadowBackend(self.bus, use_remote=not self.lockstep)
        self.session = build_session(cfg, source=self.source, backend=backend, planner=planner,
                                     monitor=self.monitor)
        planner.session = self.session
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
        return getattr(getattr(self.session, "planner", None), "seq", 0)

    def _republish_tree(self, stop: threading.Event) -> None:
        while not stop.wait(2.0):
            if self.monitor.tree is not None:
                try:
                    self.bus.publish("tree", self.monitor.tree)
                except Exception:
                    pass


# ============================================================================ robot
@dataclasses.dataclass
class RobotConfig:
    #: seconds of robot time (1 kHz samples run) without a new plan, or with the director asking
    #: to hold, before the arm brakes
    plan_timeout: float = 0.5
    #: seconds plans must be fresh again before the arm resumes
    resume_after: float = 0.2
    #: robot/state publication rate (Hz)
    state_rate: float = 100.0
    #: how many 1 kHz samples the loop may run at once when it fell behind
    max_burst: int = 50


class RobotNode:
    """Smoother + safety gate + backend at 1 kHz toward the latest ``plan``; publishes ``robot/state``.

    ``robot.stats`` / :meth:`summary`: limit violations (checked on every sample), gate blocks,
    stops and resumes, and the plan latencies (director publish -> first sample, sensors frame ->
    first sample).
    """

    def __init__(self, bus, backend, *, config: RobotConfig | None = None, q0=None, out=None, kin=None,
                 quiet: bool = False):
        from ..robot.kinematics import NEUTRAL_Q, default_kinematics

        self.bus = bus
        self.backend = backend
        self.cfg = config or RobotConfig()
        self.kin = kin or default_kinematics()
        self.q0 = np.array(NEUTRAL_Q if q0 is None else q0, float)
        self.out = Path(out) if out else None
        self.quiet = quiet
        self._lock = threading.Lock()
        self._plan: dict | None = None
        self._plan_sample = 0  # the loop's sample count when the latest plan arrived
        self._sample = 0        # the loop's sample count (written by the loop, read on arrival)
        self.stats = collections.Counter()
        self.events: list[dict] = []
        self.latency_plan: list[float] = []
        self.latency_e2e: list[float] = []
        self.t = 0.0
        self.heartbeat = Heartbeat(bus, "robot", extra=lambda: {"session_t": self.t, "stopped": self._stopped_flag()})
        self.smoother = None
        bus.subscribe("plan", self._on_plan)

    #: longest ``plan.trajectory`` accepted (rows)
    MAX_PLAN_ROWS = 1001

    def _stopped_flag(self) -> bool:
        return bool(self.smoother is not None and self.smoother.stopped)

    def _on_plan(self, topic: str, msg: dict) -> None:
        try:
            q = np.asarray(msg["q"], float)
            dq = np.asarray(msg.get("dq", np.zeros(7)), float)
            seq = int(msg.get("seq", 0))
            traj, traj_dt = msg.get("trajectory"), None
            if traj is not None:  # optional: the planner's horizon, rows at t + k * dt (row 0 = its start)
                traj, traj_dt = np.asarray(traj, float), float(msg["dt"])
        except (KeyError, TypeError, ValueError):
            self.stats["plans_malformed"] += 1
            return
        if q.shape != (7,) or dq.shape != (7,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            self.stats["plans_malformed"] += 1
            return
        if traj is not None and (traj.ndim != 2 or traj.shape[1] != 7 or not 2 <= len(traj) <= self.MAX_PLAN_ROWS
                                 or not np.all(np.isfinite(traj)) or not (math.isfinite(traj_dt) and 0 < traj_dt <= 1.0)):
            self.stats["plans_malformed"] += 1
            return
        with self._lock:
            self._plan = {"q": q, "dq": dq, "seq": seq, "hold": bool(msg.get("hold", False)),
                          "trajectory": traj, "traj_dt": traj_dt,
                          "sent": msg.get("sent"), "src_sent": msg.get("src_sent"), "applied": False}
            self._plan_sample = self._sample
            self.stats["plans"] += 1

    def _event(self, kind: str, message: str) -> None:
        ev = {"t": round(self.t, 6), "kind": kind, "message": message}
        self.events.append(ev)
        if self.log is not None:
            self.log.write("/session/event", ev)
        if not self.quiet:
            print(f"robot: t={self.t:.2f} {kind}: {message}", file=sys.stderr, flush=True)

    def run(self, stop: threading.Event | None = None, duration: float | None = None) -> dict:
        from ..robot.limits_check import SafetyGate
        from ..robot.smoother import JointSmoother
        from .batch_limits import BatchLimitMonitor

        stop = stop or _stop_flag()
        cfg = self.cfg
        limits = self.kin.limits
        self.log = None
        if self.out is not None:
            from .log import SessionLog

            self.out.mkdir(parents=True, exist_ok=True)
            self.log = SessionLog(self.out / "robot.mcap")
            self.log.write("/session/meta", {"t": 0.0, "node": "robot", "backend": getattr(self.backend, "name", "?"),
                                             "started": _now()})
        self.backend.start(self.q0)
        sm = self.smoother = JointSmoother(limits, self.q0, dt=DT)
        gate = SafetyGate(limits)
        mon = BatchLimitMonitor(limits, dt=DT)
        self.heartbeat.start()
        state_every = max(1, int(round(1.0 / (cfg.state_rate * DT))))
        batch_q, batch_dq = [], []
        hold_reason: str | None = None
        fresh_since: int | None = None  # sample from which plans are fresh again
        applied_seq = -1
        i = 0
        wall0 = time.perf_counter()
        try:
            while not stop.is_set() and (duration is None or i * DT < duration):
                due = int((time.perf_counter() - wall0) / DT) - i
                if due <= 0:
                    time.sleep(0.002)
                    continue
                if due > cfg.max_burst:  # fell far behind (a loaded machine): skip wall time, not samples
                    self.stats["late_skips"] += 1
                    wall0 += (due - cfg.max_burst) * DT
                    due = cfg.max_burst
                for _ in range(due):
                    now = _now()
                    self._sample = i
                    with self._lock:
                        plan, plan_sample = self._plan, self._plan_sample
                    # watchdog: stale plan, or the director asks to hold
                    reason = None
                    if plan is not None:
                        age = (i - plan_sample) * DT  # robot time since the plan arrived
                        if age > cfg.plan_timeout:
                            reason = f"no plan for {age:.2f} s"
                        elif plan["hold"]:
                            reason = "director holds the arm"
                    if reason is not None:
                        fresh_since = None
                        if hold_reason is None:
                            hold_reason = reason
                            sm.stop()
                            self.stats["stops"] += 1
                            self._event("stop", reason)
                    elif hold_reason is not None and plan is not None and hold_reason != "safety":
                        fresh_since = i if fresh_since is None else fresh_since
                        if (i - fresh_since) * DT >= cfg.resume_after:
                            hold_reason = None
                            sm.resume()
                            self.stats["resumes"] += 1
                            self._event("resume", "plans are back")
                    elif hold_reason == "safety" and sm.at_rest and plan is not None and not plan["hold"]:
                        hold_reason = None
                        sm.resume()
                        self._event("resume", "after a blocked command")
                    if plan is not None and plan["seq"] != applied_seq:
                        applied_seq = plan["seq"]
                        if plan.get("trajectory") is not None:
                            sm.follow(plan["trajectory"], plan["traj_dt"])  # Ruckig tracks the horizon
                            self.stats["plans_followed"] += 1
                        else:
                            sm.set_target(plan["q"], plan["dq"])
                        if plan.get("sent") is not None:
                            self.latency_plan.append(now - float(plan["sent"]))
                        if plan.get("src_sent") is not None:
                            self.latency_e2e.append(now - float(plan["src_sent"]))
                    out = sm.update()
                    self.t = (i + 1) * DT
                    q, dq = out.q, out.dq
                    if not gate.passes(q, dq):
                        why = gate.check(q, dq) or "command outside the limits"
                        self.stats["gate_blocked"] += 1
                        if hold_reason != "safety":
                            hold_reason = "safety"
                            sm.stop()
                            self._event("stop", f"safety gate: {why}")
                        i += 1
                        continue
                    try:
                        self.backend.command(q, dq)
                    except Exception as err:
                        self.stats["backend_errors"] += 1
                        if self.stats["backend_errors"] <= 3:
                            self._event("error", f"backend: {type(err).__name__}: {err}")
                    batch_q.append(q)
                    batch_dq.append(dq)
                    i += 1
                    if i % state_every == 0:
                        self._publish_state(q, dq, hold_reason)
                    if len(batch_q) >= 100:
                        self._flush(mon, batch_q, batch_dq)
                        batch_q, batch_dq = [], []
            # the end: brake to rest before letting go of the arm
            if not sm.stopped:
                sm.stop()
            for _ in range(3000):
                out = sm.update()
                if gate.passes(out.q, out.dq):
                    try:
                        self.backend.command(out.q, out.dq)
                    except Exception:
                        pass
                    batch_q.append(out.q)
                    batch_dq.append(out.dq)
                if sm.at_rest:
                    break
            self._flush(mon, batch_q, batch_dq)
        finally:
            self.heartbeat.stop()
            try:
                self.backend.stop()
            except Exception:
                pass
            close = getattr(self.backend, "close", None)
            if close is not None:
                try:
                    close()
                except Exception:
                    pass
            self.limits = mon.counts
            summary = self.summary()
            if self.log is not None:
                self.log.write("/session/event", {"t": self.t, "kind": "end", "message": "robot node ended"})
                self.log.close()
            if self.out is not None:
                (self.out / "robot_metrics.json").write_text(json.dumps(summary, indent=2) + "\n")
        return summary

    def _publish_state(self, q, dq, hold_reason) -> None:
        msg = {"t": round(self.t, 6), "q": np.round(q, 6).tolist(), "dq": np.round(dq, 6).tolist(),
               "stopped": hold_reason is not None, "wall": _now()}
        try:
            self.bus.publish("robot/state", msg)
        except Exception:
            pass
        if self.log is not None:
            self.log.write("/robot/state", msg)

    def _flush(self, mon, batch_q, batch_dq) -> None:
        if not batch_q:
            return
        mon.observe_batch(np.array(batch_q))
        if self.log is not None:
            self.log.write("/robot/command", {"t": round(self.t, 6), "dt": DT, "q": np.round(np.array(batch_q), 9).tolist(),
                                              "dq": np.round(np.array(batch_dq), 9).tolist()})

    def summary(self) -> dict:
        def pct(xs, p):
            return None if not xs else round(float(np.percentile(np.asarray(xs) * 1000.0, p)), 3)

        limits = getattr(self, "limits", {})
        return {
            "duration_s": round(self.t, 3), "limits": dict(limits), "limit_violations": int(sum(limits.values())),
            "plans": self.stats["plans"], "plans_malformed": self.stats["plans_malformed"],
            "plans_followed": self.stats["plans_followed"],
            "stops": self.stats["stops"], "resumes": self.stats["resumes"], "gate_blocked": self.stats["gate_blocked"],
            "backend_errors": self.stats["backend_errors"], "late_skips": self.stats["late_skips"],
            "events": self.events[-50:],
            "latency_ms": {"plan_p50": pct(self.latency_plan, 50), "plan_p95": pct(self.latency_plan, 95),
                           "sensors_to_command_p50": pct(self.latency_e2e, 50),
                           "sensors_to_command_p95": pct(self.latency_e2e, 95)},
            "bus": dict(self.bus.stats),
        }


# ============================================================================ monitor
class MonitorNode:
    """The web camera monitor fed from the bus; its controls go out on ``control``.

    Its camera preview is drawn here (:class:`~stargazer.session.preview.Preview`), since the
    director node has no camera: by default a local simulated workcell posed from
    ``robot/state`` (or, with no robot node, the plans' joints) and the sensed ``instructor``,
    zoomed by each ``plan``'s ``zoom``; with ``camera=SRC`` a real camera's picture;
    ``preview=False`` for none.  It renders only when something changed, at most
    ``preview_fps`` times a second.
    """

    KINDS = ("tick", "shot", "cues", "tree", "event")

    def __init__(self, bus, port: int = 0, host: str = "127.0.0.1", quiet: bool = False, preview: bool = True,
                 camera: str | None = None, preview_fps: float = 5.0, size: tuple[int, int] = (640, 360)):
        from .monitor import MonitorServer

        self.bus = bus
        self.server = MonitorServer(port=port, host=host)
        self.quiet = quiet
        self.stats = collections.Counter()
        self.preview = None
        if preview or camera is not None:
            from .preview import Preview

            self.preview = Preview(size=size, camera=camera)
        self.preview_fps = float(preview_fps)
        self._state_seen = -math.inf
        self.heartbeat = Heartbeat(bus, "monitor", extra=self._hb)
        self._started = False
        for kind in self.KINDS:
            bus.subscribe(kind, self._forward)
        if self.preview is not None:
            bus.subscribe("robot/state", self._on_preview_input)
            bus.subscribe("instructor", self._on_preview_input)
            bus.subscribe("plan", self._on_preview_input)

    def _hb(self) -> dict:
        return {"url": self.server.url if self._started else None,
                "preview": None if self.preview is None else self.preview.kind,
                "preview_frames": 0 if self.preview is None else self.preview.frames}

    def _forward(self, topic: str, msg: dict) -> None:
        try:
            self.server.publish(topic, msg)
            self.stats[topic] += 1
        except (ValueError, TypeError):
            self.stats["dropped_malformed"] += 1

    #: seconds without ``robot/state`` after which the plans' own joints pose the preview
    #: (a director and sensors run without a robot node)
    state_timeout = 0.5

    def _on_preview_input(self, topic: str, msg: dict) -> None:
        try:
            if topic == "robot/state":
                self.preview.robot(msg["q"])
                self._state_seen = time.monotonic()
            elif topic == "instructor":
                self.preview.instructor(msg)
            else:  # plan
                if msg.get("zoom") is not None:
                    self.preview.zoom(msg["zoom"])
                if time.monotonic() - self._state_seen > self.state_timeout:
                    self.preview.robot(msg["q"])
        except (KeyError, TypeError, ValueError, AttributeError):
            self.stats["dropped_malformed"] += 1

    def _preview_loop(self, stop: threading.Event) -> None:
        period = 1.0 / max(self.preview_fps, 1e-3)
        failed = False
        while not stop.wait(period):
            try:
                img = self.preview.render()
            except Exception as err:  # no renderer, no camera: the monitor goes on without a picture
                self.stats["preview_errors"] += 1
                if not failed and not self.quiet:
                    print(f"monitor: no camera preview: {type(err).__name__}: {err}", file=sys.stderr, flush=True)
                failed = True
                if self.preview.kind == "sim":
                    return  # a workcell that cannot be built will not build on the next try
                continue
            if img is not None:
                self.server.publish("frame", img)
                self.stats["preview_frames"] += 1

    def run(self, stop: threading.Event | None = None, duration: float | None = None) -> dict:
        stop = stop or _stop_flag()
        self.server.start()
        self._started = True
        if not self.quiet:
            print(f"camera monitor: {self.server.url}", file=sys.stderr, flush=True)
        self.heartbeat.start()
        preview_stop = threading.Event()
        drawer = None
        if self.preview is not None:
            drawer = threading.Thread(target=self._preview_loop, args=(preview_stop,), name="monitor-preview",
                                      daemon=True)
            drawer.start()
        t0 = time.monotonic()
        try:
            while not stop.wait(0.05):
                for c in self.server.controls():
                    self.bus.publish("control", c.to_dict())
                    self.stats["controls"] += 1
                if duration is not None and time.monotonic() - t0 >= duration:
                    break
        finally:
            preview_stop.set()
            if drawer is not None:
                drawer.join(5)
                self.preview.close()
            self.heartbeat.stop()
            self.server.stop()
        return dict(self.stats)
