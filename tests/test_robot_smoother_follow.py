"""JointSmoother.follow: Ruckig tracks a whole planned horizon at 1 kHz, inside every limit."""

import numpy as np

from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.limits_check import LimitMonitor, SafetyGate
from stargazer.robot.smoother import JointSmoother, Reference
from conftest import stream as run

DT_PLAN = 0.1
N = 10


def path(t, amp=0.25, w=0.9):
    """A smooth joint path well inside the camera limits (and its velocity)."""
    phase = np.arange(7) * 0.4
    return NEUTRAL_Q + amp * np.sin(w * t + phase), amp * w * np.cos(w * t + phase)


def plan_at(t):
    return np.array([path(t + k * DT_PLAN)[0] for k in range(N + 1)])


def rms_jerk(outs, dt=0.001):
    q = np.array([o.q for o in outs])
    return float(np.sqrt(np.mean((np.diff(q, n=3, axis=0) / dt**3) ** 2)))


def test_reference_starts_in_the_state_passes_the_plan_and_ends_at_rest():
    rng = np.random.default_rng(3)
    pts = NEUTRAL_Q + np.cumsum(rng.normal(0, 0.02, (N + 1, 7)), axis=0)
    q0, dq0, ddq0 = pts[0] + 0.01, rng.normal(0, 0.2, 7), rng.normal(0, 1.0, 7)
    times = DT_PLAN * np.arange(N + 1)
    ref = Reference(5.0, q0, dq0, ddq0, pts, times, blend=0.3)
    q, dq, ddq = ref.at(5.0)
    np.testing.assert_allclose(q, q0, atol=1e-12)
    np.testing.assert_allclose(dq, dq0, atol=1e-9)
    np.testing.assert_allclose(ddq, ddq0, atol=1e-7)
    for k in range(4, N + 1):  # after the blend: exactly on the plan's waypoints
        np.testing.assert_allclose(ref.at(5.0 + times[k])[0], pts[k], atol=1e-12)
    q, dq, ddq = ref.at(ref.t_end + 1.0)
    np.testing.assert_allclose(q, pts[-1])
    assert not dq.any() and not ddq.any()
    # C2: velocity and acceleration have no steps across the knots and the blend's end
    ts = 5.0 + np.arange(0, 1.0, 2e-4)
    a = np.array([ref.at(t)[2] for t in ts])
    v = np.array([ref.at(t)[1] for t in ts])
    assert np.max(np.abs(np.diff(v, axis=0))) < 2e-2
    assert np.max(np.abs(np.diff(a, axis=0))) < 1.0
    # the exact-interpolation variant starts in the state and hits every future waypoint
    ref2 = Reference(0.0, q0, dq0, ddq0, pts, times, blend=None)
    np.testing.assert_allclose(ref2.at(0.0)[1], dq0, atol=1e-9)
    for k in range(1, N + 1):
        np.testing.assert_allclose(ref2.at(times[k])[0], pts[k], atol=1e-12)


def test_follow_tracks_a_smooth_plan_closely_and_smoothly(kin):
    """Re-planned every 0.1 s along a smooth path: the stream stays on it without braking."""
    sm = JointSmoother(kin.limits, path(0.0)[0])
    sm.reset(path(0.0)[0], path(0.0)[1])
    mon = LimitMonitor(sm.limits)
    outs, errs = [], []
    for tick in range(40):
        t = tick * DT_PLAN
        sm.follow(plan_at(t), DT_PLAN)
        for o in run(sm, mon, 100):
            outs.append(o)
            if tick >= 5:
                errs.append(np.abs(o.q - path(o.t)[0]).max())
    assert mon.total == 0, mon.first
    assert max(errs) < 1e-3
    # the path's own jerk: amp * w^3 per joint (a sine), about 0.18 rad/s^3
    assert rms_jerk(outs[500:]) < 1.0
    # while the old waypoint stream (time-optimal to each waypoint, then braking) is far rougher
    sm2 = JointSmoother(kin.limits, path(0.0)[0])
    sm2.reset(path(0.0)[0], path(0.0)[1])
    outs2 = []
    for tick in range(40):
        q1, dq1 = path((tick + 1) * DT_PLAN)
        sm2.set_target(q1, dq1)
        outs2 += [sm2.update() for _ in range(100)]
    assert rms_jerk(outs[500:]) < 0.1 * rms_jerk(outs2[500:])


def test_no_acceleration_step_at_replan(kin):
    """A new plan that disagrees with the current motion is joined in C2, not with a step."""
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    sm.follow(plan_at(0.0), DT_PLAN)
    run(sm, mon, 250)
    before = sm.output()
    assert np.abs(before.ddq).max() > 0.05  # really accelerating when the plan changes
    # the new plan heads the other way
    other = NEUTRAL_Q - 0.2 + np.outer(np.linspace(0, -0.3, N + 1), np.ones(7))
    sm.follow(other, DT_PLAN)
    outs = run(sm, mon, 300)
    ddq = np.array([before.ddq] + [o.ddq for o in outs])
    steps = np.abs(np.diff(ddq, axis=0))
    assert np.all(steps <= sm.limits.jerk * sm.dt * (1 + 1e-6))
    # and the first samples continue the previous acceleration (no jump to the new plan's)
    np.testing.assert_allclose(outs[0].ddq, before.ddq, atol=float(sm.limits.jerk.max()) * sm.dt * 1.01)
    assert mon.total == 0, mon.first


def test_random_plans_and_jumps_never_exceed_a_limit(kin):
    """Random plans (smooth, wild, beyond the range, jumping, late or early), stops, resumes."""
    rng = np.random.default_rng(2024)
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    lim = sm.limits
    mon = LimitMonitor(lim)
    gate = SafetyGate(lim)
    span = lim.upper - lim.lower
    q = NEUTRAL_Q.copy()
    for i in range(70):
        kind = rng.random()
        if kind < 0.4:  # a plausible plan from the current state
            v = rng.uniform(-0.8, 0.8, 7) * lim.velocity
            plan = sm.output().q + np.outer(DT_PLAN * np.arange(N + 1), v)
        elif kind < 0.7:  # a jump anywhere, also outside the range
            plan = np.tile(rng.uniform(lim.lower - 0.2 * span, lim.upper + 0.2 * span), (N + 1, 1))
            plan[0] = sm.output().q
            plan += np.cumsum(rng.normal(0, 0.1, (N + 1, 7)), axis=0)
        else:  # pinned to a limit and heading out of the range at full speed
            side = rng.random(7) < 0.5
            edge = np.where(side, lim.upper, lim.lower)
            plan = edge + np.outer(DT_PLAN * np.arange(N + 1), np.where(side, 1, -1) * lim.velocity)
        t0 = sm.t + rng.uniform(-0.15, 0.05)  # plans computed a little earlier or later
        sm.follow(plan, DT_PLAN, t0=t0)
        run(sm, mon, int(rng.integers(1, 250)), gate)
        if rng.random() < 0.15:
            sm.stop()
            run(sm, mon, int(rng.integers(1, 300)), gate)
            sm.resume()
    for _ in range(10):  # the last plan may end on the far side of a joint's range
        run(sm, mon, 1000, gate)
        if sm.at_rest:
            break
    assert mon.samples > 8000
    assert mon.counts == {k: 0 for k in mon.counts}, mon.first
    assert sm.at_rest and not sm.following  # the last plan ran out: settled at its end
    # the stream really used the limits (a too-timid smoother would pass trivially)
    assert mon.peak_ratio["velocity"] > 0.9 and mon.peak_ratio["acceleration"] > 0.9
    assert mon.peak_ratio["jerk"] > 0.9


def test_stop_during_follow_decelerates_jerk_limited_then_follows_again(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    mon = LimitMonitor(sm.limits)
    fast = NEUTRAL_Q + np.outer(DT_PLAN * np.arange(N + 1), 0.6 * sm.limits.velocity * np.sign(np.arange(7) % 2 - 0.5))
    sm.follow(fast, DT_PLAN)
    run(sm, mon, 400)
    speed0 = np.abs(sm.output().dq).max()
    assert speed0 > 0.3
    sm.stop()
    outs = run(sm, mon, 1500)
    assert sm.stopped and sm.at_rest
    speeds = [np.abs(o.dq).max() for o in outs]
    stopped_at = next(i for i, s in enumerate(speeds) if s == 0.0)
    assert stopped_at > 20  # a ramp, not a jump to zero
    assert max(speeds) <= speed0 + 1e-6
    held = sm.output().q
    sm.follow(plan_at(0.0), DT_PLAN)  # plans arriving while stopped do not move the arm
    run(sm, mon, 100)
    np.testing.assert_allclose(sm.output().q, held)
    sm.resume()
    run(sm, mon, 50)
    for tick in range(20):  # the next plans are followed again
        q = sm.output().q
        sm.follow(q + np.outer(DT_PLAN * np.arange(N + 1), np.full(7, 0.1)), DT_PLAN)
        run(sm, mon, 100)
    np.testing.assert_allclose(sm.output().dq, 0.1, atol=1e-3)
    assert mon.total == 0, mon.first


def test_bad_plans_are_rejected_and_set_target_takes_over(kin):
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    sm.follow(np.full((N + 1, 7), np.nan), DT_PLAN)
    assert sm.rejected == 1 and not sm.following
    run(sm, LimitMonitor(sm.limits), 10)
    np.testing.assert_allclose(sm.output().q, NEUTRAL_Q)
    try:
        sm.follow(np.zeros((N + 1, 6)), DT_PLAN)
    except ValueError:
        pass
    else:
        raise AssertionError("a plan with the wrong joint count must raise")
    sm.follow(plan_at(0.0), DT_PLAN)
    assert sm.following
    sm.set_target(NEUTRAL_Q)  # a waypoint replaces the plan
    assert not sm.following
    mon = LimitMonitor(sm.limits)
    run(sm, mon, 3000)
    np.testing.assert_allclose(sm.output().q, NEUTRAL_Q, atol=1e-9)
    assert mon.total == 0
