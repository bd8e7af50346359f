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

Following a whole plan instead of one waypoint (what the session and bench do for our
receding-horizon planner)::

    res = planner.update(PlannerInput(t, out.q, out.dq, request))
    sm.follow(res.trajectory, res.dt)   # C2 reference through the horizon, from the current state
    for _ in range(100):
        out = sm.update()               # Ruckig onto the reference's next sample

``set_target`` is time-optimal: Ruckig reaches the waypoint as fast as the limits allow and,
if no new target comes, brakes, so a 10 Hz waypoint stream accelerates and brakes at full jerk
every cycle.  ``follow`` instead builds a :class:`Reference`: the plan's own quintic spline
through its waypoints (at rest at the horizon's end) plus a quintic correction that starts at
the smoother's current position, velocity *and* acceleration and fades out within ``blend``
(0.15 s), so a re-plan never steps the acceleration and a plan that disagrees with the current
motion is joined smoothly.  At every ``update`` Ruckig computes the jerk-limited trajectory
that reaches the reference's state (position, velocity, acceleration) ``lookahead`` (one
sample) ahead in exactly that time (``minimum_duration``) and the stream takes its first sample.
When the reference is within the limits Ruckig reproduces it; when it is not (a jump, after a
stop) the look-ahead grows until the reference can be reached on time, and Ruckig's limits
win.  Either way only Ruckig's output reaches the arm.

Guarantees, checked on every new trajectory before it is followed:

* velocity, acceleration and jerk stay within :attr:`JointSmoother.limits` (Ruckig);
* positions stay within the position limits.  Community Ruckig bounds position only
  through the target, so targets are clamped into the range, target velocities are clamped
  so that braking from the target fits in the range, and every new trajectory's position
  extrema are checked.  A trajectory that would leave the range is rejected and the smoother
  keeps following the previous (known-safe) trajectory, or brakes.

``intermediate_positions`` is never used.  The trajectory is computed with
``Ruckig.calculate`` and sampled exactly at ``k * dt``.  While following a plan it is
recomputed every sample from the current state (each one checked the same way), so the stream
is C2 with every jerk inside the limit.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import math

import numpy as np
import ruckig
# imported here, not on the first follow(): a cold scipy import inside the 1 kHz loop stalls it
from scipy.interpolate import make_interp_spline

from .kinematics import Limits

#: default look-ahead (s) of :meth:`JointSmoother.follow`: Ruckig aims this far ahead on the
#: reference (one sample: where the reference is within the limits the stream *is* the reference)
LOOKAHEAD = 0.001
#: default time (s) in which a followed reference joins the plan from the current state
BLEND = 0.15


@dataclass(frozen=True)
class SafetyScale:
    """How much of the arm's published limits camera work uses.

    This is the envelope Ruckig enforces on every 1 kHz sample (and franky's own Ruckig on the
    waypoint path, :mod:`.franky_backend`); the planner plans inside it with its own fractions
    (``PlannerConfig.velocity_fraction``, ``acceleration_fraction``, ``cut_acceleration_fraction``).
    """

    velocity: float = 0.5
    acceleration: float = 0.5
    jerk: float = 0.5
    #: rad kept free at each end of every joint's range
    margin: float = 0.02

    def apply(self, limits: Limits) -> Limits:
        return limits.scaled(self.velocity, self.acceleration, self.jerk, margin=self.margin)


#: default for camera moves: half speed, half the acceleration and jerk, 0.02 rad position margin.
#: Half of the published acceleration and jerk leaves every joint a factor of 2 below what
#: libfranka accepts (and the :class:`~stargazer.robot.limits_check.SafetyGate` /
#: ``LimitMonitor`` check against the published values, not these).  It was 0.3 before #14;
#: the planner keeps tracking at 0.24 of the published acceleration, as then, and uses up to 0.4
#: for a second after a cut, which is where the slow settles were (acceleration-bound).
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


class Reference:
    """A C2 joint reference for a plan: the plan's spline plus a blend from the current state.

    ``waypoints[k]`` is planned for ``t0 + times[k]`` (``times`` increasing; entries <= 0 are
    in the past, e.g. the plan's row 0).  The plan's own path is a quintic spline through all
    waypoints, at rest on the last one (and held there).  The reference starts exactly at the
    state ``(q0, dq0, ddq0)`` at ``t0`` and converges onto the plan's spline within ``blend``
    seconds (a quintic correction that starts with the mismatch in position, velocity and
    acceleration and ends at zero with zero rate), so a new plan never steps the acceleration
    and a plan that disagrees with the current motion is joined smoothly instead of at the
    next waypoint.  ``blend=None`` instead interpolates the future waypoints exactly, starting
    in the given state (stiffer: the plan's first step must be feasible from that state)::

        ref = Reference(0.0, q, dq, ddq, trajectory, times=0.1 * np.arange(N + 1), blend=0.15)
        q_ref, dq_ref, ddq_ref = ref.at(0.25)
    """

    def __init__(self, t0: float, q0, dq0, ddq0, waypoints, times, blend: float | None = BLEND):
        q0, dq0, ddq0 = (np.asarray(v, float) for v in (q0, dq0, ddq0))
        y = np.atleast_2d(np.asarray(waypoints, float))
        x = np.asarray(times, float)
        if len(x) != len(y) or len(x) == 0 or np.any(np.diff(x) <= 0) or x[-1] <= 0:
            raise ValueError("a reference needs waypoints at increasing times, the last one in the future")
        zero = np.zeros_like(q0)
        if blend is None:
            # through the future waypoints, starting exactly in the given state
            keep = x > 0.25 * (x[-1] / max(len(x) - 1, 1)) if len(x) > 1 else x > 0
            keep[-1] = True
            x, y = np.concatenate([[0.0], x[keep]]), np.vstack([q0, y[keep]])
            start = [(1, dq0), (2, ddq0)]
        else:
            start = [(3, zero), (4, zero)]
        if len(x) == 1:  # a single waypoint: the plan is to rest there
            x, y = np.array([x[0] - 1.0, x[0]]), np.vstack([y[0], y[0]])
        # the plan's path: free (natural) at its start, at rest at its end
        spl = make_interp_spline(x, y, k=5, bc_type=(start, [(1, zero), (2, zero)]))
        starts = x[:-1]
        # Taylor coefficients per interval: c[i, m] = spl^(m)(x_i) / m!
        self._c = np.stack([spl(starts, m) / math.factorial(m) for m in range(6)], axis=1)
        self._xs = [float(v) for v in starts]  # interval starts, for bisect
        self._xend = float(x[-1])
        self._end = y[-1].copy()
        self.t0 = float(t0)
        # correction e(s) = sum b_m s^m: (q0, dq0, ddq0) - plan at s = 0, down to zero at s = blend
        T = 1e-6 if blend is None else max(float(blend), 1e-6)
        p0, v0, a0 = self._plan(0.0)
        e, v, a = q0 - p0, dq0 - v0, ddq0 - a0
        self._blend = T
        self._b = np.stack([e, v, a / 2,
                            (-20 * e - 12 * v * T - 3 * a * T**2) / (2 * T**3),
                            (30 * e + 16 * v * T + 3 * a * T**2) / (2 * T**4),
                            (-12 * e - 6 * v * T - a * T**2) / (2 * T**5)])
        self.duration = max(self._xend, T)
        self._cb = np.concatenate([self._c, np.broadcast_to(self._b, self._c.shape)], axis=1)  # (n, 12, joints)

    @property
    def t_end(self) -> float:
        """From here on the reference rests at :attr:`end`."""
        return self.t0 + self.duration

    @property
    def end(self) -> np.ndarray:
        return self._end.copy()

    def _poly(self, c: np.ndarray, h: float):
        B = _basis(h)
        r = B @ c  # rows: value, first and second derivative
        return r[0], r[1], r[2]

    def _plan(self, s: float):
        if s >= self._xend:
            z = np.zeros_like(self._end)
            return self._end.copy(), z, z.copy()
        i = max(bisect.bisect_right(self._xs, s) - 1, 0)
        return self._poly(self._c[i], s - self._xs[i])

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at time ``t`` (clamped to the start; at rest after :attr:`t_end`)."""
        s = max(float(t) - self.t0, 0.0)
        if s < self._blend and s < self._xend:
            # the plan and its start correction in one product: [B(h) B(s)] @ [c_i; b]
            i = max(bisect.bisect_right(self._xs, s) - 1, 0)
            r = _basis2(s - self._xs[i], s) @ self._cb[i]
            return r[0], r[1], r[2]
        q, dq, ddq = self._plan(s)
        if s < self._blend:
            e, de, dde = self._poly(self._b, s)
            q, dq, ddq = q + e, dq + de, ddq + dde
        return q, dq, ddq


def _rows(h: float) -> tuple[list, list, list]:
    """Row m evaluates the m-th derivative (m = 0, 1, 2) of ``sum_k c_k h^k`` (k = 0..5)."""
    h2 = h * h
    h3 = h2 * h
    h4 = h3 * h
    return ([1.0, h, h2, h3, h4, h4 * h],
            [0.0, 1.0, 2 * h, 3 * h2, 4 * h3, 5 * h4],
            [0.0, 0.0, 2.0, 6 * h, 12 * h2, 20 * h3])


def _basis(h: float) -> np.ndarray:
    """(3, 6): :func:`_rows` as an array."""
    return np.array(_rows(h))


def _basis2(h: float, s: float) -> np.ndarray:
    """``[_basis(h) _basis(s)]`` (3, 12), built from the rows (no hstack on the 1 kHz path)."""
    a, b = _rows(h), _rows(s)
    return np.array([a[0] + b[0], a[1] + b[1], a[2] + b[2]])


class JointSmoother:
    """Jerk-limited 1 kHz joint stream towards the latest target.

    ``limits`` are the arm's limits; the smoother enforces ``scale.apply(limits)``
    (see :data:`CAMERA_SCALE`; pass ``scale=NO_SCALE`` to use them as given).
    """

    def __init__(self, limits: Limits, q0, dt: float = 0.001, scale: SafetyScale = CAMERA_SCALE,
                 lookahead: float = LOOKAHEAD, blend: float | None = BLEND):
        self.limits = scale.apply(limits)
        self.dt = float(dt)
        #: how far ahead on a followed reference Ruckig aims (s, at least one sample)
        self.lookahead = max(float(lookahead), self.dt)
        #: how long a followed plan's reference takes to converge from the current state onto the plan (s)
        self.blend = None if blend is None else float(blend)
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
        self._ref: Reference | None = None
        self._finp: ruckig.InputParameter | None = None
        self._level = 0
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
        self._ref = None  # a waypoint replaces a followed plan
        self._target_q, self._target_dq = self._clamp(q, dq)
        self._pending = True

    def follow(self, trajectory, dt: float, t0: float | None = None) -> None:
        """Follow a plan: ``trajectory[k]`` is the joint position at ``t0 + k * dt``.

        ``trajectory`` is a planner horizon, (N + 1, n) with row 0 the state the plan started
        from (e.g. ``PlanResult.trajectory`` / ``.dt``); ``t0`` is on this smoother's clock
        (default: now, :attr:`t`).  Waypoints not after now are dropped; the reference starts
        at the smoother's current position, velocity and acceleration, so following a new plan
        never steps the acceleration.  Takes effect at the next :meth:`update`; replaces any
        :meth:`set_target`.  A non-finite or malformed plan is rejected (counted in
        :attr:`rejected`) and the previous target or plan is kept.
        """
        traj = np.asarray(trajectory, float)
        dt = float(dt)
        if traj.ndim != 2 or traj.shape[1] != self.n or len(traj) < 2:
            raise ValueError(f"trajectory must be (N + 1, {self.n}) with N >= 1, got shape {traj.shape}")
        if not (math.isfinite(dt) and dt > 0) or not np.all(np.isfinite(traj)):
            self.rejected += 1
            return
        t0 = self.t if t0 is None else float(t0)
        times = t0 + dt * np.arange(len(traj)) - self.t
        if times[-1] <= 0:  # the whole plan is in the past: rest at its end
            self.set_target(traj[-1])
            return
        lim = self.limits
        pts = np.clip(traj, lim.lower, lim.upper)
        self._ref = Reference(self.t, self._q, self._dq, self._ddq, pts, times, blend=self.blend)
        self._pending = False

    @property
    def following(self) -> bool:
        """True while a plan given to :meth:`follow` is being followed."""
        return self._ref is not None

    def _clamp(self, q, dq):
        """Target (q, dq) clamped into the range, with a speed from which braking fits in it."""
        lim = self.limits
        # np.minimum/np.maximum: the same as np.clip, without its Python overhead (1 kHz path)
        q = np.minimum(np.maximum(q, lim.lower), lim.upper)
        dq = np.minimum(np.maximum(dq, -lim.velocity), lim.velocity)
        lo, hi = self._free_range()
        if (q >= lo).all() and (q <= hi).all():
            return q, dq  # far enough from both ends that braking from full speed fits: no cap
        # braking from (q, dq) must fit in the range: v^2/(2a) + v*a/(2j) <= room
        room = np.where(dq > 0, lim.upper - q, q - lim.lower)
        dq = np.sign(dq) * np.minimum(np.abs(dq), self._max_speed_with_room(np.maximum(room, 0.0)))
        return q, dq

    def reset(self, q, dq=None, ddq=None) -> None:
        """Restart from a measured state (e.g. after a teleport); the target becomes ``q``."""
        q = np.asarray(q, float)
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"reset needs {self.n} finite joint positions")
        self._q = np.clip(q, self.limits.lower, self.limits.upper)
        self._dq = np.zeros(self.n) if dq is None else np.clip(np.asarray(dq, float), -self.limits.velocity, self.limits.velocity)
        self._ddq = np.zeros(self.n) if ddq is None else np.clip(np.asarray(ddq, float), -self.limits.acceleration, self.limits.acceleration)
        self._traj = None
        self._ref = None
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
        """Leave the stop and head for the last target again.

        A plan that was being followed is stale after a stop (the arm stood still while its
        time ran on), so the smoother heads, time-optimally, for the plan's end at rest
        until the next :meth:`follow`.
        """
        if self._stopped:
            self._stopped = False
            if self._ref is not None:
                self._target_q, self._target_dq = self._clamp(self._ref.end, np.zeros(self.n))
                self._ref = None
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
        """The (position, velocity) being steered to: the waypoint, or the followed plan's point ahead."""
        if self._ref is not None:
            q, dq, _ = self._ref.at(self.t + self.lookahead)
            return self._clamp(q, dq)
        return self._target_q.copy(), self._target_dq.copy()

    def output(self) -> SmootherOutput:
        return SmootherOutput(self.t, self._q.copy(), self._dq.copy(), self._ddq.copy())

    # -- update --------------------------------------------------------------------------
    def update(self) -> SmootherOutput:
        """Advance one ``dt`` and return the new sample."""
        if self._ref is not None and not self._stopped:
            if self._plan_follow():
                # a fresh trajectory from this very state: take its first sample (or its end,
                # the reference's next state, when Ruckig reaches that within one sample)
                self.t += self.dt
                self._traj_t = min(self.dt, self._traj.duration)
                self._sample(self._traj_t)
                return self.output()
        elif self._pending and not self._stopped:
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
    def _brake(self) -> tuple:
        """``(limits, b, b^2, 4c, scale, free_lo, free_hi)`` for the current limits, cached.

        Braking from ``v`` (zero acceleration at start) takes ``v^2/(2a) + v*a/(2j)``: with
        ``b = a/(2j)`` and ``c = 1/(2a)`` the largest speed for a given room is
        ``(sqrt(b^2 + 4c room) - b) / (2c)`` (times 0.98).  ``free_lo/hi`` bound the positions
        with room enough for full speed, where :meth:`_clamp` caps nothing.
        """
        consts = getattr(self, "_brake_consts", None)
        if consts is None or consts[0] is not self.limits:
            lim = self.limits
            a, j = lim.acceleration, lim.jerk
            b = a / (2 * j)
            c = 1 / (2 * a)
            bb, c4, scale = b * b, 4 * c, 0.98 / (2 * c)
            room = ((lim.velocity / scale + b) ** 2 - bb) / c4 * (1 + 1e-9) + 1e-12  # speed cap there >= v
            consts = self._brake_consts = (lim, b, bb, c4, scale, lim.lower + room, lim.upper - room)
        return consts

    def _free_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions from which braking from full speed fits in the range (so _clamp caps nothing)."""
        consts = self._brake()
        return consts[5], consts[6]

    def _max_speed_with_room(self, room: np.ndarray) -> np.ndarray:
        """Largest speed from which a stop (zero acceleration at start) fits in ``room``."""
        _, b, bb, c4, scale, _, _ = self._brake()
        return (np.sqrt(bb + c4 * room) - b) * scale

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
        except (RuntimeError, ruckig.RuckigError):  # e.g. a target state that must overshoot a limit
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

    def _plan_follow(self) -> bool:
        """Ruckig from the current state onto the reference, reaching it on time.

        The target is the reference's state ``lookahead`` ahead, to be reached in exactly that
        time (``minimum_duration``).  If the limits make that impossible (a plan that asks
        more than the arm may do, a jump, the way back after a stop), aiming at a fast
        moving point so close would make Ruckig back up for a run-up, so the look-ahead is
        doubled until the reference point can be reached on time, up to the plan's end at
        rest.  The last level found is where the next sample starts searching (one lower).
        Returns whether a new trajectory (starting now) was set.
        """
        ref = self._ref
        if self.t + self.lookahead >= ref.t_end:
            # the plan has run out (no new one came): settle on its end, time-optimally
            self._target_q, self._target_dq = self._clamp(ref.end, np.zeros(self.n))
            self._ref = None
            self._plan_target()
            return False
        inp = self._finp
        if inp is None:
            inp = self._finp = self._input()
        inp.current_position = self._q.tolist()
        inp.current_velocity = self._dq.tolist()
        inp.current_acceleration = self._ddq.tolist()
        lim = self.limits
        level = max(self._level - 1, 0)
        traj = None
        while True:
            horizon = self.lookahead * 2.0**level
            last = self.t + horizon >= ref.t_end
            if last:
                horizon = max(ref.t_end - self.t, self.dt)
            q, dq, ddq = ref.at(self.t + horizon)
            q2, dq2 = self._clamp(q, dq)
            # the reference's acceleration, unless clamping changed the position or velocity
            ddq = np.where((q2 == q) & (dq2 == dq), np.minimum(np.maximum(ddq, -lim.acceleration), lim.acceleration), 0.0)
            inp.target_position = q2.tolist()
            inp.target_velocity = dq2.tolist()
            inp.target_acceleration = ddq.tolist()
            inp.minimum_duration = horizon
            cand = self._calc(inp)
            if cand is None and np.any(ddq != 0):
                inp.target_acceleration = [0.0] * self.n
                cand = self._calc(inp)
            if cand is not None:
                traj = cand
                if cand.duration <= horizon * (1 + 1e-6) + 1e-9:
                    break  # on time
            if last:
                break
            level += 1
        self._level = level
        if traj is None:
            self.rejected += 1
            if self._traj is None:
                self._plan_stop()
            return False  # keep the previous (checked) trajectory
        self._set_traj(traj)
        return True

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
