"""The paper's planner, for side-by-side comparison (section 5.4 and appendix).

::

    base = BaselinePlanner()
    base.reset(q)
    res = base.update(PlannerInput(t, q, dq, request))     # same contract as CameraPlanner

One step ahead, SciPy SLSQP over the camera position in polar coordinates
``(theta, psi, R)`` about the shoulder ``(0, 0, 0.333)``, with the appendix bounds
``R in (0.36, 0.66)``, ``theta in (-pi/10, 0.4 pi)``, ``psi in (-0.4 pi, 0.4 pi)``, and the
cost of the paper / the prototype::

    J = w_s |x - x_prev|^2 + w_o |unit(g(f - x)) - d|^2 + w_z (|f - x| - D)^2
        + w_p (down . unit(f - x) - sin p*)^2

(``g`` the ground-plane projection; ``w_o`` only with a ``look_dir``, ``w_p`` only with a
pitch target).  The orientation is an exact look-at with the image's horizontal axis
parallel to the ground; looking straight down that is undefined, and the previous
camera x axis is kept.  Orbits follow the prototype's scripted path (a straight line to
the arc start over the first 20 %, then the arc at constant angular speed).  The Cartesian
target becomes joints through damped-least-squares differential IK steps (like the
prototype's servo), clamped to the joint position and velocity limits; it is handed on
as a pose target (velocity 0: the prototype's PID servo drove the pose error, and with it
the commanded velocity, to zero at each planned pose).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from .framing import framing_error
from .request import CameraRequest, PlannerInput, PlanResult

ORIGIN = np.array([0.0, 0.0, 0.333])
BOUNDS = [(-math.pi / 10, 0.4 * math.pi), (-0.4 * math.pi, 0.4 * math.pi), (0.36, 0.66)]
DOWN = np.array([0.0, 0.0, -1.0])
ORIGIN.setflags(write=False)  # module constants, shared: never changed in place
DOWN.setflags(write=False)


def polar_to_cartesian(z) -> np.ndarray:
    theta, psi, R = z
    return ORIGIN + R * np.array([math.cos(theta) * math.cos(psi), math.cos(theta) * math.sin(psi), math.sin(theta)])


def cartesian_to_polar(x) -> np.ndarray:
    d = np.asarray(x, float) - ORIGIN
    R = float(np.linalg.norm(d))
    return np.array([math.asin(max(-1.0, min(1.0, d[2] / max(R, 1e-12)))), math.atan2(d[1], d[0]), R])


def paper_cost(x, x_prev, f, D, look_dir, sin_pitch, w_s, w_o, w_z, w_p) -> float:
    """The paper's cost of camera position ``x`` (terms with weight 0 are skipped)."""
    x = np.asarray(x, float)
    r = np.asarray(f, float) - x
    n = np.linalg.norm(r)
    J = w_s * float(np.sum((x - np.asarray(x_prev, float)) ** 2))
    if w_o and look_dir is not None:
        g = np.array([r[0], r[1]]) / n
        g = g / np.linalg.norm(g)
        J += w_o * float(np.sum((g - np.asarray(look_dir, float)[:2]) ** 2))
    if w_z:
        J += w_z * (n - D) ** 2
    if w_p:
        J += w_p * (float(DOWN @ r) / n - sin_pitch) ** 2
    return float(J)


def look_at(camera: np.ndarray, target: np.ndarray, prev_x_axis: np.ndarray | None = None) -> np.ndarray:
    """Rotation (columns x right, y down, z forward) looking at ``target`` with a level x axis."""
    z = np.asarray(target, float) - np.asarray(camera, float)
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:  # straight down/up: undefined in the paper; keep the last x axis
        x = prev_x_axis if prev_x_axis is not None else np.array([0.0, -1.0, 0.0])
        x = x - z * (x @ z)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class BaselinePlanner:
    """Single-step SLSQP planner of the paper; same ``reset``/``update`` as :class:`CameraPlanner`."""

    #: one waypoint per update: the smoother heads for it (no horizon to follow)
    follows_horizon = False

    @property
    def period(self) -> float:
        """Seconds between updates."""
        return float(self.dt)

    def __init__(self, kin=None, dt: float = 0.1, ik_iterations: int = 3, damping: float = 0.05):
        if kin is None:
            from ..robot.kinematics import default_kinematics

            kin = default_kinematics()
        from ..robot.smoother import camera_limits

        self.kin = kin
        self.dt = dt
        self.limits = camera_limits(kin.limits)
        self.ik_iterations = ik_iterations
        self.damping = damping
        self.reset(None)

    def reset(self, q=None) -> None:
        self._x_prev = None
        self._orbit = None  # (t0, start position)
        self._x_axis = None

    # -- the paper's step ------------------------------------------------------------------
    def target_position(self, t: float, x_now: np.ndarray, req: CameraRequest) -> tuple[np.ndarray, np.ndarray]:
        """(camera position, look-at point) the paper's planner picks for this tick."""
        if req.movement == "orbit" and req.orbit is not None:
            return self._orbit_waypoint(t, x_now, req), np.asarray(req.orbit.center, float)
        self._orbit = None
        w = req.weights
        f = np.asarray(req.subject, float)
        x_prev = x_now if self._x_prev is None else self._x_prev
        look = None if req.look_dir is None else np.asarray(req.look_dir, float)[:2]
        if look is not None:
            look = look / np.linalg.norm(look)
        w_o = w.orientation if look is not None else 0.0
        w_p = w.pitch if req.pitch is not None else 0.0
        sin_p = math.sin(req.pitch) if req.pitch is not None else 0.0
        D = req.desired_distance()
        args = (x_prev, f, D, look, sin_p, w.smooth, w_o, w.distance, w_p)
        z0 = np.clip(cartesian_to_polar(x_now), [b[0] for b in BOUNDS], [b[1] for b in BOUNDS])
        res = minimize(lambda z: paper_cost(polar_to_cartesian(z), *args), z0, method="SLSQP", bounds=BOUNDS,
                       options={"maxiter": 100, "ftol": 1e-9})
        z = res.x if np.all(np.isfinite(res.x)) else z0
        return polar_to_cartesian(z), f

    def _orbit_waypoint(self, t, x_now, req):
        o = req.orbit
        c = np.asarray(o.center, float)
        if self._orbit is None or self._orbit[0] != o.t0:
            d = x_now - c
            self._orbit = (o.t0, x_now.copy(), math.atan2(d[1], d[0]))
        _, p0, az0 = self._orbit
        tau = min(max((t - o.t0) / o.duration, 0.0), 1.0)

        def arc(a):
            return c + o.radius * np.array([math.cos(o.pitch) * math.cos(a), math.cos(o.pitch) * math.sin(a), math.sin(o.pitch)])

        if tau < 0.2:
            return p0 + (arc(az0) - p0) * (tau / 0.2)
        return arc(az0 + o.direction * o.arc * (tau - 0.2) / 0.8)

    # -- servo: Cartesian target -> joints -------------------------------------------------
    def ik_step(self, q: np.ndarray, T_target: np.ndarray) -> np.ndarray:
        lim = self.limits
        q = np.asarray(q, float).copy()
        target = pin.SE3(T_target[:3, :3], T_target[:3, 3])
        for _ in range(self.ik_iterations):
            T = self.kin.camera_pose(q)
            cur = pin.SE3(T[:3, :3], T[:3, 3])
            e = np.concatenate([target.translation - cur.translation, pin.log3(target.rotation @ cur.rotation.T)])
            J = self.kin.camera_jacobian(q)
            dq = J.T @ np.linalg.solve(J @ J.T + self.damping**2 * np.eye(6), e)
            q = np.clip(q + dq, lim.lower, lim.upper)
        return q

    def update(self, inp: PlannerInput) -> PlanResult:
        t0 = time.perf_counter()
        lim = self.limits
        req = inp.request
        q = np.clip(np.asarray(inp.q, float), lim.lower, lim.upper)
        T_now = self.kin.camera_pose(q)
        x_now = T_now[:3, 3]
        x_next, f = self.target_position(inp.t, x_now, req)
        self._x_prev = x_next
        R = look_at(x_next, f, self._x_axis if self._x_axis is not None else T_now[:3, 0])
        self._x_axis = R[:, 0]
        T_target = np.eye(4)
        T_target[:3, :3] = R
        T_target[:3, 3] = x_next
        q_ik = self.ik_step(q, T_target)
        step = np.clip(q_ik - q, -lim.velocity * self.dt, lim.velocity * self.dt)
        q1 = np.clip(q + step, lim.lower, lim.upper)
        # a pose target: the prototype's PID servo drove the pose error (and so the velocity)
        # to zero at each planned pose
        dq1 = np.zeros(7)
        solve_ms = (time.perf_counter() - t0) * 1000.0
        T1 = self.kin.camera_pose(q1)
        subj = np.asarray(req.orbit.center if req.movement == "orbit" and req.orbit is not None else req.subject, float)
        return PlanResult(
            q=q1, dq=dq1, dt=self.dt, trajectory=np.vstack([q, q1]), status="ok", solve_ms=solve_ms,
            framing_error=framing_error(T1, req, subject=subj), camera_position=T1[:3, 3].copy(),
        )
