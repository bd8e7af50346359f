"""The steepest view of a subject the arm can hold: an upper bound for the ``high`` angle.

::

    from stargazer.planner.reach import steepest_view
    view = steepest_view([1.28, 0.0, 0.05])     # a subject at the bench centre, hands height
    view.pitch_deg, view.camera, view.q          # ~41 deg, the camera ~0.9 m away, up at 0.7 m

One small NLP over the seven joint angles (CasADi FK, IPOPT, a few starts): maximise the
pitch of the ray from the camera to the subject, with the subject on the optical axis (the
action shot's centred framing), a level and upright image (the image's x axis horizontal, its
down axis not pointing up), the camera ``table_margin`` above the table, and the planner's
own joint bounds, elbow/wrist margins and manipulability floor
(:class:`~stargazer.planner.mpc.PlannerConfig`).  The answer is what the receding-horizon
planner can reach at best for that subject; the planner tests and ``tools/high_angle_sweep.py``
hold it against what the planner does.

For the bundled scenarios' work areas (subjects 1.26-1.36 m from the robot base) it is 35-42
deg; a subject 0.95 m away (the planner benchmark's top view) can be seen at 60 deg and more.
Reach, not conditioning, sets it: without the manipulability floor it is under 0.5 deg higher.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["SteepestView", "steepest_view", "TOP_SEED"]

#: a posture reaching up and out over the bench, looking down: the first start of the search
TOP_SEED = (0.0, 0.4, 0.0, -0.8, 0.0, 1.2, 0.785)


@dataclass(frozen=True)
class SteepestView:
    """The steepest framed view found: pitch below the horizontal, where the camera is, and ``q``."""

    pitch_deg: float
    camera: np.ndarray
    distance: float
    q: np.ndarray
    manipulability: float


def steepest_view(subject: Sequence[float], config=None, kin=None, min_manipulability: float | None = None,
                  starts: int = 4, seed: int = 0, level_tol_deg: float = 1.0) -> SteepestView | None:
    """The steepest pitch at which the camera can hold ``subject`` centred; None if no start converges.

    ``config`` is a :class:`~stargazer.planner.mpc.PlannerConfig` (its bounds and floor);
    ``min_manipulability`` overrides its floor (0 = none).  ``starts`` random starts besides
    :data:`TOP_SEED` and the planner's rest posture (fixed ``seed``).
    """
    import casadi as ca

    from ..robot.smoother import camera_limits
    from .casadi_fk import CameraFK
    from .mpc import PlannerConfig, _ldl_pivots

    if kin is None:
        from ..robot.kinematics import default_kinematics

        kin = default_kinematics()
    cfg = config or PlannerConfig()
    floor = cfg.min_manipulability if min_manipulability is None else float(min_manipulability)
    fk = CameraFK(kin)
    lim = camera_limits(kin.limits)
    lo, hi = lim.lower.copy(), lim.upper.copy()
    hi[3] = min(hi[3], cfg.elbow_max)
    lo[5] = max(lo[5], cfg.wrist_min)
    s = np.asarray(subject, float).reshape(3)
    from ..workcell import WORKCELL

    q = ca.SX.sym("q", 7)
    x, R = fk.pose(q)
    r = ca.DM(s) - x
    u = r / ca.sqrt(ca.sumsqr(r) + 1e-12)
    g = [ca.sumsqr(ca.mtimes(R.T, u) - ca.DM([0.0, 0.0, 1.0])),  # subject on the optical axis
         R[2, 0] ** 2,                                             # level horizon
         R[2, 1],                                                  # upright: image down is not up
         x[2] - WORKCELL.table_z - cfg.table_margin]
    lbg = [0.0, 0.0, -ca.inf, 0.0]
    ubg = [1e-6, math.sin(math.radians(level_tol_deg)) ** 2, 0.0, ca.inf]
    if floor > 0:
        J = fk._jacobian_sx(q)
        g.append(sum(ca.log(ca.fmax(p, 1e-12)) for p in _ldl_pivots(ca.mtimes(J, J.T))) - 2 * math.log(floor))
        lbg.append(0.0)
        ubg.append(ca.inf)
    solver = ca.nlpsol("steepest_view", "ipopt", {"x": q, "f": u[2], "g": ca.vertcat(*g)},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 300})
    rng = np.random.default_rng(seed)
    best = None
    seeds = [np.asarray(TOP_SEED, float), np.asarray(cfg.rest_q, float)]
    for q0 in seeds + [rng.uniform(lo, hi) for _ in range(starts)]:
        sol = solver(x0=np.clip(q0, lo, hi), lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
        if not solver.stats()["success"]:
            continue
        qs = np.array(sol["x"]).ravel()
        T = kin.camera_pose(qs)
        pitch = math.degrees(math.asin(float(np.clip(-T[2, 2], -1.0, 1.0))))
        if best is None or pitch > best.pitch_deg:
            best = SteepestView(pitch, T[:3, 3].copy(), float(np.linalg.norm(s - T[:3, 3])), qs,
                                kin.manipulability(qs))
    return best
