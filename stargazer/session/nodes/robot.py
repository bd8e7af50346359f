"""The robot node: the guarded 1 kHz stream toward the latest ``plan``; publishes ``robot/state``."""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np

from .common import DT, Heartbeat, _now, _stop_flag


@dataclasses.dataclass
class RobotConfig:
    #: seconds of robot time (1 kHz samples run) without a new plan before the arm brakes
    plan_timeout: float = 0.5
    #: seconds plans must be fresh again before the arm resumes
    resume_after: float = 0.2
    #: robot/state publication rate (Hz)
    state_rate: float = 100.0
    #: how many 1 kHz samples the loop may run at once when it fell behind
    max_burst: int = 50
    #: keep-out radii (m) around the instructor's head and hands, from the director's ``cues``
    keepout_head: float = 0.25
    keepout_hands: float = 0.08


class RobotNode:
    """The guarded 1 kHz stream (:class:`~stargazer.robot.guarded_stream.GuardedStream`, the same
    one the in-process session runs) toward the latest ``plan``; publishes ``robot/state``.

    The stream's policy is the session's: the limit gate, the instructor keep-out (from the
    director's ``cues``), stops and resumes, backend resync and the command log.  Its watchdog
    watches the plans (``plan_timeout``, counted in the robot's own samples since the latest
    plan arrived); a plan with ``hold`` (the director's own arm stopped) holds the arm until
    a plan without it arrives.

    ``robot.stats`` / :meth:`summary`: limit violations (checked on every sample), gate blocks,
    stops and resumes, and the plan latencies (director publish -> first sample, sensors frame ->
    first sample).
    """

    def __init__(self, bus, backend, *, config: RobotConfig | None = None, q0=None, out=None, kin=None,
                 quiet: bool = False):
        from ...robot.keepout import KeepOut
        from ...robot.kinematics import NEUTRAL_Q, default_kinematics
        from ..stages import as_backend

        self.bus = bus
        self.backend = as_backend(backend)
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
        self.keepout = KeepOut(self.cfg.keepout_head, self.cfg.keepout_hands)
        self.heartbeat = Heartbeat(bus, "robot", extra=lambda: {"session_t": self.t, "stopped": self._stopped_flag()})
        self.stream = None
        self.log = None
        self.scene = None
        bus.subscribe("plan", self._on_plan)
        bus.subscribe("cues", self._on_cues)

    #: longest ``plan.trajectory`` accepted (rows)
    MAX_PLAN_ROWS = 1001

    @property
    def smoother(self):
        return None if self.stream is None else self.stream.smoother

    def _stopped_flag(self) -> bool:
        return bool(self.stream is not None and self.stream.stopped)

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

    def _on_cues(self, topic: str, msg: dict) -> None:
        """The instructor's head and hands, for the keep-out re-check (malformed cues are counted)."""
        from ...cues.cueset import Cues

        try:
            cues = Cues.from_dict(msg)
        except Exception:
            self.stats["cues_malformed"] += 1
            return
        self.keepout.set_instructor(cues)

    def _event(self, kind: str, message: str, t: float | None = None) -> None:
        ev = {"t": round(self.t if t is None else t, 6), "kind": kind, "message": message}
        self.events.append(ev)
        if self.log is not None:
            self.log.write("/session/event", ev)
        if not self.quiet:
            print(f"robot: t={ev['t']:.2f} {kind}: {message}", file=sys.stderr, flush=True)

    def _stream_event(self, t: float, kind: str, message: str, **extra) -> None:
        if kind == "stop":
            self.stats["stops"] += 1
        elif kind == "resume":
            self.stats["resumes"] += 1
        self._event(kind, message, t)

    def _fault(self, t: float, where: str, err: BaseException) -> None:
        self.stats["backend_errors"] += 1
        if self.stats["backend_errors"] <= 3:
            self._event("error", f"{where}: {type(err).__name__}: {err}", t)

    def _director_released(self, t: float) -> bool:
        with self._lock:
            plan = self._plan
        return plan is not None and not plan["hold"]

    def run(self, stop: threading.Event | None = None, duration: float | None = None) -> dict:
        from ...robot.guarded_stream import GuardedStream
        from ..watchdog import Watchdog

        stop = stop or _stop_flag()
        cfg = self.cfg
        if self.out is not None:
            from ..outputs.log import SessionLog

            self.out.mkdir(parents=True, exist_ok=True)
            self.log = SessionLog(self.out / "robot.mcap")
            self.log.write("/session/meta", {"t": 0.0, "node": "robot", "backend": self.backend.name,
                                             "started": _now()})
            from ..outputs.foxglove import FoxgloveScene

            # the arm in Foxglove: /tf at 30 Hz (pinocchio FK) and the workcell, beside the JSON channels
            self.scene = FoxgloveScene(self.log, self.kin, faults=self._fault)
        self.backend.start(self.q0)
        watchdog = Watchdog(timeouts={"plan": cfg.plan_timeout}, resume_after=cfg.resume_after)
        stream = self.stream = GuardedStream(self.backend, self.kin, self.q0, dt=DT, keepout=self.keepout,
                                             events=self._stream_event, faults=self._fault,
                                             write=None if self.log is None else self.log.write)
        self.heartbeat.start()
        state_every = max(1, int(round(1.0 / (cfg.state_rate * DT))))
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
                    if plan is not None and plan["seq"] != applied_seq:
                        applied_seq = plan["seq"]
                        stream.watchdog = watchdog  # plans are watched from the first one on
                        if not plan["hold"]:
                            watchdog.feed("plan", plan_sample * DT)  # robot time at its arrival
                        else:
                            stream.stop(i * DT, "director", "director holds the arm", clear=self._director_released)
                        if plan.get("trajectory") is not None:
                            stream.follow(plan["trajectory"], plan["traj_dt"])  # Ruckig tracks the horizon
                            self.stats["plans_followed"] += 1
                        else:
                            stream.set_target(plan["q"], plan["dq"])
                        if plan.get("sent") is not None:
                            self.latency_plan.append(now - float(plan["sent"]))
                        if plan.get("src_sent") is not None:
                            self.latency_e2e.append(now - float(plan["src_sent"]))
                    self.t = (i + 1) * DT
                    stream.update(self.t)
                    i += 1
                    if i % state_every == 0:
                        self._publish_state(stream.q, stream.dq, stream.stopped)
            stream.finish(self.t)  # the end: brake to rest before letting go of the arm
        finally:
            self.heartbeat.stop()
            try:
                self.backend.stop()
            except Exception:
                pass
            try:
                self.backend.close()
            except Exception:
                pass
            self.stats["gate_blocked"] = stream.gate.blocked
            self.limits = stream.counts
            summary = self.summary()
            if self.log is not None:
                self.log.write("/session/event", {"t": self.t, "kind": "end", "message": "robot node ended"})
                self.log.close()
            if self.out is not None:
                (self.out / "robot_metrics.json").write_text(json.dumps(summary, indent=2) + "\n")
        return summary

    def _publish_state(self, q, dq, stopped: bool) -> None:
        msg = {"t": round(self.t, 6), "q": np.round(q, 6).tolist(), "dq": np.round(dq, 6).tolist(),
               "stopped": bool(stopped), "wall": _now()}
        try:
            self.bus.publish("robot/state", msg)
        except Exception:
            pass
        if self.log is not None:
            self.log.write("/robot/state", msg)
            self.scene.robot(self.t, q)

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
            # who this node is on the bus, the identities of the links it accepted, and any --insecure warning
            "security": {"identity": getattr(self.bus, "identity", None), "peers": dict(getattr(self.bus, "peers", {})),
                         "warnings": list(getattr(self.bus, "warnings", []))},
        }
