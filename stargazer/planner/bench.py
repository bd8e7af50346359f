"""``stargazer bench planner``: our receding-horizon planner beside the paper's baseline.

Both planners run closed loop on the same subject trajectories, in one run: hands moving
over the workbench at 0.1, 0.3 and 0.5 m/s, the instructor's face, pointing targets that
jump between objects, a look from the top, and an orbit.  Each planner tick (10 Hz) feeds
the Ruckig :class:`~stargazer.robot.smoother.JointSmoother` (ours: the whole horizon through
``follow``; the baseline: its next pose as a resting target through ``set_target``, like the
prototype's pose servo); its 1 kHz output is what the
arm would receive and is checked by a :class:`~stargazer.robot.limits_check.LimitMonitor`
against the arm's published limits.  Framing error is measured on the *smoothed* camera
pose against the true subject at every video frame (30 fps)::

    stargazer bench planner --quick
    stargazer bench planner --json planner.json --horizon 12

Figures: solve time p50/p99 (wall clock, and process CPU time, which is steadier on a
shared machine), framing error p50/p95 (fraction of frame width), camera RMS
jerk of the smoothed 1 kHz stream (and of the planner's 10 Hz waypoints, which shows what
the planner hands the smoother), minimum manipulability, limit violations at 1 kHz, solver failures (total, and those
that reached the arm: a fallback followed by a limit violation or a rejected target), and
for the baseline the ticks where the prototype's monitor would have halted the take
(manipulability below the floor or a joint within 0.05 rad of its limit).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

VIDEO_FPS = 30


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="short run: fewer, shorter scenarios")
    parser.add_argument("--horizon", type=int, default=10, help="planner horizon steps N (default 10)")
    parser.add_argument("--dt", type=float, default=0.1, help="planner step (s, default 0.1)")
    parser.add_argument("--solver", default=None, choices=["ipopt", "rti", "sqpmethod"],
                        help="our NLP solver (default: PlannerConfig's)")
    parser.add_argument("--qpsol", default=None, help="QP solver of the rti solver (daqp, qpoases, osqp, hpipm)")
    parser.add_argument("--rti-iter", type=int, default=None, help="GN SQP iterations per tick (rti)")
    parser.add_argument("--max-iter", type=int, default=None, help="cap on solver iterations per tick")
    parser.add_argument("--no-jit", action="store_true", help="interpreted CasADi functions (no C compile)")
    parser.add_argument("--scenario", action="append", help="run only these scenarios (repeatable)")


@dataclass
class Scenario:
    name: str
    duration: float
    #: t -> (request, true subject position for framing)
    request: Callable[[float], tuple]


def _scenarios(quick: bool) -> list[Scenario]:
    from .request import CameraRequest, OrbitSpec, Sphere, Weights
    from ..workcell import WORKCELL

    look = np.array([1.0, 0.0])
    action_w = Weights(smooth=2.0)
    dur = 6.0 if quick else 15.0

    def hands(speed):
        # hand centroid on a closed curve over the workbench, at constant speed
        a, b, c = 0.18, 0.45, np.array([1.15, 0.0, 0.08])
        s_len = 2 * math.pi * math.sqrt((a * a + b * b) / 2)

        def f(t):
            w = 2 * math.pi * speed / s_len
            p = c + np.array([a * math.sin(2 * w * t) / 2, b * math.sin(w * t), 0.03 * math.sin(3 * w * t)])
            v = np.array([a * w * math.cos(2 * w * t), b * w * math.cos(w * t), 0.09 * w * math.cos(3 * w * t)])
            return CameraRequest(shot="action", subject=p, subject_velocity=v, subject_size=0.3,
                                 look_dir=look, weights=action_w), p

        return f

    def face(t):
        home = WORKCELL.instructor_home
        y = 0.15 * math.sin(0.5 * t)
        head = np.array([home[0], y, WORKCELL.eye_height])
        v = np.array([0.0, 0.075 * math.cos(0.5 * t), 0.0])
        keep = (Sphere(head, 0.3), Sphere(np.array([home[0], y, 0.25]), 0.35))
        req = CameraRequest(shot="instructor", subject=head, subject_velocity=v, distance=0.2 / math.tan(math.radians(30)),
                            image_target=(0.5, 1 / 3), pitch=0.0, look_dir=look,
                            weights=Weights(smooth=2.0, pitch=2.0, orientation=1.0), keepouts=keep)
        return req, head

    targets = [np.array(p) for p in ([1.0, 0.3, 0.02], [1.25, -0.25, 0.05], [0.95, -0.45, 0.02], [1.3, 0.35, 0.1])]

    def pointing(t):
        p = targets[int(t / 2.5) % len(targets)]
        req = CameraRequest(shot="object", subject=p, distance=0.12 / math.tan(math.radians(30)), look_dir=look,
                            weights=Weights(smooth=2.0))
        return req, p

    def top(t):
        p = np.array([0.95, 0.1 * math.sin(0.4 * t), 0.02])
        v = np.array([0.0, 0.04 * math.cos(0.4 * t), 0.0])
        req = CameraRequest(shot="action", subject=p, subject_velocity=v, subject_size=0.3, pitch=math.pi / 2,
                            weights=Weights(smooth=2.0, distance=0.0, pitch=1.0, orientation=0.0))
        return req, p

    center = np.array([1.1, 0.05, 0.05])

    def orbit(t):
        if t < 2.0:
            req = CameraRequest(shot="action", subject=center, subject_size=0.3, look_dir=look, weights=action_w)
        else:
            req = CameraRequest(shot="orbit", subject=center, movement="orbit", weights=action_w,
                                orbit=OrbitSpec(center=center, t0=2.0, direction=1))
        return req, center

    out = [Scenario("hands 0.1 m/s", dur, hands(0.1)), Scenario("hands 0.3 m/s", dur, hands(0.3)),
           Scenario("hands 0.5 m/s", dur, hands(0.5)), Scenario("face", dur, face),
           Scenario("pointing", 10.0 if not quick else 5.0, pointing), Scenario("top view", dur, top),
           Scenario("orbit", 12.0 if not quick else 7.0, orbit)]
    return out


def _run_one(planner, scen: Scenario, kin, dt: float, baseline: bool) -> dict:
    from ..robot.kinematics import NEUTRAL_Q
    from ..robot.limits_check import LimitMonitor
    from ..robot.smoother import JointSmoother
    from .framing import framing_error
    from .request import PlannerInput

    q0 = NEUTRAL_Q.copy()
    planner.reset(q0)
    sm = JointSmoother(kin.limits, q0)
    mon = LimitMonitor(kin.limits)
    sub = int(round(dt / sm.dt))
    steps = int(round(scen.duration / dt))
    solve_ms, cpu_ms, framing, cams, manip, plan_cams = [], [], [], [], [], []
    capped0 = getattr(planner, "capped", 0)
    failures = reached = halts = rejected0 = 0
    q, dq = q0.copy(), np.zeros(7)
    lim = kin.limits
    next_frame = 0.0
    for k in range(steps):
        t = k * dt
        req, _ = scen.request(t)
        c0 = time.process_time()
        res = planner.update(PlannerInput(t=t, q=q, dq=dq, request=req))
        cpu_ms.append((time.process_time() - c0) * 1000.0)
        solve_ms.append(res.solve_ms)
        plan_cams.append(res.camera_position)
        failed = res.status != "ok"
        failures += failed
        rejected0 = sm.rejected
        if baseline:
            sm.set_target(res.q, res.dq)  # the prototype's pose target, velocity 0
        else:
            sm.follow(res.trajectory, res.dt)  # Ruckig tracks the whole planned horizon
        bad = 0
        for i in range(sub):
            out = sm.update()
            bad += mon.observe(out.q)
            ts = t + (i + 1) * sm.dt
            T = kin.camera_pose(out.q)
            cams.append(T[:3, 3])
            if ts + 1e-9 >= next_frame:
                next_frame += 1.0 / VIDEO_FPS
                freq, subj = scen.request(ts)
                framing.append(framing_error(T, freq, subject=freq.orbit.center if freq.movement == "orbit" and freq.orbit else subj))
            if i % 10 == 0:
                manip.append(kin.manipulability(out.q))
        if failed and (bad or sm.rejected > rejected0):
            reached += 1
        q, dq = out.q, out.dq
        if baseline and (manip[-1] < 0.02 or np.any(q < lim.lower + 0.05) or np.any(q > lim.upper - 0.05)):
            halts += 1
    cams = np.array(cams)
    jerk = np.diff(cams, n=3, axis=0) / sm.dt**3
    plan_jerk = np.diff(np.array(plan_cams), n=3, axis=0) / dt**3
    return {
        "solve_ms": solve_ms,
        "cpu_ms": cpu_ms,
        "plan_jerk_sq": np.sum(plan_jerk**2, axis=1).tolist(),
        "capped": getattr(planner, "capped", 0) - capped0,
        "framing": framing,
        "jerk_sq": (np.sum(jerk**2, axis=1)).tolist(),
        "min_manip": float(min(manip)),
        "violations": mon.counts,
        "failures": failures,
        "failures_reaching_arm": reached,
        "halts": halts,
        "ticks": steps,
    }


def _summary(runs: list[dict]) -> dict:
    ms = np.concatenate([r["solve_ms"] for r in runs])
    fr = np.concatenate([r["framing"] for r in runs])
    js = np.concatenate([r["jerk_sq"] for r in runs])
    cpu = np.concatenate([r["cpu_ms"] for r in runs])
    pj = np.concatenate([r["plan_jerk_sq"] for r in runs])
    viol = {k: sum(r["violations"][k] for r in runs) for k in runs[0]["violations"]}
    return {
        "solve_ms_p50": float(np.percentile(ms, 50)),
        "solve_ms_p99": float(np.percentile(ms, 99)),
        "framing_p50": float(np.percentile(fr, 50)),
        "framing_p95": float(np.percentile(fr, 95)),
        "cpu_ms_p50": float(np.percentile(cpu, 50)),
        "cpu_ms_p99": float(np.percentile(cpu, 99)),
        "rms_jerk": float(math.sqrt(np.mean(js))),
        "plan_rms_jerk": float(math.sqrt(np.mean(pj))),
        "min_manipulability": float(min(r["min_manip"] for r in runs)),
        **viol,
        "failures": int(sum(r["failures"] for r in runs)),
        "capped": int(sum(r["capped"] for r in runs)),
        "failures_reaching_arm": int(sum(r["failures_reaching_arm"] for r in runs)),
        "halts": int(sum(r["halts"] for r in runs)),
        "ticks": int(sum(r["ticks"] for r in runs)),
    }


ROWS = [
    ("solve_ms_p50", "solve time p50 (ms)", "{:.2f}"),
    ("solve_ms_p99", "solve time p99 (ms)", "{:.2f}"),
    ("cpu_ms_p50", "solve CPU time p50 (ms)", "{:.2f}"),
    ("cpu_ms_p99", "solve CPU time p99 (ms)", "{:.2f}"),
    ("framing_p50", "framing error p50 (width)", "{:.4f}"),
    ("framing_p95", "framing error p95 (width)", "{:.4f}"),
    ("rms_jerk", "camera RMS jerk 1 kHz (m/s^3)", "{:.2f}"),
    ("plan_rms_jerk", "waypoint RMS jerk 10 Hz (m/s^3)", "{:.2f}"),
    ("min_manipulability", "min manipulability", "{:.4f}"),
    ("position_violations", "position violations", "{:d}"),
    ("velocity_violations", "velocity violations", "{:d}"),
    ("acceleration_violations", "acceleration violations", "{:d}"),
    ("jerk_violations", "jerk violations", "{:d}"),
    ("failures", "solver failures", "{:d}"),
    ("failures_reaching_arm", "failures reaching the arm", "{:d}"),
    ("capped", "iteration-capped solves used", "{:d}"),
    ("halts", "prototype halt conditions", "{:d}"),
    ("ticks", "planner ticks", "{:d}"),
]


def _table(ours: dict, base: dict, title: str) -> str:
    lines = [title, f"{'':30s} {'ours':>12s} {'baseline':>12s} {'ratio':>8s}"]
    for key, label, fmt in ROWS:
        a, b = ours[key], base[key]
        ratio = f"{a / b:8.2f}" if isinstance(a, float) and abs(b) > 1e-6 else ""
        lines.append(f"{label:30s} {fmt.format(a):>12s} {fmt.format(b):>12s} {ratio}")
    return "\n".join(lines)


def _targets(ours: dict, base: dict, horizon: int) -> list[tuple[str, bool]]:
    viol = sum(ours[k] for k in ("position_violations", "velocity_violations", "acceleration_violations", "jerk_violations"))
    return [
        (f"p99 solve <= 10 ms with N={horizon} (>=10)", ours["solve_ms_p99"] <= 10.0 and horizon >= 10),
        ("framing p50 <= 3 % of width", ours["framing_p50"] <= 0.03),
        ("framing p50 <= 0.5x baseline", ours["framing_p50"] <= 0.5 * base["framing_p50"]),
        ("RMS jerk <= 0.5x baseline", ours["rms_jerk"] <= 0.5 * base["rms_jerk"]),
        ("zero limit violations", viol == 0),
        ("zero failures reaching the arm", ours["failures_reaching_arm"] == 0),
    ]


def run(args: argparse.Namespace) -> int:
    from ..robot.kinematics import default_kinematics
    from .baseline import BaselinePlanner
    from .mpc import CameraPlanner, PlannerConfig

    kin = default_kinematics()
    cfg = PlannerConfig(horizon=args.horizon, dt=args.dt, jit=not args.no_jit)
    if args.solver:
        cfg.solver = args.solver
    if args.qpsol:
        cfg.qpsol = args.qpsol
    if args.rti_iter:
        cfg.rti_iter = args.rti_iter
    if args.max_iter:
        cfg.max_iter = args.max_iter
    t0 = time.perf_counter()
    ours = CameraPlanner(kin, cfg)
    print(f"built our NLP in {time.perf_counter() - t0:.1f} s "
          f"(N={cfg.horizon}, dt={cfg.dt}, {cfg.solver}, {'compiled ' + ours.compiled if ours.compiled else 'interpreted'})",
          file=sys.stderr)
    base = BaselinePlanner(kin, dt=args.dt)
    scenarios = _scenarios(args.quick)
    if args.scenario:
        wanted = set(args.scenario)
        scenarios = [s for s in scenarios if s.name in wanted or s.name.split()[0] in wanted]
        if not scenarios:
            print(f"no such scenario: {sorted(wanted)}", file=sys.stderr)
            return 2
    per, res_o, res_b = {}, [], []
    for scen in scenarios:
        t1 = time.perf_counter()
        ro = _run_one(ours, scen, kin, args.dt, baseline=False)
        rb = _run_one(base, scen, kin, args.dt, baseline=True)
        res_o.append(ro)
        res_b.append(rb)
        so, sb = _summary([ro]), _summary([rb])
        per[scen.name] = {"ours": so, "baseline": sb}
        print(f"  {scen.name:14s} {scen.duration:4.0f} s  framing p50 ours {so['framing_p50']:.4f} / base {sb['framing_p50']:.4f}"
              f"  jerk {so['rms_jerk']:.2f} / {sb['rms_jerk']:.2f}  solve p99 {so['solve_ms_p99']:.1f} ms"
              f"  fail {so['failures']}  ({time.perf_counter() - t1:.1f} s)", file=sys.stderr, flush=True)
    so, sb = _summary(res_o), _summary(res_b)
    print(_table(so, sb, f"stargazer bench planner: {len(scenarios)} scenarios, N={cfg.horizon}, dt={cfg.dt} s, "
                 f"solver {cfg.solver}{'' if ours.compiled else ' (interpreted)'}"))
    targets = _targets(so, sb, cfg.horizon)
    print("targets:")
    for name, ok in targets:
        print(f"  [{'x' if ok else ' '}] {name}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"config": {"horizon": cfg.horizon, "dt": cfg.dt, "solver": cfg.solver,
                                  "compiled": bool(ours.compiled), "quick": bool(args.quick)},
                       "ours": so, "baseline": sb, "scenarios": per,
                       "targets": {n: ok for n, ok in targets}}, fh, indent=2)
    return 0
