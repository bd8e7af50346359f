"""The Ruckig smoother's 1 kHz output stays inside every limit, whatever the targets do."""

import numpy as np
import pytest

from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.limits_check import LimitMonitor, SafetyGate
from stargazer.robot.smoother import CAMERA_SCALE, NO_SCALE, JointSmoother
from conftest import stream as run


def test_reaches_target_and_rests(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    target = NEUTRAL_Q + np.array([0.3, -0.2, 0.1, 0.2, -0.3, 0.1, 0.4])
    sm.set_target(target)
    run(sm, mon, 3000)
    np.testing.assert_allclose(sm.output().q, target, atol=1e-9)
    assert sm.at_rest
    assert mon.total == 0, mon.first


def test_scaled_limits_by_default(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    np.testing.assert_allclose(sm.limits.velocity, kin.limits.velocity * CAMERA_SCALE.velocity)
    np.testing.assert_allclose(sm.limits.upper, kin.limits.upper - CAMERA_SCALE.margin)
    # a long move actually uses the (scaled) velocity limit but never more
    sm.set_target(np.clip(NEUTRAL_Q + 1.5, sm.limits.lower, sm.limits.upper))
    outs = [sm.update() for _ in range(1500)]
    peak = np.max(np.abs([o.dq for o in outs]), axis=0)
    assert np.any(peak > 0.99 * sm.limits.velocity)
    assert np.all(peak <= sm.limits.velocity * (1 + 1e-9))


@pytest.mark.parametrize("scale", [CAMERA_SCALE, NO_SCALE], ids=["camera", "full"])
def test_random_target_jumps_never_exceed_a_limit(kin, scale):
    """Jumps anywhere (also beyond the range, with large velocities), at random times."""
    rng = np.random.default_rng(1234)
    sm = JointSmoother(kin.limits, NEUTRAL_Q, scale=scale)
    lim = sm.limits
    mon = LimitMonitor(lim)
    gate = SafetyGate(lim)
    span = lim.upper - lim.lower
    for _ in range(60):
        q = rng.uniform(lim.lower - 0.3 * span, lim.upper + 0.3 * span)  # often outside: clamped
        dq = rng.uniform(-2, 2, 7) * lim.velocity
        if rng.random() < 0.3:
            q = np.where(rng.random(7) < 0.5, lim.upper, lim.lower)  # pinned to a limit, moving outward
            dq = np.sign(q - (lim.upper + lim.lower) / 2) * lim.velocity
        sm.set_target(q, dq)
        run(sm, mon, int(rng.integers(1, 400)), gate)
        if rng.random() < 0.1:
            sm.stop()
            run(sm, mon, int(rng.integers(1, 300)), gate)
            sm.resume()
    run(sm, mon, 4000, gate)
    assert mon.samples > 10000
    assert mon.counts == {k: 0 for k in mon.counts}, mon.first
    # and the stream really pushed the limits (the test would notice a too-timid smoother)
    assert mon.peak_ratio["velocity"] > 0.9 and mon.peak_ratio["acceleration"] > 0.9
    assert mon.peak_ratio["jerk"] > 0.5


def test_target_outside_range_is_clamped(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    sm.set_target(kin.limits.upper + 1.0, np.full(7, 5.0))
    run(sm, mon, 5000)
    q = sm.output().q
    np.testing.assert_allclose(q, sm.limits.upper, atol=1e-9)
    assert sm.at_rest
    assert mon.total == 0, mon.first


def test_nan_target_is_ignored(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    sm.set_target(np.full(7, np.nan))
    for _ in range(10):
        o = sm.update()
    np.testing.assert_allclose(o.q, NEUTRAL_Q)
    assert sm.rejected == 1


def test_stop_decelerates_jerk_limited_and_resume_continues(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    target = np.clip(NEUTRAL_Q + 1.0, sm.limits.lower, sm.limits.upper)
    sm.set_target(target)
    run(sm, mon, 400)
    speed0 = np.abs(sm.output().dq).max()
    assert speed0 > 0.3
    sm.stop()
    outs = run(sm, mon, 1000)
    assert sm.at_rest and sm.stopped
    speeds = [np.abs(o.dq).max() for o in outs]
    stopped_at = next(i for i, s in enumerate(speeds) if s == 0.0)
    assert stopped_at > 20  # a ramp, not a jump to zero
    assert np.all(np.diff(speeds[:stopped_at]) <= 1e-12) or max(speeds) <= speed0 + 1e-6
    held = sm.output().q
    sm.set_target(NEUTRAL_Q)  # while stopped, new targets wait
    run(sm, mon, 100)
    np.testing.assert_allclose(sm.output().q, held)
    sm.resume()
    run(sm, mon, 4000)
    np.testing.assert_allclose(sm.output().q, NEUTRAL_Q, atol=1e-9)
    assert mon.total == 0, mon.first


def test_streaming_moving_targets_tracks_them(kin):
    """A planner-like stream: a waypoint with velocity every 0.1 s along a smooth path."""
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    errs = []
    for k in range(50):
        t = 0.1 * (k + 1)
        q = NEUTRAL_Q + 0.3 * np.sin(0.8 * t) * np.ones(7)
        dq = 0.3 * 0.8 * np.cos(0.8 * t) * np.ones(7)
        sm.set_target(q, dq)
        run(sm, mon, 100)
        errs.append(np.abs(sm.output().q - q).max())
    assert mon.total == 0
    assert np.median(errs[10:]) < 0.01


def test_reset_from_a_moving_state_brakes_within_limits(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    sm.reset(NEUTRAL_Q, 0.8 * sm.limits.velocity)
    mon.observe(sm.output().q)
    run(sm, mon, 2000)
    assert sm.at_rest
    assert mon.total == 0, mon.first
    assert np.all(sm.output().q > NEUTRAL_Q)  # it kept going forward while braking
