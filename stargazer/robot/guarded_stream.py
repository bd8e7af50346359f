"""The one guarded 1 kHz path from a plan to the arm, shared by the session and the robot node.

Input, update, output, like Ruckig::

    stream = GuardedStream(backend, kin, q0, keepout=KeepOut(), watchdog=wd, events=on_event, write=log.write)
    stream.follow(plan.trajectory, plan.dt)     # or stream.set_target(q, dq): the smoother's input
    for k in range(100):
        sent = stream.update(t + (k + 1) * DT)  # one sample: smoothed, gated, keep-out checked, sent
    stream.q, stream.dq, stream.stopped         # the last sample the arm received
    stream.finish(t_end)                        # brake to rest, then let go of the arm

Every sample goes through the same policy, wherever the stream runs:

* **limit gate**: a sample outside any joint limit never reaches the backend; the arm stops
  (reason ``safety``) and resumes once it has been at rest for 0.5 s;
* **keep-out**: every 10 samples the camera is checked against the instructor's head and
  hands (:class:`~stargazer.robot.keepout.KeepOut`); moving into a sphere stops the arm
  (``keepout``), which resumes 0.3 s later once the target is clear;
* **watchdog**: every 100 samples the inputs the owner feeds (the session's cues, director
  and planner; the robot node's plans) are checked; a silent input stops the arm
  (``watchdog``) until every input has been fresh for the watchdog's ``resume_after``;
* **external holds** (``stop(t, reason, message, clear=...)``), such as a director that
  asks the robot node to hold, are released when their ``clear(t)`` says so;
* **backend failures**: a command that raises stops the stream (``backend``); every 10
  samples the stream tries to resync from the measured position, and resumes 0.2 s after
  the backend answers again;
* **command log**: every 100 samples, the samples sent go to the limit monitor (checked at
  1 kHz) and, with ``log_commands``, to ``/robot/command`` (positions and velocities rounded
  to 1e-9 rad, so the log re-checks the jerk limit exactly).

Stops brake along a jerk-limited path (:meth:`JointSmoother.stop`); resumes continue to the
latest target.  Stop and resume checks run on the 100-sample grid, so the in-process session
and the robot node stop and resume at the same sample for the same inputs.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .batch_limits import BatchLimitMonitor
from .keepout import KeepOut
from .limits_check import SafetyGate
from .smoother import JointSmoother

DT = 0.001

#: seconds at rest before the arm resumes after a blocked (out-of-limits) sample
SAFETY_REST_S = 0.5
#: seconds after a keep-out stop before the arm may resume (if its target is clear)
KEEPOUT_HOLD_S = 0.3
#: seconds the backend must answer again before the arm resumes
BACKEND_OK_S = 0.2
#: samples between keep-out checks, resync attempts (10 ms) and between stop/resume checks and log batches (0.1 s)
KEEPOUT_EVERY = 10
CHECK_EVERY = 100


def _no_event(t: float, kind: str, message: str, **extra) -> None:
    return None


def _no_fault(t: float, where: str, err: BaseException) -> None:
    return None


class GuardedStream:
    """Smoother + limit gate + keep-out + stop reasons + resume/resync + command log, at 1 kHz.

    ``events(t, kind, message, **extra)`` receives ``stop``, ``hold``, ``resume`` and ``recover``
    events; ``faults(t, where, err)`` the backend's exceptions; ``write(topic, msg)`` the command
    log.  ``watchdog`` is anything with ``stalled(t) -> list`` and ``may_resume(t) -> bool``.
    """

    def __init__(self, backend, kin, q0, *, dt: float = DT, keepout: KeepOut | None = None, watchdog=None,
                 events: Callable = _no_event, faults: Callable = _no_fault, write: Callable | None = None,
                 log_commands: bool = True):
        self.backend = backend
        self.kin = kin
        self.dt = float(dt)
        self.keepout = keepout if keepout is not None else KeepOut(0.0, 0.0)
        self.watchdog = watchdog
        self._events = events
        self._faults = faults
        self._write = write
        self.log_commands = log_commands and write is not None
        q0 = np.asarray(q0, float)
        self.smoother = JointSmoother(kin.limits, q0, dt=self.dt)
        self.gate = SafetyGate(kin.limits)
        self.monitor = BatchLimitMonitor(kin.limits, dt=self.dt)
        #: reason -> (since, clear(t) or None for the built-in rule)
        self.stops: dict[str, tuple[float, Callable | None]] = {}
        self.q = q0.copy()
        self.dq = np.zeros_like(q0)
        self.samples = 0
        self.backend_failed = False
        self._backend_ok_since: float | None = 0.0
        self._cam_prev = None
        self._batch_q: list = []
        self._batch_dq: list = []
        self._batch_t = self.dt

    # ------------------------------------------------------------------ input
    def follow(self, trajectory, dt: float) -> None:
        """Track the planner's horizon (rows at ``k * dt`` from now)."""
        self.smoother.follow(trajectory, dt)

    def set_target(self, q, dq=None) -> None:
        """Head for one waypoint, time-optimally."""
        self.smoother.set_target(q, dq)

    def reset(self, q, dq=None) -> None:
        """Continue from another state (the measured robot), e.g. after it moved on its own."""
        self.smoother.reset(q, dq)

    def stop(self, t: float, reason: str, message: str, clear: Callable[[float], bool] | None = None) -> None:
        """Brake for ``reason`` (once per reason); ``clear(t)`` releases an external reason."""
        if reason in self.stops:
            return
        self.stops[reason] = (t, clear)
        if not self.smoother.stopped:
            self.smoother.stop()
            self._events(t, "stop", f"{reason}: {message}", reason=reason)
        else:
            self._events(t, "hold", f"{reason}: {message}", reason=reason)

    # ------------------------------------------------------------------ update
    def update(self, t: float):
        """One sample at time ``t``: returns ``(q, dq)`` as sent to the backend, or None."""
        n = self.samples
        self.samples += 1
        if n % CHECK_EVERY == 0:
            self.flush()
            self._batch_t = t
            t_check = t - self.dt
            wd = self.watchdog
            if wd is not None:
                stalled = wd.stalled(t_check)
                if stalled:
                    self.stop(t_check, "watchdog", "no input from " + ", ".join(stalled), clear=wd.may_resume)
            self.check_resume(t_check)
        if self.backend_failed:
            if n % KEEPOUT_EVERY == 0:
                self._resync(t)
            return None
        out = self.smoother.update()
        q, dq = out.q, out.dq
        if not self.gate.passes(q, dq):
            reason = self.gate.check(q, dq) or "command outside the limits"
            self.stop(t, "safety", reason)
            return None  # never reaches the robot
        if n % KEEPOUT_EVERY == 0:
            p = self.kin.camera_pose(q)[:3, 3]
            if self._cam_prev is not None:
                viol = self.keepout.violation(p, (p - self._cam_prev) / (KEEPOUT_EVERY * self.dt))
                if viol:
                    self.stop(t, "keepout", viol)
            self._cam_prev = p
        self._batch_q.append(q)
        self._batch_dq.append(dq)
        self.q, self.dq = q, dq
        try:
            self.backend.command(q, dq)
        except Exception as err:
            self.backend_failed = True
            self._backend_ok_since = None
            self._faults(t, "backend", err)
            self.stop(t, "backend", f"{type(err).__name__}: {err}")
            try:
                self.backend.recover()
            except Exception as err2:
                self._faults(t, "backend.recover", err2)
        return q, dq

    def check_resume(self, t: float) -> None:
        """Release every reason whose rule is met; resume when none is left."""
        if not self.stops:
            return
        for reason, (since, clear) in list(self.stops.items()):
            if clear is not None:
                ok = clear(t)
            elif reason == "keepout":
                qt, _ = self.smoother.target
                p = self.kin.camera_pose(qt)[:3, 3]
                ok = t - since >= KEEPOUT_HOLD_S and self.keepout.violation(p, None) is None
            elif reason == "backend":
                ok = self._backend_ok_since is not None and t - self._backend_ok_since >= BACKEND_OK_S \
                    and t - since >= BACKEND_OK_S
            else:  # safety gate
                ok = t - since >= SAFETY_REST_S and self.smoother.at_rest
            if ok:
                del self.stops[reason]
        if not self.stops and self.smoother.stopped:
            self.smoother.resume()
            self._events(t, "resume", "arm resumed")

    def flush(self) -> None:
        """The samples sent since the last flush -> limit monitor and ``/robot/command``."""
        if not self._batch_q:
            return
        self.monitor.observe_batch(self._batch_q)
        if self.log_commands:
            self._write("/robot/command", {"t": self._batch_t, "dt": self.dt,
                                           "q": np.round(np.array(self._batch_q), 9).tolist(),
                                           "dq": np.round(np.array(self._batch_dq), 9).tolist()})
        self._batch_q, self._batch_dq = [], []

    def _resync(self, t: float) -> None:
        """After a backend failure: once it answers, restart the stream from where the arm really is.

        The arm (or its own reflex) stopped while we could not command it, so the smoother is
        rebuilt at rest at the measured position; the limit monitor's history restarts there.
        """
        try:
            st = self.backend.state()
            q = np.asarray(st.q, float)
            zero = np.zeros_like(q)
            if not self.gate.passes(q, zero):
                return
            self.backend.command(q, zero)
        except Exception as err:
            self._faults(t, "backend", err)
            return
        target_q, target_dq = self.smoother.target
        sm = JointSmoother(self.kin.limits, q, dt=self.dt)
        sm.set_target(target_q, target_dq)
        sm.stop()
        self.smoother = sm
        self.flush()
        self.monitor.reset()
        self.monitor.observe_batch([q])
        self.q, self.dq = q, zero
        self._cam_prev = None
        self.backend_failed = False
        self._backend_ok_since = t
        self._events(t, "recover", "backend answers again: stream restarted at the measured position")

    # ------------------------------------------------------------------ output
    @property
    def stopped(self) -> bool:
        return self.smoother.stopped

    @property
    def counts(self) -> dict[str, int]:
        """Limit violations seen at 1 kHz, by kind."""
        return self.monitor.counts

    def finish(self, t: float, max_s: float = 3.0) -> bool:
        """End of take: brake to rest along the jerk-limited path (at most ``max_s``), log it; True at rest."""
        if self.backend_failed:
            self.flush()
            return False
        if not self.smoother.stopped:
            self.smoother.stop()
        at_rest = self.smoother.at_rest
        for k in range(int(round(max_s / self.dt))):
            if at_rest:
                break
            if k and k % CHECK_EVERY == 0:
                self.flush()
                self._batch_t = t + (k + 1) * self.dt
            out = self.smoother.update()
            if not self.gate.passes(out.q, out.dq):
                break
            try:
                self.backend.command(out.q, out.dq)
            except Exception as err:
                self._faults(t, "backend", err)
                break
            self._batch_q.append(out.q)
            self._batch_dq.append(out.dq)
            self.q, self.dq = out.q, out.dq
            at_rest = self.smoother.at_rest
        self.flush()
        return at_rest
