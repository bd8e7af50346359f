"""The receding-horizon camera planner: one NLP over joint positions, built once.

::

    planner = CameraPlanner()                       # PlannerConfig(horizon=10, dt=0.1, solver="rti")
    planner.reset(q)
    res = planner.update(PlannerInput(t, q, dq, request))
    smoother.set_target(res.q, res.dq)              # the waypoint one dt ahead

The decision variables are the joint positions ``q_1 .. q_N`` (``q_0`` is the measured
configuration); the camera pose at every step comes from the CasADi FK
(:mod:`stargazer.planner.casadi_fk`), so reachability, joint limits and conditioning live
inside the problem instead of in a recovery move.  A shot only changes *parameter values*:
subject position and velocity (constant-velocity prediction over the horizon, or a decaying
one: ``CameraRequest.prediction_tau``), desired
distance, image target and field of view, pitch target, ground-plane look direction, every
weight (0 = off), orbit reference points, keep-out spheres and the table plane.

Costs (mean over the horizon; each scaled so that the default :class:`Weights` balance):

* smoothness (the paper's ``|x_{k+1} - x_k|^2``, plus camera acceleration and joint
  acceleration/jerk, which the paper's single step could not see);
* desired distance ``(|x - s| - D)^2``;
* pitch ``(down . unit(s - x) - sin p*)^2``;
* ground-plane orientation: the camera heading ``h = z_xy - y_xy`` (the optical axis and
  the image's down axis projected on the ground; with a level horizon ``|h| = cos p + sin p
  >= 1`` so it never vanishes, even looking straight down) against ``look_dir``, as
  ``|h| - h . d`` (proportional to ``1 - cos`` of the heading error);
* image framing ``|unit(R^T (s - x)) - d*|^2`` with ``d*`` the ray through ``image_target``,
  weighted by ``zoom^2`` (an angle off-target fills more of a zoomed-in frame);
* level horizon: the square of the camera x axis' z component (well defined everywhere);
* orbit: ``|x - ref_k|^2`` towards the arc reference of each step.

Constraints: joint position bounds, joint velocity and acceleration bounds (first and
second differences, within the smoother's limits so the plan is trackable), and - softened
with exact L1 penalties so the problem is always feasible - keep-out spheres, the table
plane and a floor on the camera manipulability ``sqrt(det(J J^T))`` at selected steps.
Elbow (q4) and wrist (q6) keep a margin from their singular stretched/folded positions as
plain bounds (cheap conditioning proxies); the exact floor is ``log det(J J^T)`` through
a symbolic LDL^T of the 6x6 matrix.

Solvers: ``"rti"`` (default) takes up to ``rti_iter`` (2) Gauss-Newton SQP steps per tick from
the shifted warm start (real-time iteration): exact cost and gradient, Hessian
``J_r^T W J_r`` of the cost's least-squares residuals (no second derivatives of the FK
chain, constraint curvature dropped), QP solved by DAQP, backtracking on the exact cost with
the soft constraints' slacks reset to the least feasible value.  The linear constraints
(joint, velocity and acceleration limits) hold exactly after any step.  A failed QP or a
step that lowers nothing falls back to IPOPT on the same NLP (``rti_fallbacks`` counts it).
``"ipopt"`` solves the NLP with the exact Hessian instead.  Soft constraints share one slack
per kind over the horizon (each sphere, the table, each manipulability step): an exact L1
penalty on the worst violation, and 6 slacks instead of 42 (the QP went from 2.6 to 0.5 ms).

Solver failure or timeout never raises: the result has status ``"fallback"`` and follows
the previous plan, shifted by one step and slowed down (velocities decay geometrically),
so the arm neither jumps nor leaves its limits.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .casadi_fk import CameraFK
from .framing import desired_direction, framing_error
from .request import BASE_FOV_DEG, CameraRequest, OrbitSpec, PlannerInput, PlanResult

FAR = 1.0e3  # where unused keep-out spheres are parked


@dataclass
class PlannerConfig:
    horizon: int = 10
    dt: float = 0.1
    #: rti (default: Gauss-Newton real-time iterations with a DAQP QP, IPOPT when a step is
    #: rejected) | ipopt (exact-Hessian interior point) | sqpmethod | fatrop.
    #: ``stargazer bench planner --quick``: rti CPU p50 ~1.8x the baseline vs ipopt ~3.7x, same framing
    solver: str = "rti"
    max_iter: int = 8
    #: use the iterate when IPOPT stops at ``max_iter`` (if it is within every limit)
    accept_capped: bool = True
    #: wall-clock budget per solve (s); beyond it the solve counts as failed
    time_limit: float = 0.05
    max_keepouts: int = 3
    #: keep the camera this far above the table plane (m)
    table_margin: float = 0.08
    #: floor on sqrt(det(J J^T)) of the camera frame
    min_manipulability: float = 0.02
    #: horizon steps (1-based, -1 = last) carrying the exact manipulability floor.  Only step 1
    #: is ever executed, so constraining it bounds every waypoint the arm receives; the last
    #: step keeps the plan heading somewhere well-conditioned.
    manipulability_steps: tuple[int, ...] = (1, -1)
    #: "rti" only: when the shifted warm start needs more soft-constraint slack than this
    #: (summed), hold its steps from the first one below the manipulability floor on
    #: (:meth:`CameraPlanner._reseeded`; 0 = always the shifted plan, the behaviour before #14)
    reseed_slack: float = 0.01
    #: conditioning proxies: elbow q4 <= elbow_max, wrist q6 >= wrist_min (rad)
    elbow_max: float = -0.35
    wrist_min: float = 0.35
    #: fraction of the smoother's (camera-scaled) velocity limits the plan may use
    velocity_fraction: float = 0.9
    #: fraction of the smoother's acceleration limits the plan may use (second differences; 0 = no bound).
    #: 0.48 of the camera scale's 0.5 (robot/smoother.py ``CAMERA_SCALE``) is 0.24 of the arm's
    #: published limits: what tracking used before #14 (0.8 x 0.3)
    acceleration_fraction: float = 0.48
    #: for ``cut_s`` after the request's shot changes (a cut to another subject), the plan may
    #: use this fraction instead: 0.4 of the published limits (#14: the slow settles were cuts
    #: across the bench, bound by acceleration at 0.24; a second's burst at 0.4 shortens them by
    #: about a fifth, while tracking keeps its gentler bound and its jerk)
    cut_acceleration_fraction: float = 0.8
    cut_s: float = 1.0
    #: velocity decay per step of the fallback plan
    fallback_decay: float = 0.6
    #: how old (s) the request's subject position is when the plan starts (the sensing stack's
    #: latency: a simulated or UDP frame is stamped on arrival, about 50 ms after capture); the
    #: subject's velocity is carried over that time too, so the camera aims where the subject is
    #: when it gets there (latency-compensated prediction; 0 = none)
    latency: float = 0.0
    #: a truck (``CameraRequest.movement == "truck"``: a finger sweeping at a steady speed):
    #: the smoothness term penalises the camera's velocity *relative to the subject's* (the
    #: camera is meant to move with it) instead of its absolute velocity, and the sweep's
    #: velocity is carried over ``truck_latency`` (s) of sensing too (#14: the truck trailed
    #: the finger by 3-10 % of width, the sensing latency and the pull of an absolute
    #: velocity penalty).  False: a truck is planned like any tracked subject
    truck_follow: bool = True
    truck_latency: float = 0.05
    #: a truck whose subject stops (its velocity falls from above ``truck_stop_speed`` m/s to at most
    #: that: the sweep ended, the point holds) weighs framing by ``truck_stop_framing`` for
    #: ``truck_stop_s``, so the camera turns back to the end of the sweep at once (#14: the plan made
    #: the tick before the stop was known ran on with the sweep, 16 % of the width past its end on
    #: clay at tight framing; under the usual weights the camera took two more ticks to turn back,
    #: 12 % at the first; the acceleration bound was not what held it).  1: no change
    truck_stop_framing: float = 4.0
    truck_stop_s: float = 0.3
    truck_stop_speed: float = 0.05
    #: weight of the orbit reference term (used when movement == "orbit")
    orbit_weight: float = 20.0
    level_weight: float = 50.0
    #: rest posture and its (small) weight: resolves the 7th degree of freedom
    rest_q: tuple[float, ...] = (0.0, 0.0, 0.0, -2.0, 0.0, 2.3, 0.785)
    rest_weight: float = 2e-3
    ipopt_options: dict = field(default_factory=dict)
    #: "rti" only: Gauss-Newton SQP iterations per tick (real-time iteration), QP solver,
    #: stop when a step moves no joint more than this (rad), Levenberg term on the joints
    rti_iter: int = 2
    qpsol: str = "daqp"
    #: one slack per soft-constraint kind shared over the horizon (else one per row and step);
    #: None = shared for "rti" only (IPOPT keeps its per-row slacks: with shared ones its capped
    #: iterates level the horizon less well looking straight down)
    shared_slacks: bool | None = None
    #: options for the QP solver (CasADi conic options; e.g. {"daqp": {"eps_prox": 0.0}})
    qpsol_options: dict = field(default_factory=dict)
    rti_step_tol: float = 1e-3
    rti_regularization: float = 1e-6
    #: "rti" only: solve with IPOPT when the RTI step fails (QP failure, no cost decrease)
    rti_fallback_ipopt: bool = True
    #: compile the NLP's functions to C with CasADi's JIT (needs a C compiler; falls back if none)
    jit: bool = False


# scales that make the default weights (smooth 1, distance 0.2, pitch 1, orientation 0.5,
# framing 1) comparable: ~3 % of width off-target costs about as much as 4 cm of distance error
_S_DIST = 10.0
_S_PITCH = 5.0
_S_ORIENT = 5.0
_S_FRAME = 100.0
_S_VEL = 0.5  # camera speed (m/s)^2
_S_ACC = 0.05  # camera acceleration (m/s^2)^2
_S_QACC = 0.01  # joint acceleration
_S_QJERK = 1e-4  # joint jerk
_S_QVEL = 0.01  # joint speed
_RHO = 1.0e3  # L1 penalty on slack of soft constraints


def _zoom_gain(req: CameraRequest) -> float:
    """How much a framing angle counts at the request's field of view, relative to zoom 1."""
    base = math.tan(math.radians(BASE_FOV_DEG) / 2.0)
    t = math.tan(float(req.fov) / 2.0)
    return float((base / t) ** 2) if math.isfinite(t) and t > 1e-6 else 1.0


def _snorm(v, eps=1e-6):
    return ca.sqrt(ca.sumsqr(v) + eps)


def _ldl_pivots(M):
    n = M.shape[0]
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s = s - L[j][k] ** 2 * D[k]
        D[j] = s
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k] * D[k]
            L[i][j] = s / D[j]
    return D


class _Params:
    """Named slices of the parameter vector."""

    def __init__(self):
        self.slices: dict[str, slice] = {}
        self.n = 0

    def add(self, name, size):
        self.slices[name] = slice(self.n, self.n + size)
        self.n += size

    def sym(self, P, name):
        return P[self.slices[name]]


class CameraPlanner:
    """Receding-horizon planner; ``update`` re-solves the same NLP with new parameters."""

    #: the smoother follows the whole planned horizon (``PlanResult.trajectory``)
    follows_horizon = True

    @property
    def period(self) -> float:
        """Seconds between updates (one horizon step)."""
        return float(self.config.dt)

    def __init__(self, kin=None, config: PlannerConfig | None = None):
        if kin is None:
            from ..robot.kinematics import default_kinematics

            kin = default_kinematics()
        self.kin = kin
        self.config = config or PlannerConfig()
        if self.config.horizon < 1:
            raise ValueError("horizon must be >= 1")
        from ..robot.smoother import camera_limits

        self.limits = camera_limits(kin.limits)
        self.fk = CameraFK(kin)
        #: path of the compiled NLP library when ``config.jit`` found a compiler
        self.compiled: str | None = None
        self._build()
        self._fail_next = 0
        #: solves stopped at ``max_iter`` whose (feasible) iterate was used
        self.capped = 0
        #: "rti" ticks whose GN step was rejected and IPOPT solved instead
        self.rti_fallbacks = 0
        #: "rti" ticks whose warm start was cut below the manipulability floor (:meth:`_reseeded`)
        self.reseeds = 0
        #: why the last fallback happened (solver status), for logs and benchmarks
        self.last_failure: str | None = None
        self._orbit_starts: dict[float, tuple[float, np.ndarray]] = {}
        self.reset(None)

    # -- public API ---------------------------------------------------------------------
    def reset(self, q=None) -> None:
        """Forget the previous plan (and warm start); ``q`` seeds the next warm start."""
        self._prev: np.ndarray | None = None
        self._lam_x = None
        self._lam_g = None
        if q is not None:
            q = np.clip(np.asarray(q, float), self.limits.lower, self.limits.upper)
            self._prev = np.tile(q, (self.config.horizon + 1, 1))
        self._orbit_starts.clear()
        #: the last request's shot, and when it changed (a cut: :attr:`PlannerConfig.cut_s`)
        self._shot: str | None = None
        self._cut_t = -math.inf
        self._truck_speed = 0.0  # the last request's truck subject speed (0: not a truck)
        self._stop_t = -math.inf  # when a truck's subject last stopped (:attr:`PlannerConfig.truck_stop_framing`)

    def _truck_stopped(self, req: CameraRequest) -> bool:
        """True when ``req`` is a truck whose subject has just stopped (:attr:`PlannerConfig.truck_stop_framing`)."""
        cfg = self.config
        vs = np.asarray(req.subject_velocity, float)
        speed = float(np.linalg.norm(vs)) if req.movement == "truck" and np.all(np.isfinite(vs)) else 0.0
        was, self._truck_speed = self._truck_speed, speed
        return bool(cfg.truck_follow and req.movement == "truck" and was > cfg.truck_stop_speed >= speed)

    def fail_next(self, n: int = 1) -> None:
        """Test hook: make the next ``n`` solves fail as if the solver had timed out."""
        self._fail_next += int(n)

    def update(self, inp: PlannerInput) -> PlanResult:
        cfg = self.config
        N, dt = cfg.horizon, cfg.dt
        lim = self.limits
        q0 = np.clip(np.asarray(inp.q, float), lim.lower, lim.upper)
        vmax = lim.velocity * cfg.velocity_fraction
        dq0 = np.clip(np.asarray(inp.dq, float), -vmax, vmax)
        req = inp.request
        if self._prev is None:
            self._prev = np.tile(q0, (N + 1, 1))
        warm = self._shifted(q0)
        if req.shot != self._shot:
            self._shot, self._cut_t = req.shot, float(inp.t) if self._shot is not None else -math.inf
        if self._truck_stopped(req):
            self._stop_t = float(inp.t)
        self._lbg, self._ubg = self._gbounds[int(float(inp.t) - self._cut_t < cfg.cut_s)]
        t_start = time.perf_counter()
        status = "ok"
        sol_q = None
        cost = float("nan")
        try:
            if not np.all(np.isfinite(q0)) or not np.all(np.isfinite(req.subject)):
                raise _SolveFailed("non-finite input")
            p = self._parameters(inp.t, q0, dq0, req)
            lbx, ubx = self._bounds(q0)
            x0 = np.concatenate([np.clip(warm[1:].ravel(), lbx[: 7 * N], ubx[: 7 * N]), np.zeros(self._nslack)])
            x0 = self._reseeded(x0, p)
            if self._fail_next > 0:
                self._fail_next -= 1
                raise _SolveFailed("injected failure")
            kw = {}
            if self._lam_x is not None and cfg.solver in ("ipopt", "rti"):
                kw = {"lam_x0": self._lam_x, "lam_g0": self._lam_g}
            sol = None
            if cfg.solver == "rti":
                try:
                    xr, fr = self._solve_rti(x0, p, lbx, ubx)
                    sol = {"x": xr, "f": fr, "lam_x": np.zeros(xr.size), "lam_g": np.zeros(self._lbg.size)}
                    stats = {"success": True, "return_status": "rti"}
                except _SolveFailed as err:
                    self.last_failure = f"rti: {err}"
                    self.rti_fallbacks += 1
                    if not cfg.rti_fallback_ipopt:
                        raise
            if sol is None:
                sol = self._solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg, **kw)
                stats = self._solver.stats()
            elapsed = time.perf_counter() - t_start
            x = np.array(sol["x"]).ravel()
            Q = x[: 7 * N].reshape(N, 7)
            rstatus = stats.get("return_status")
            ok = bool(stats.get("success", False)) or rstatus == "Solved_To_Acceptable_Level"
            if not ok and rstatus in _CAPPED and cfg.accept_capped:
                # real-time iteration: a capped but feasible iterate improves on the warm start,
                # and the next tick continues from it (the limits are checked below).  Stopped
                # by the clock counts too: on a loaded machine, discarding it would freeze the
                # camera (fallback -> cold multipliers -> slower solve -> fallback ...)
                ok = True
                self.capped += 1
            if not ok or elapsed > cfg.time_limit * 1.5 or not np.all(np.isfinite(Q)):
                raise _SolveFailed(str(stats.get("return_status", "failed")))
            sol_q = np.vstack([q0, Q])
            if not self._within_limits(sol_q, vmax):
                raise _SolveFailed("solution outside limits")
            cost = float(sol["f"])
            if stats.get("return_status") != "rti":
                self._lam_x = np.array(sol["lam_x"]).ravel()
                self._lam_g = np.array(sol["lam_g"]).ravel()
            else:  # IPOPT multipliers from an older tick would be stale
                self._lam_x = self._lam_g = None
        except _SolveFailed as err:
            self.last_failure = str(err)
            self._lam_x = self._lam_g = None
            status = "fallback"
            sol_q = self._fallback(q0, dq0, warm)
        solve_ms = (time.perf_counter() - t_start) * 1000.0
        self._prev = sol_q
        q1 = sol_q[1]
        q2 = sol_q[2] if N >= 2 else sol_q[1] + (sol_q[1] - sol_q[0])
        dq1 = np.clip((q2 - sol_q[0]) / (2 * dt), -vmax, vmax)
        T1 = self.kin.camera_pose(q1)
        subj = np.asarray(req.subject, float) + np.asarray(req.subject_velocity, float) * self._leads(req)[0]
        if req.movement == "orbit" and req.orbit is not None:
            subj = np.asarray(req.orbit.center, float)
        fe = framing_error(T1, req, subject=subj)
        return PlanResult(
            q=q1.copy(),
            dq=dq1,
            dt=dt,
            trajectory=sol_q.copy(),
            status=status,
            solve_ms=solve_ms,
            cost=cost,
            framing_error=fe,
            camera_position=T1[:3, 3].copy(),
        )

    def _leads(self, req: CameraRequest) -> np.ndarray:
        """:meth:`prediction_leads` for ``req``, with a truck's own latency (``truck_latency``)."""
        cfg = self.config
        if req.movement == "truck" and cfg.truck_follow:
            return self.prediction_leads(req.prediction_tau, latency=max(float(cfg.latency), float(cfg.truck_latency)))
        return self.prediction_leads(req.prediction_tau)

    def prediction_leads(self, tau: float | None = None, latency: float | None = None) -> np.ndarray:
        """How far (s) along its measured velocity the subject is predicted at steps 1..N.

        Constant velocity (``k * dt + latency``; ``latency`` defaults to :attr:`PlannerConfig.latency`) when ``tau``
        (``CameraRequest.prediction_tau``) is None; otherwise the velocity decays with that
        time constant, ``tau (1 - exp(-(k dt + latency) / tau))``, and ``tau = 0`` predicts no
        motion.  Hands move in short reaches, and a
        velocity estimated from noisy frames says little about where they are a second later.
        """
        cfg = self.config
        lat = cfg.latency if latency is None else latency
        k = np.arange(1, cfg.horizon + 1) * cfg.dt + max(float(lat), 0.0)
        if tau is None or not math.isfinite(tau):
            return k
        if tau <= 0:
            return np.zeros_like(k)
        return tau * (1.0 - np.exp(-k / tau))

    def _reseeded(self, x0, p):
        """The shifted warm start, cut where it falls below the manipulability floor ("rti" only).

        Only steps 1 and N carry the floor, so a plan can pass through a singular stretch in
        between and end beyond it.  Shifted tick after tick, such a plan keeps its last step
        below the floor; the slack's ``_RHO`` penalty then swamps every other term and the
        camera stays put (a lego take held a high angle at 34 deg where 42 deg was reachable,
        at a cost of ~450).  When the shifted plan needs more slack than ``reseed_slack``, its
        steps from the first one below the floor on are held at the step before, if that
        lowers the merit; :attr:`reseeds` counts it.
        """
        cfg = self.config
        if cfg.solver != "rti" or cfg.reseed_slack <= 0:
            return x0
        N = cfg.horizon
        slack, f = self._least_slacks(x0, p)
        if float(np.sum(slack)) <= cfg.reseed_slack:
            return x0
        Q = x0[: 7 * N].reshape(N, 7)
        low = next((k for k in range(N) if self.kin.manipulability(Q[k]) < cfg.min_manipulability), None)
        if not low:  # none below the floor, or already step 1: nothing to cut
            return x0
        cut = Q.copy()
        cut[low:] = Q[low - 1]
        xc = np.concatenate([cut.ravel(), x0[7 * N:]])
        if self._least_slacks(xc, p)[1] >= f:
            return x0
        self.reseeds += 1
        return xc

    # -- fallback -------------------------------------------------------------------------
    def _shifted(self, q0):
        """The previous plan shifted one step, re-anchored at the measured ``q0``."""
        prev = self._prev
        steps = np.diff(prev, axis=0)  # N velocities * dt
        steps = np.vstack([steps[1:], steps[-1:]])
        out = q0 + np.vstack([np.zeros(7), np.cumsum(steps, axis=0)])
        return np.clip(out, self.limits.lower, self.limits.upper)

    def _fallback(self, q0, dq0, warm):
        """Follow the shifted previous plan, slowing down: no jump, always within limits."""
        cfg = self.config
        vmax = self.limits.velocity * cfg.velocity_fraction
        steps = np.diff(warm, axis=0)
        # never faster than the current motion either: start from the measured velocity
        out = [q0]
        decay = cfg.fallback_decay
        for k in range(cfg.horizon):
            step = steps[k] * decay ** (k + 1)
            if k == 0:
                step = 0.5 * (step + dq0 * cfg.dt * decay)
            step = np.clip(step, -vmax * cfg.dt, vmax * cfg.dt)
            out.append(np.clip(out[-1] + step, self.limits.lower, self.limits.upper))
        return np.array(out)

    def _within_limits(self, traj, vmax, tol=1e-6):
        lim = self.limits
        if np.any(traj < lim.lower - tol) or np.any(traj > lim.upper + tol):
            return False
        return bool(np.all(np.abs(np.diff(traj, axis=0)) <= vmax * self.config.dt + tol))

    # -- orbit ----------------------------------------------------------------------------
    def orbit_reference(self, orbit: OrbitSpec, t: float, camera_now: np.ndarray) -> np.ndarray:
        """Camera reference on the arc at time ``t`` (start azimuth remembered per ``orbit.t0``)."""
        c = np.asarray(orbit.center, float)
        key = float(orbit.t0)
        if key not in self._orbit_starts:
            d = camera_now - c
            self._orbit_starts[key] = (math.atan2(d[1], d[0]), camera_now.copy())
            for old in [k for k in self._orbit_starts if k != key]:
                del self._orbit_starts[old]
        az0, p0 = self._orbit_starts[key]
        tau = min(max((t - orbit.t0) / max(orbit.duration, 1e-6), 0.0), 1.0)
        s = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau)  # minimum-jerk progress along the arc
        az = az0 + orbit.direction * orbit.arc * s
        on_arc = c + orbit.radius * np.array(
            [math.cos(orbit.pitch) * math.cos(az), math.cos(orbit.pitch) * math.sin(az), math.sin(orbit.pitch)]
        )
        # ease from where the camera was onto the arc over the first 20 % (no kink at the start)
        b = min(tau / 0.2, 1.0)
        b = b * b * (3 - 2 * b)
        return (1 - b) * p0 + b * on_arc

    # -- NLP ------------------------------------------------------------------------------
    def _build(self):
        cfg = self.config
        N, dt, K = cfg.horizon, cfg.dt, cfg.max_keepouts
        P = _Params()
        for name, size in [
            ("q0", 7), ("dq0", 7), ("s", 3), ("vs", 3), ("lead", N), ("D", 1), ("dcam", 3), ("sinp", 1), ("look", 2),
            ("w_smooth", 1), ("w_dist", 1), ("w_pitch", 1), ("w_orient", 1), ("w_frame", 1), ("w_level", 1),
            ("w_ref", 1), ("ref", 3 * N), ("spheres", 4 * K), ("table_z", 1), ("x0", 3), ("vc0", 3), ("vref", 3),
        ]:
            P.add(name, size)
        self._P = P
        p = ca.SX.sym("p", P.n)
        g = lambda n: P.sym(p, n)  # noqa: E731
        Q = ca.SX.sym("Q", 7 * N)
        msteps = sorted({k if k > 0 else N + 1 + k for k in cfg.manipulability_steps} & set(range(1, N + 1)))
        shared = cfg.shared_slacks if cfg.shared_slacks is not None else cfg.solver == "rti"
        if shared:
            # one slack per soft constraint *kind* (each keep-out sphere, the table, each
            # manipulability step), shared by its rows over the horizon: an exact L1 penalty on
            # the worst violation.  6 slacks instead of 42 keeps the QP/KKT systems small (an
            # active-set QP would otherwise spend an iteration on each slack's bound).
            n_slack = K + 1 + len(msteps)
        else:
            n_slack = N * K + N + len(msteps)
        S = ca.SX.sym("S", n_slack)
        slack_of = []  # slack index of each soft row
        self._nslack = n_slack
        q0, dq0 = g("q0"), g("dq0")
        qs = [q0] + [Q[7 * k : 7 * k + 7] for k in range(N)]
        rest = ca.DM(cfg.rest_q)
        J = 0
        cons = []
        x_prev, vc_prev = g("x0"), g("vc0")
        v_prev = dq0
        a_prev = ca.DM.zeros(7)
        spheres = g("spheres")
        ref = g("ref")
        look = g("look")
        down = ca.DM([0, 0, -1])
        si = 0
        res, orient_rows = [], []
        for k in range(1, N + 1):
            qk = qs[k]
            x, R = self.fk.pose(qk)
            s_k = g("s") + g("vs") * g("lead")[k - 1]
            v = (qk - qs[k - 1]) / dt
            a = (v - v_prev) / dt
            vc = (x - x_prev) / dt
            ac = (vc - vc_prev) / dt
            vrel = vc - g("vref")  # the camera's velocity against its reference (0, or a truck's subject)
            smooth = (
                _S_VEL * ca.sumsqr(vrel) + _S_ACC * ca.sumsqr(ac) + _S_QACC * ca.sumsqr(a)
                + _S_QJERK * ca.sumsqr((a - a_prev) / dt) + _S_QVEL * ca.sumsqr(v)
            )
            r = s_k - x
            dist = _snorm(r)
            u = r / dist
            frame = ca.sumsqr(ca.mtimes(R.T, u) - g("dcam"))
            pitch = (ca.dot(down, u) - g("sinp")) ** 2
            h = R[0:2, 2] - R[0:2, 1]
            orient = _snorm(h) - ca.dot(h, look)
            level = R[2, 0] ** 2
            # least-squares residuals of the same terms (Gauss-Newton Hessian for the RTI solver)
            sw = g("w_smooth")
            res += [
                ca.sqrt(sw * _S_VEL) * vrel, ca.sqrt(sw * _S_ACC) * ac, ca.sqrt(sw * _S_QACC) * a,
                ca.sqrt(sw * _S_QJERK) * (a - a_prev) / dt, ca.sqrt(sw * _S_QVEL) * v,
                ca.sqrt(g("w_dist") * _S_DIST) * (dist - g("D")),
                ca.sqrt(g("w_pitch") * _S_PITCH) * (ca.dot(down, u) - g("sinp")),
                ca.sqrt(g("w_frame") * _S_FRAME) * (ca.mtimes(R.T, u) - g("dcam")),
                ca.sqrt(g("w_level")) * R[2, 0],
                ca.sqrt(g("w_ref")) * (x - ref[3 * (k - 1) : 3 * k]),
                math.sqrt(cfg.rest_weight) * (qk - rest),
            ]
            # |h| - h.d is not a square; its Hessian in h is w n n^T / |h| (n normal to h), PSD:
            # one GN row sqrt(w / (2 |h|)) n^T dh/dq
            hn = _snorm(h)
            nvec = ca.vertcat(-h[1], h[0]) / hn
            orient_rows.append(ca.sqrt(g("w_orient") * _S_ORIENT / (2 * hn)) * ca.mtimes(nvec.T, ca.jacobian(h, Q)))
            J += (
                g("w_smooth") * smooth
                + g("w_dist") * _S_DIST * (dist - g("D")) ** 2
                + g("w_pitch") * _S_PITCH * pitch
                + g("w_orient") * _S_ORIENT * orient
                + g("w_frame") * _S_FRAME * frame
                + g("w_level") * level
                + g("w_ref") * ca.sumsqr(x - ref[3 * (k - 1) : 3 * k])
                + cfg.rest_weight * ca.sumsqr(qk - rest)
            )
            for j in range(K):
                c = spheres[4 * j : 4 * j + 3]
                rad = spheres[4 * j + 3]
                sj = j if shared else si
                cons.append(ca.sumsqr(x - c) - rad**2 + S[sj])
                slack_of.append(sj)
                si += 1
            sj = K if shared else si
            cons.append(x[2] - g("table_z") - cfg.table_margin + S[sj])
            slack_of.append(sj)
            si += 1
            if k in msteps:
                Jk = self.fk._jacobian_sx(qk)
                piv = _ldl_pivots(ca.mtimes(Jk, Jk.T))
                sj = K + 1 + msteps.index(k) if shared else si
                cons.append(sum(ca.log(ca.fmax(d, 1e-12)) for d in piv) - 2 * math.log(cfg.min_manipulability) + S[sj])
                slack_of.append(sj)
                si += 1
            x_prev, vc_prev, v_prev, a_prev = x, vc, v, a
        J = J / N + _RHO * ca.sum1(S)
        # velocity limits as linear constraints on the differences
        for k in range(1, N + 1):
            cons.append(qs[k] - qs[k - 1])
        # acceleration limits on the second differences (v_0 is the measured velocity)
        for k in range(1, N + 1 if cfg.acceleration_fraction > 0 else 1):
            v_prev_k = dq0 if k == 1 else (qs[k - 1] - qs[k - 2]) / dt
            cons.append((qs[k] - qs[k - 1]) / dt - v_prev_k)
        gvec = ca.vertcat(*cons)
        self._slack_of = np.array(slack_of, dtype=int)
        n_soft = N * K + N + len(msteps)
        vmax = self.limits.velocity * cfg.velocity_fraction * dt
        na = N if cfg.acceleration_fraction > 0 else 0
        #: constraint bounds while tracking [0] and for ``cut_s`` after a cut [1]
        self._gbounds = []
        for frac in (cfg.acceleration_fraction, max(cfg.cut_acceleration_fraction, cfg.acceleration_fraction)):
            amax = self.limits.acceleration * frac * dt
            self._gbounds.append((np.concatenate([np.zeros(n_soft), np.tile(-vmax, N), np.tile(-amax, na)]),
                                  np.concatenate([np.full(n_soft, np.inf), np.tile(vmax, N), np.tile(amax, na)])))
        self._lbg, self._ubg = self._gbounds[0]
        nlp = {"x": ca.vertcat(Q, S), "p": p, "f": J, "g": gvec}
        self._solver = self._make_solver(nlp)
        self._cost_fn = ca.Function("cost", [nlp["x"], p], [J, ca.gradient(J, nlp["x"])], ["x", "p"], ["f", "grad"])
        if cfg.solver == "rti":
            self._build_rti(nlp, res, orient_rows, n_soft)

    def _build_rti(self, nlp, res, orient_rows, n_soft):
        """Gauss-Newton SQP data: one compiled function gives f, grad f, g, dg/dx and the GN Hessian.

        ``H = (2/N) J_r^T J_r`` over the least-squares residuals ``r`` of the cost (the same
        terms as ``f``, so the objective and gradient stay exact; only second derivatives of
        the FK chain and the constraints' curvature are left out), plus a PSD term for the
        heading cost and a tiny regularisation on the slacks.  Its sparsity never changes,
        so the QP solver is built once.
        """
        cfg = self.config
        N = cfg.horizon
        x, p, f, gvec = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        nq = 7 * N
        rows = [ca.jacobian(ca.vertcat(*res), x)]
        rows += [ca.horzcat(r, ca.SX(1, self._nslack)) for r in orient_rows]
        Jr = ca.vertcat(*rows)
        reg = ca.DM(np.concatenate([np.full(nq, cfg.rti_regularization), np.full(self._nslack, 1e-6)]))
        H = (2.0 / N) * ca.mtimes(Jr.T, Jr) + ca.diag(reg)
        H = ca.triu(H) + ca.triu(H, False).T  # exact symmetry for the QP solver
        Jg = ca.jacobian(gvec, x)
        qp_fn = ca.Function("camera_rti", [x, p], [f, ca.gradient(f, x), gvec, Jg, H], ["x", "p"],
                            ["f", "grad", "g", "jac_g", "hess"])
        merit_fn = ca.Function("camera_merit", [x, p], [f, gvec[:n_soft]], ["x", "p"], ["f", "g_soft"])
        if cfg.jit:
            lib = _compiled_functions([qp_fn, merit_fn], "camera_rti")
            if lib is not None:
                qp_fn = ca.external("camera_rti", lib)
                merit_fn = ca.external("camera_merit", lib)
        self._rti_fn, self._merit_fn = qp_fn, merit_fn
        self._n_soft = n_soft
        qopts = {"error_on_fail": False}
        if cfg.qpsol == "qpoases":
            qopts.update({"printLevel": "none", "sparse": False})
        elif cfg.qpsol == "osqp":
            qopts.update({"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polish": True,
                                   "max_iter": 4000}, "warm_start_primal": True})
        elif cfg.qpsol == "qrqp":
            qopts.update({"print_iter": False, "print_header": False})
        elif cfg.qpsol == "hpipm":
            qopts.update({"hpipm": {"mode": "speed"}})
        for k, v in cfg.qpsol_options.items():
            qopts[k] = {**qopts.get(k, {}), **v} if isinstance(v, dict) else v
        self._qp = ca.conic("camera_qp", cfg.qpsol, {"h": H.sparsity(), "a": Jg.sparsity()}, qopts)

    def _solve_rti(self, x0, p, lbx, ubx):
        """Real-time iterations: ``rti_iter`` Gauss-Newton SQP steps from the shifted warm start.

        Each step solves the QP of the GN model (linear constraints - joint bounds, velocity
        and acceleration limits - hold exactly after any step; the soft constraints'
        slacks are then reset to the least that makes them hold), with a backtracking line
        search on the exact cost.  Returns ``(x, f)`` or raises :class:`_SolveFailed` when a
        QP fails or no step lowers the cost, so the caller can try IPOPT.
        """
        cfg = self.config
        ns, nsoft = self._nslack, self._n_soft
        nq = x0.size - ns
        x = x0.copy()
        # start from the least feasible slacks
        x[nq:] = self._least_slacks(x, p)[0]
        f = None
        for it in range(cfg.rti_iter):
            f, grad, gv, Jg, H = self._rti_fn(x, p)
            f = float(f)
            gv = np.array(gv).ravel()
            sol = self._qp(h=H, g=grad, a=Jg, lba=self._lbg - gv, uba=self._ubg - gv, lbx=lbx - x, ubx=ubx - x)
            if not self._qp.stats().get("success", False):
                raise _SolveFailed(f"QP {self._qp.stats().get('return_status', 'failed')}")
            d = np.array(sol["x"]).ravel()
            if not np.all(np.isfinite(d)):
                raise _SolveFailed("QP step not finite")
            pred = float(np.dot(np.array(grad).ravel(), d))  # first-order decrease (< 0)
            alpha, accepted = 1.0, False
            while alpha > 0.1:
                xt = x + alpha * d
                sl, ft = self._least_slacks(xt, p)
                if ft <= f + 1e-4 * alpha * min(pred, 0.0) + 1e-9:
                    xt[nq:] = sl
                    x, f, accepted = xt, ft, True
                    break
                alpha *= 0.5
            if not accepted:
                raise _SolveFailed("RTI line search failed")
            if np.max(np.abs(alpha * d[:nq])) < cfg.rti_step_tol:
                break
        return x, f

    def _least_slacks(self, x, p):
        """The least slacks that satisfy every soft row at ``x``'s joints, and the cost with them."""
        ns = self._nslack
        f, gs = self._merit_fn(x, p)
        S = x[-ns:]
        need = S[self._slack_of] - np.array(gs).ravel()  # slack each row needs
        out = np.zeros(ns)
        np.maximum.at(out, self._slack_of, need)
        return out, float(f) + _RHO * float(np.sum(out - S))

    def _make_solver(self, nlp):
        cfg = self.config
        if cfg.solver in ("ipopt", "rti"):
            opts = {
                "ipopt.print_level": 0,
                "print_time": False,
                "ipopt.sb": "yes",
                "ipopt.max_iter": cfg.max_iter,
                "ipopt.max_wall_time": cfg.time_limit,
                "ipopt.tol": 1e-5,
                "ipopt.acceptable_tol": 1e-3,
                "ipopt.acceptable_iter": 3,
                "ipopt.mu_strategy": "adaptive",
                # Mehrotra probing: one extra back-solve per iteration for the barrier update,
                # instead of the quality-function search (several back-solves, ~40 % of a solve
                # here); it also converges in fewer iterations on this problem
                "ipopt.mu_oracle": "probing",
                "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6,
                "ipopt.mu_init": 1e-4,
            }
            opts.update({f"ipopt.{k}": v for k, v in cfg.ipopt_options.items()})
            solver = ca.nlpsol("camera", "ipopt", nlp, opts)
            if cfg.jit:
                lib = _compiled(solver)
                if lib is not None:
                    solver = ca.nlpsol("camera", "ipopt", lib, opts)
                    self.compiled = lib
            return solver
        if cfg.solver == "sqpmethod":
            opts = {
                "qpsol": "qrqp",
                "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
                "print_header": False,
                "print_iteration": bool(cfg.ipopt_options.get("_print", False)),
                "print_status": False,
                "print_time": False,
                "max_iter": cfg.max_iter,
                "hessian_approximation": "exact",
                "convexify_strategy": "regularize",
                "error_on_fail": False,
            }
            return ca.nlpsol("camera", "sqpmethod", nlp, opts)
        if cfg.solver == "fatrop":
            opts = {"print_time": False, "fatrop.print_level": 0, "structure_detection": "auto",
                    "fatrop.max_iter": cfg.max_iter, "error_on_fail": False}
            return ca.nlpsol("camera", "fatrop", nlp, opts)
        raise ValueError(f"unknown solver {cfg.solver!r} (ipopt, rti, sqpmethod, fatrop)")

    def _bounds(self, q0):
        cfg, lim = self.config, self.limits
        lo = lim.lower.copy()
        hi = lim.upper.copy()
        hi[3] = min(hi[3], cfg.elbow_max)
        lo[5] = max(lo[5], cfg.wrist_min)
        # never make the current configuration infeasible: the bounds open up to include it
        lo = np.minimum(lo, q0)
        hi = np.maximum(hi, q0)
        N = cfg.horizon
        lbx = np.concatenate([np.tile(lo, N), np.zeros(self._nslack)])
        ubx = np.concatenate([np.tile(hi, N), np.full(self._nslack, np.inf)])
        return lbx, ubx

    def _parameters(self, t, q0, dq0, req: CameraRequest) -> np.ndarray:
        cfg = self.config
        N, dt, K = cfg.horizon, cfg.dt, cfg.max_keepouts
        P = self._P
        p = np.zeros(P.n)

        def put(name, value):
            p[P.slices[name]] = np.ravel(np.asarray(value, float))

        w = req.weights
        T0 = self.kin.camera_pose(q0)
        x0 = T0[:3, 3]
        Jc = self.kin.camera_jacobian(q0)
        put("q0", q0)
        put("dq0", dq0)
        put("x0", x0)
        put("vc0", Jc[:3] @ dq0)
        aspect = float(getattr(req, "aspect", 16 / 9))
        put("dcam", desired_direction(req.image_target, req.fov, aspect))
        look = req.look_dir
        w_orient = w.orientation
        if look is None or not np.all(np.isfinite(look)) or np.linalg.norm(np.asarray(look, float)[:2]) < 1e-9:
            look, w_orient = np.array([1.0, 0.0]), 0.0
        look = np.asarray(look, float)[:2]
        look = look / np.linalg.norm(look)
        put("look", look)
        pitch = req.pitch
        w_pitch = w.pitch if pitch is not None else 0.0
        w_dist, D = w.distance, req.desired_distance()
        w_ref = 0.0
        refs = np.tile(x0, N)
        subject = np.asarray(req.subject, float)
        vs = np.asarray(req.subject_velocity, float)
        if req.movement == "orbit" and req.orbit is not None:
            o = req.orbit
            subject = np.asarray(o.center, float)
            vs = np.zeros(3)
            D, w_dist = o.radius, max(w_dist, 0.2)
            pitch, w_pitch = o.pitch, max(w_pitch, 1.0)
            w_orient = 0.0
            w_ref = cfg.orbit_weight
            refs = np.concatenate([self.orbit_reference(o, t + k * dt, x0) for k in range(1, N + 1)])
        put("s", subject)
        put("vs", vs if np.all(np.isfinite(vs)) else np.zeros(3))
        put("lead", self._leads(req))
        trucking = req.movement == "truck" and cfg.truck_follow and req.orbit is None
        put("vref", vs if trucking and np.all(np.isfinite(vs)) else np.zeros(3))
        put("D", D)
        put("sinp", math.sin(pitch) if pitch is not None else 0.0)
        stopping = trucking and float(t) - self._stop_t < cfg.truck_stop_s - 1e-9
        put("w_smooth", w.smooth)
        put("w_dist", w_dist)
        put("w_pitch", w_pitch)
        put("w_orient", w_orient)
        # the framing residual is an angle; what the viewer sees is that angle over the frame's
        # half-width, so a zoomed-in shot weighs it by (tan(fov_1x / 2) / tan(fov / 2))^2 = zoom^2
        put("w_frame", w.framing * _zoom_gain(req) * (cfg.truck_stop_framing if stopping else 1.0))
        put("w_level", cfg.level_weight)
        put("w_ref", w_ref)
        put("ref", refs)
        sph = np.tile([FAR, FAR, FAR, 0.0], K)
        for j, sphere in enumerate(req.keepouts[:K]):
            sph[4 * j : 4 * j + 4] = [*np.asarray(sphere.center, float), float(sphere.radius)]
        put("spheres", sph)
        from ..workcell import WORKCELL

        put("table_z", getattr(req, "table_z", WORKCELL.table_z))
        return p


#: IPOPT stops that leave a usable (bounded, checked) iterate
_CAPPED = ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")


class _SolveFailed(Exception):
    pass


def cache_dir() -> Path:
    base = os.environ.get("STARGAZER_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "stargazer")
    return Path(base)


def _compiled(solver) -> str | None:
    """Compile the NLP's functions to a shared library once (cached by content hash).

    Returns the library path, or None (interpreted) when no C compiler works.
    """
    return _shared_library("camera_nlp", lambda c_file: solver.generate_dependencies(c_file),
                           "the planner NLP", "using the interpreted NLP")


def _compiled_functions(functions, stem: str) -> str | None:
    """Compile CasADi functions into one cached shared library (None when no C compiler works)."""

    def generate(c_file: str) -> None:
        cg = ca.CodeGenerator(c_file)
        for fn in functions:
            cg.add(fn)
        cg.generate()

    return _shared_library(stem, generate, "the planner's RTI functions", "using interpreted functions")


def _shared_library(stem: str, generate, what: str, fallback: str) -> str | None:
    """``generate(f"{stem}.c")`` in a scratch folder, then compile it once into the cache.

    The library is named by a hash of the C source and the CasADi version, so an unchanged
    problem reuses it; parallel builders never see a half-written file.
    """
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            generate(f"{stem}.c")
        finally:
            os.chdir(cwd)
        src = Path(tmp, f"{stem}.c")
        digest = hashlib.sha256(src.read_bytes() + ca.__version__.encode()).hexdigest()[:16]
        out = cache_dir() / f"{stem}_{digest}.so"
        if out.exists():
            return str(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        print(f"stargazer: compiling {what} once ({out}) ...", file=sys.stderr, flush=True)
        part = out.with_suffix(f".{os.getpid()}.part")
        res = subprocess.run([cc, "-O1", "-fPIC", "-shared", str(src), "-o", str(part), "-lm"],
                             capture_output=True, text=True)
        if res.returncode != 0:
            print(f"stargazer: compiling {what} failed, {fallback}: {res.stderr[-300:]}", file=sys.stderr)
            return None
        os.replace(part, out)  # atomic
        return str(out)
