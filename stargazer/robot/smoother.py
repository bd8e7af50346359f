"""Ruckig online trajectory generation at 1 kHz: what a backend actually receives.

Input, update, output, like Ruckig itself::

    from stargazer.robot.kinematics import default_kinematics, NEUTRAL_Q
    from stargazer.robot.smoother import JointSmoother

    sm = JointSmoother(default_kinematics().limits, NEUTRAL_Q)   # camera-safe scaled limits
    sm.set_target(q_next, dq_next)      # the planner's next waypoint (any time, any jump)
    for _ in range(100):                # 100 samples = 0.1 s at 1 kHz
        out = sm.update()               # SmootherOutput(t, q, dq, ddq)
        backend.command(out.q, out.dq)
    sm.stop()                           # jerk-limited deceleration to rest
    sm.resume()                         # go on towards the last target

Guarantees, checked on every new trajectory before it is followed:

* velocity, acceleration and jerk stay within :attr:`JointSmoother.limits` (Ruckig);
* positions stay within the position limits.  Community Ruckig bounds position only
  through the target, so targets are clamped into the range, target velocities are clamped
  so that braking from the target fits in the range, and every new trajectory's position
  extrema are checked.  A trajectory that would leave the range is rejected and the smoother
  keeps following the previous (known-safe) trajectory, or brakes.

``intermediate_positions`` is never used.  The trajectory is computed with
``Ruckig.calculate`` and sampled exactly at ``k * dt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

from .kinematics import Limits


@dataclass(frozen=True)
class SafetyScale:
    """How much of the arm's published limits camera work uses."""

    velocity: float = 0.5
    acceleration: float = 0.3
    jerk: float = 0.3
    #: rad kept free at each end of every joint's range
    margin: float = 0.02

    def apply(self, limits: Limits) -> Limits:
        return limits.scaled(self.velocity, self.acceleration, self.jerk, margin=self.margin)


#: default for camera moves: half speed, 30 % acceleration and jerk, 0.02 rad position margin
CAMERA_SCALE = SafetyScale()
#: use the limits exactly as given
NO_SCALE = SafetyScale(1.0, 1.0, 1.0, 0.0)


def camera_limits(limits: Limits, scale: SafetyScale = CAMERA_SCALE) -> Limits:
    """The limits a :class:`JointSmoother` with ``scale`` enforces (planners should plan within them)."""
    return scale.apply(limits)


@dataclass(frozen=True)
class SmootherOutput:
    t: float
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


class JointSmoother:
    """Jerk-limited 1 kHz joint stream towards the latest target.

    ``limits`` are the arm's limits; the smoother enforces ``scale.apply(limits)``
    (see :data:`CAMERA_SCALE`; pass ``scale=NO_SCALE`` to use them as given).
    """

    def __init__(self, limits: Limits, q0, dt: float = 0.001, scale: SafetyScale = CAMERA_SCALE):
        self.limits = scale.apply(limits)
        self.dt = float(dt)
        n = len(self.limits.lower)
        self.n = n
        q0 = np.asarray(q0, float)
        if q0.shape != (n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be {n} finite joint positions, got {q0!r}")
        self._otg = ruckig.Ruckig(n)
        self.t = 0.0
        self._q = np.clip(q0, self.limits.lower, self.limits.upper)
        self._dq = np.zeros(n)
        self._ddq = np.zeros(n)
        self._traj: ruckig.Trajectory | None = None
        self._traj_t = 0.0
        self._target_q = self._q.copy()
        self._target_dq = np.zeros(n)
        self._pending = False
        self._stopped = False
        #: targets whose trajectory was rejected (would leave the position range or failed)
        self.rejected = 0

    # -- input ---------------------------------------------------------------------------
    def set_target(self, q, dq=None) -> None:
        """New target position (and velocity).  Clamped into the limits; takes effect at the next update."""
        q = np.asarray(q, float)
        if q.shape != (self.n,):
            raise ValueError(f"target must have {self.n} joints, got shape {q.shape}")
        dq = np.zeros(self.n) if dq is None else np.asarray(dq, float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            self.rejected += 1
            return  # a NaN target never moves the arm
        lim = self.limits
        q = np.clip(q, lim.lower, lim.upper)
        dq = np.clip(dq, -lim.velocity, lim.velocity)
        # braking from (q, dq) must fit in the range: v^2/(2a) + v*a/(2j) <= room
        room = np.where(dq > 0, lim.upper - q, q - lim.lower)
        dq = np.sign(dq) * np.minimum(np.abs(dq), self._max_speed_with_room(np.maximum(room, 0.0)))
        self._target_q, self._target_dq = q, dq
        self._pending = True

    def reset(self, q, dq=None, ddq=None) -> None:
        """Restart from a measured state (e.g. after a teleport); the target becomes ``q``."""
        q = np.asarray(q, float)
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"reset needs {self.n} finite joint positions")
        self._q = np.clip(q, self.limits.lower, self.limits.upper)
        self._dq = np.zeros(self.n) if dq is None else np.clip(np.asarray(dq, float), -self.limits.velocity, self.limits.velocity)
        self._ddq = np.zeros(self.n) if ddq is None else np.clip(np.asarray(ddq, float), -self.limits.acceleration, self.limits.acceleration)
        self._traj = None
        self._target_q, self._target_dq = self._q.copy(), np.zeros(self.n)
        self._pending = False
        if self._stopped or not self.at_rest:
            self._plan_stop()

    def stop(self) -> None:
        """Decelerate to rest along a jerk-limited path (and stay there until :meth:`resume`)."""
        if not self._stopped:
            self._stopped = True
            self._plan_stop()

    def resume(self) -> None:
        """Leave the stop and head for the last target again."""
        if self._stopped:
            self._stopped = False
            self._pending = True

    # -- state ---------------------------------------------------------------------------
    @property
    def stopped(self) -> bool:
        return self._stopped

    @property
    def at_rest(self) -> bool:
        return bool(np.all(np.abs(self._dq) < 1e-9) and np.all(np.abs(self._ddq) < 1e-9))

    @property
    def target(self) -> tuple[np.ndarray, np.ndarray]:
        return self._target_q.copy(), self._target_dq.copy()

    def output(self) -> SmootherOutput:
        return SmootherOutput(self.t, self._q.copy(), self._dq.copy(), self._ddq.copy())

    # -- update --------------------------------------------------------------------------
    def update(self) -> SmootherOutput:
        """Advance one ``dt`` and return the new sample."""
        if self._pending and not self._stopped:
            self._pending = False
            self._plan_target()
        self.t += self.dt
        if self._traj is not None:
            self._traj_t += self.dt
            if self._traj_t >= self._traj.duration:
                leftover = self._traj_t - self._traj.duration
                self._sample(self._traj.duration)
                self._traj = None
                if np.all(np.abs(self._dq) < 1e-12) and np.all(np.abs(self._ddq) < 1e-9):
                    self._dq[:] = 0.0
                    self._ddq[:] = 0.0
                else:
                    # reached a moving target and no new one came: brake rather than extrapolate,
                    # continuing for the rest of this sample so the stream keeps its timing
                    self._plan_stop()
                    if self._traj is not None:
                        self._traj_t = leftover
                        self._sample(min(leftover, self._traj.duration))
            else:
                self._sample(self._traj_t)
        return self.output()

    # -- internals -----------------------------------------------------------------------
    def _max_speed_with_room(self, room: np.ndarray) -> np.ndarray:
        """Largest speed from which a stop (zero acceleration at start) fits in ``room``."""
        a, j = self.limits.acceleration, self.limits.jerk
        # solve v^2/(2a) + v*a/(2j) = room for v >= 0 (conservative bound on the braking distance)
        b = a / (2 * j)
        c = 1 / (2 * a)
        return (-b + np.sqrt(b * b + 4 * c * room)) / (2 * c) * 0.98

    def _input(self) -> ruckig.InputParameter:
        inp = ruckig.InputParameter(self.n)
        inp.current_position = self._q.tolist()
        inp.current_velocity = self._dq.tolist()
        inp.current_acceleration = self._ddq.tolist()
        inp.max_velocity = self.limits.velocity.tolist()
        inp.max_acceleration = self.limits.acceleration.tolist()
        inp.max_jerk = self.limits.jerk.tolist()
        return inp

    def _calc(self, inp: ruckig.InputParameter) -> ruckig.Trajectory | None:
        traj = ruckig.Trajectory(self.n)
        try:
            res = self._otg.calculate(inp, traj)
        except RuntimeError:
            return None
        if res not in (ruckig.Result.Working, ruckig.Result.Finished):
            return None
        return traj if self._inside(traj) else None

    def _inside(self, traj: ruckig.Trajectory) -> bool:
        tol = 1e-9
        for k, e in enumerate(traj.position_extrema):
            if e.min < self.limits.lower[k] - tol or e.max > self.limits.upper[k] + tol:
                return False
        return True

    def _plan_target(self) -> None:
        inp = self._input()
        inp.target_position = self._target_q.tolist()
        inp.target_velocity = self._target_dq.tolist()
        traj = self._calc(inp)
        if traj is None and np.any(self._target_dq != 0):
            inp.target_velocity = [0.0] * self.n  # a resting target needs the least room
            traj = self._calc(inp)
        if traj is None:
            self.rejected += 1
            if self._traj is None:
                self._plan_stop()
            return  # keep following the previous, known-safe trajectory
        self._set_traj(traj)

    def _plan_stop(self) -> None:
        if self.at_rest:
            self._traj = None
            return
        inp = self._input()
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.target_velocity = [0.0] * self.n
        inp.target_acceleration = [0.0] * self.n
        traj = self._calc(inp)
        if traj is None:
            # braking at full rate would leave the range: ease into the nearest in-range rest point
            inp = self._input()
            inp.target_position = np.clip(self._q, self.limits.lower, self.limits.upper).tolist()
            inp.target_velocity = [0.0] * self.n
            traj = self._calc(inp)
        if traj is None:
            return  # keep the current trajectory: it is in range by construction
        self._set_traj(traj)

    def _set_traj(self, traj: ruckig.Trajectory) -> None:
        self._traj = traj
        self._traj_t = 0.0

    def _sample(self, t: float) -> None:
        p, v, a = self._traj.at_time(t)[:3]
        self._q = np.asarray(p, float)
        self._dq = np.asarray(v, float)
        self._ddq = np.asarray(a, float)
