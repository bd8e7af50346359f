"""Tracking on franky-sim: streaming our Ruckig samples vs. handing waypoints to franky's Ruckig.

``python -m stargazer.robot.bench_franky [--seconds 4] [--json out.json]`` (or, once registered,
``stargazer bench robot``).  Both modes follow the same planner-like waypoint stream (one
waypoint with velocity every 0.1 s along a smooth joint path); the reference is our smoother's
1 kHz output for that stream.  Figures: joint error of the measured arm against the reference
(p50/p95/max, rad), and against each waypoint at its due time.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def waypoint_stream(q0: np.ndarray, seconds: float, period: float = 0.1, amp: float = 0.25, w: float = 1.5):
    ks = np.arange(1, int(seconds / period) + 1)
    out = []
    shape = np.array([1.0, 0.8, 1.0, 0.7, 1.0, 0.8, 1.0])
    for k in ks:
        t = k * period
        out.append((t, q0 + amp * shape * np.sin(w * t), amp * shape * w * np.cos(w * t)))
    return out


def reference(kin, q0, wps, period: float = 0.1, tail: float = 0.5):
    from .smoother import JointSmoother

    sm = JointSmoother(kin.limits, q0)
    samples = []
    for _, q, dq in wps:
        sm.set_target(q, dq)
        for _ in range(int(round(period / sm.dt))):
            o = sm.update()
            samples.append((o.q, o.dq))
    for _ in range(int(tail / sm.dt)):
        o = sm.update()
        samples.append((o.q, o.dq))
    return samples


def _summary(err: np.ndarray) -> dict:
    return {"p50": float(np.median(err)), "p95": float(np.percentile(err, 95)), "max": float(err.max())}


def run_mode(arm, mode: str, q0, wps, ref, period: float = 0.1) -> dict:
    """Run one mode; every time is the robot's clock (franky-sim may run slower than real time)."""
    arm.mode = mode
    arm.start(q0)
    qs_ref = np.array([r[0] for r in ref])
    meas = []  # (robot time, q)
    t0 = arm.state().t
    if mode == "stream":
        import threading

        arm.trace = []

        def produce():
            for q, dq in ref:
                arm.command(q, dq)

        th = threading.Thread(target=produce, daemon=True)
        th.start()
        while th.is_alive() or (arm._queue and arm._running.is_set()):
            s = arm.state()
            meas.append((s.t, s.q))
            time.sleep(0.002)
        th.join()
        trace = np.array(arm.trace)
        arm.trace = None
        # reference time of each measurement: the index the feeder had sent by then
        t_ref = lambda ts: np.interp(ts, trace[:, 0], trace[:, 1]) * 0.001
    else:
        sent = 0
        while True:
            s = arm.state()
            now = s.t - t0
            while sent < len(wps) and now >= sent * period:  # waypoint k is known at the start of its interval
                arm.send_waypoint(wps[sent][1], wps[sent][2])
                sent += 1
            if now > len(ref) * 0.001:
                break
            meas.append((s.t, s.q))
            time.sleep(0.002)
        t_ref = lambda ts: ts - t0
    arm.stop()
    ts = np.array([m[0] for m in meas])
    qm = np.array([m[1] for m in meas])
    tr = t_ref(ts)
    idx = np.clip(np.round(tr / 0.001).astype(int), 0, len(qs_ref) - 1)
    err_ref = np.abs(qm - qs_ref[idx]).max(axis=1)
    wp_err = [np.abs(qm[int(np.argmin(np.abs(tr - t)))] - q).max() for t, q, _ in wps]
    res = {"vs_reference": _summary(err_ref), "at_waypoints": _summary(np.array(wp_err)), "samples": len(meas),
           "final": float(np.abs(arm.state().q - qs_ref[-1]).max())}
    if mode == "stream":
        res["feeder"] = dict(arm.stats)
    return res


def measure(seconds: float = 4.0) -> dict:
    from .franky_backend import FrankyBackend, FrankySim
    from .kinematics import NEUTRAL_Q, default_kinematics

    kin = default_kinematics()
    wps = waypoint_stream(NEUTRAL_Q, seconds)
    ref = reference(kin, NEUTRAL_Q, wps)
    with FrankySim() as sim:
        arm = FrankyBackend(sim.host, allow_no_realtime=True, yes=True, dynamics_factor=0.3)
        out = {}
        for mode in ("stream", "waypoints"):
            print(f"  {mode} ...", flush=True)
            arm.stats = {k: 0 for k in arm.stats}
            out[mode] = run_mode(arm, mode, NEUTRAL_Q, wps, ref)
        arm.close()
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=4.0, help="length of the waypoint stream")


def run(args) -> int:
    print(f"franky-sim tracking, {args.seconds:.1f} s planner-like stream (errors in mrad, max over joints)")
    res = measure(args.seconds)
    print(f"{'mode':<10} {'ref p50':>8} {'ref p95':>8} {'ref max':>8} {'wp p50':>8} {'wp p95':>8} {'wp max':>8}")
    for mode, r in res.items():
        a, b = r["vs_reference"], r["at_waypoints"]
        print(f"{mode:<10} {a['p50']*1e3:8.2f} {a['p95']*1e3:8.2f} {a['max']*1e3:8.2f} {b['p50']*1e3:8.2f} {b['p95']*1e3:8.2f} {b['max']*1e3:8.2f}")
    if getattr(args, "json", None):
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json")
    add_arguments(p)
    raise SystemExit(run(p.parse_args()))
