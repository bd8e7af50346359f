"""The planner's truck (the camera moves with a sweeping finger) and its cuts (a burst of
acceleration for a second after the shot changes), issue #14."""

import dataclasses

import numpy as np
import pytest

from stargazer.planner.framing import framing_error
from stargazer.planner.mpc import CameraPlanner, PlannerConfig
from stargazer.planner.request import CameraRequest, PlannerInput, Weights
from stargazer.robot.kinematics import NEUTRAL_Q

V = np.array([0.0, -0.25, 0.0])  # a finger sweeping at 0.25 m/s, seen 50 ms late
S0 = np.array([1.15, 0.3, 0.05])


@pytest.fixture(scope="module")
def pl(kin):
    """One planner (built once); the tests set its config's fields, which it reads every update."""
    planner = CameraPlanner(kin, PlannerConfig(jit=False, time_limit=2.0))
    yield planner


@pytest.fixture()
def planner(pl):
    saved = dataclasses.replace(pl.config)
    yield pl
    pl.config = saved


def _truck(t: float) -> CameraRequest:
    return CameraRequest(shot="truck", movement="truck", subject=S0 + V * (t - 0.05), subject_velocity=V,
                         look_dir=np.array([1.0, 0.0]), subject_size=0.12, frame_fraction=0.5,
                         weights=Weights(smooth=2.0, distance=0.2, orientation=0.5))


def _sweep_errors(kin, pl, follow: bool, ticks: int = 24) -> list[float]:
    """Closed loop on a steady sweep; the camera scored where the finger really is."""
    pl.config.truck_follow = follow
    pl.reset(NEUTRAL_Q)
    q, dq, errs = NEUTRAL_Q.copy(), np.zeros(7), []
    for i in range(ticks):
        t = 0.1 * i
        req = _truck(t)
        r = pl.update(PlannerInput(t=t, q=q, dq=dq, request=req))
        assert r.status == "ok"
        q, dq = r.q, r.dq
        errs.append(framing_error(kin.camera_pose(q), req, subject=S0 + V * (t + pl.config.dt)))
    return errs[ticks // 2:]


def test_a_truck_moves_with_the_finger_instead_of_trailing_it(kin, planner):
    follow, plain = _sweep_errors(kin, planner, True), _sweep_errors(kin, planner, False)
    # the plain plan (absolute velocity penalty, no latency) trails a steady 0.25 m/s sweep by
    # about 3 % of the width; planned relative to the sweep, the camera keeps up
    assert np.median(plain) > 0.015
    assert np.median(follow) < 0.01
    assert np.median(follow) < 0.3 * np.median(plain)


def _plan_acc(planner, q, dq, req, t):
    r = planner.update(PlannerInput(t=t, q=q, dq=dq, request=req))
    dt = planner.config.dt
    v = np.vstack([dq, np.diff(r.trajectory, axis=0) / dt])
    return r, np.abs(np.diff(v, axis=0) / dt)


def test_a_cut_may_use_more_acceleration_than_tracking_and_never_more_than_the_smoother(planner):
    pl = planner
    cfg, lim = pl.config, pl.limits
    track, cut = lim.acceleration * cfg.acceleration_fraction, lim.acceleration * cfg.cut_acceleration_fraction
    near = CameraRequest(shot="a", subject=np.array([1.1, 0.25, 0.05]), look_dir=np.array([1.0, 0.0]))
    far = np.array([1.1, -0.3, 0.05])
    peaks = {}
    for name in ("a", "b"):  # the same subject jump, without and with a change of shot
        pl.reset(NEUTRAL_Q)
        q, dq = NEUTRAL_Q.copy(), np.zeros(7)
        for i in range(8):
            r = pl.update(PlannerInput(t=0.1 * i, q=q, dq=dq, request=near))
            q, dq = r.q, r.dq
        jump = CameraRequest(shot=name, subject=far, look_dir=np.array([1.0, 0.0]))
        _, acc = _plan_acc(pl, q, dq, jump, 0.8)
        assert np.all(acc <= cut + 1e-6) and np.all(cut <= lim.acceleration)
        peaks[name] = acc / track
    assert peaks["a"].max() <= 1.0 + 1e-6  # tracking: the gentle bound
    assert peaks["b"].max() > 1.2  # a cut: more, within cut_acceleration_fraction


def test_the_cut_bound_ends_cut_s_after_the_change(planner):
    pl = planner
    pl.config.cut_s = 1.0
    track = pl.limits.acceleration * pl.config.acceleration_fraction
    pl.reset(NEUTRAL_Q)
    q, dq = NEUTRAL_Q.copy(), np.zeros(7)
    for i in range(20):  # shot "a" for 0.5 s, then "b" on the same subject: the cut is long over at 2.0 s
        req = CameraRequest(shot="a" if i < 5 else "b", subject=np.array([1.1, 0.25, 0.05]), look_dir=np.array([1.0, 0.0]))
        r = pl.update(PlannerInput(t=0.1 * i, q=q, dq=dq, request=req))
        q, dq = r.q, r.dq
    jump = CameraRequest(shot="b", subject=np.array([1.1, -0.3, 0.05]), look_dir=np.array([1.0, 0.0]))
    _, acc = _plan_acc(pl, q, dq, jump, 2.0)
    assert np.all(acc <= track + 1e-6)


def _stop_errors(kin, pl, stop_framing: float, zoom: float, ticks: int = 14, after: int = 4) -> list[float]:
    """Closed loop on a steady sweep whose stop is known at tick ``ticks``, 0.15 s after the finger
    stopped (the point then holds where it stopped, velocity 0): the framing error of the
    ``after`` ticks that follow."""
    pl.config.truck_stop_framing = stop_framing
    pl.reset(NEUTRAL_Q)
    q, dq, errs = NEUTRAL_Q.copy(), np.zeros(7), []
    end = S0 + V * (0.1 * ticks - 0.15)
    for i in range(ticks + after):
        t = 0.1 * i
        req = dataclasses.replace(_truck(t), zoom=zoom)
        if i >= ticks:  # the sweep ended (known one tick late): the point holds at its end
            req = dataclasses.replace(req, subject=end, subject_velocity=np.zeros(3))
        r = pl.update(PlannerInput(t=t, q=q, dq=dq, request=req))
        assert r.status == "ok"
        q, dq = r.q, r.dq
        if i >= ticks:
            errs.append(framing_error(kin.camera_pose(q), req, subject=end))
    return errs


def test_a_truck_turns_back_to_the_end_of_the_sweep_at_once(kin, planner):
    """When the sweep stops, the camera (which ran on with it for a tick, as the stop is known late)
    turns back to the end of the sweep within a tick instead of two or three: the plan weighs framing
    more for ``truck_stop_s`` (#14: clay's truck, at tight framing, 12 % of the width off the tick
    after the stop was known)."""
    for zoom in (1.0, 2.0):
        quick, slow = _stop_errors(kin, planner, 4.0, zoom), _stop_errors(kin, planner, 1.0, zoom)
        # zoom 1: 3.4 % then 0.6 % of the width against 5.7 % then 2.3 %; zoom 2: 2.9 / 0.1 % against 6.1 / 1.3 %
        assert quick[0] < 0.7 * slow[0] and quick[1] < 0.5 * slow[1], (zoom, quick, slow)
        assert max(quick[1:]) < 0.01
