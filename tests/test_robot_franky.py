"""The Franka backend against franky-sim (MuJoCo, libfranka protocol on loopback)."""

import numpy as np
import pytest

from stargazer.robot.backend import BackendError
from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.smoother import JointSmoother

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sim():
    from stargazer.robot.franky_backend import FrankySim

    with FrankySim() as s:
        yield s


def test_start_asks_first_and_refusal_keeps_the_arm_still(sim):
    from stargazer.robot.franky_backend import FrankyBackend

    asked = []
    arm = FrankyBackend(sim.host, allow_no_realtime=True, dynamics_factor=0.5, confirm=lambda m: asked.append(m) or False)
    q_before = arm.state().q
    target = q_before + 0.3
    target[3] = -1.9
    with pytest.raises(BackendError, match="not confirmed"):
        arm.start(target)
    assert asked and "start configuration" in asked[0] and "deg" in asked[0]
    np.testing.assert_allclose(arm.state().q, q_before, atol=1e-3)
    arm.confirm = lambda m: True
    arm.start(NEUTRAL_Q)  # slow move, confirmed
    np.testing.assert_allclose(arm.state().q, NEUTRAL_Q, atol=0.03)
    arm.close()


def test_session_reaches_the_planned_configurations(sim, kin):
    """A planner-like stream of waypoints (10 Hz) through our smoother, streamed at 1 kHz."""
    from stargazer.robot.franky_backend import FrankyBackend

    arm = FrankyBackend(sim.host, allow_no_realtime=True, yes=True, dynamics_factor=0.5)
    np.testing.assert_allclose(arm.limits.velocity, 0.5 * kin.limits.velocity)
    np.testing.assert_allclose(arm.robot.joint_velocity_limit.get(), arm.limits.velocity)
    arm.start(NEUTRAL_Q)
    sm = JointSmoother(kin.limits, NEUTRAL_Q)
    waypoints = [NEUTRAL_Q + 0.2 * np.sin(0.4 * k) * np.array([1, 0.5, 1, 0.5, 1, 1, 1.0]) for k in range(1, 16)]
    errors = []
    for wp in waypoints:
        sm.set_target(wp)
        for _ in range(100):
            o = sm.update()
            arm.command(o.q, o.dq)
        errors.append(np.abs(arm.state().q - o.q).max())  # the arm vs. what it was told ~50 ms ago
    for _ in range(800):
        o = sm.update()
        arm.command(o.q, o.dq)
    arm.stop()
    assert np.median(errors) < 0.05
    np.testing.assert_allclose(arm.state().q, waypoints[-1], atol=0.03)
    assert arm.stats["sent"] > 1000
    assert arm.error is None
    arm.close()


def test_waypoint_mode_uses_frankys_ruckig(sim):
    from stargazer.robot.franky_backend import FrankyBackend

    arm = FrankyBackend(sim.host, allow_no_realtime=True, yes=True, mode="waypoints", dynamics_factor=0.5)
    arm.start(NEUTRAL_Q)
    with pytest.raises(BackendError, match="send_waypoint"):
        arm.command(NEUTRAL_Q, np.zeros(7))
    goal = NEUTRAL_Q + 0.1
    arm.send_waypoint(goal)
    import time

    deadline = time.monotonic() + 10
    while np.abs(arm.state().q - goal).max() > 0.01 and time.monotonic() < deadline:
        time.sleep(0.05)
    arm.stop()
    np.testing.assert_allclose(arm.state().q, goal, atol=0.03)
    arm.close()


def test_lost_robot_is_a_clear_backend_error(kin):
    from stargazer.robot.franky_backend import FrankyBackend, FrankySim

    with FrankySim() as own:
        arm = FrankyBackend(own.host, allow_no_realtime=True, yes=True, dynamics_factor=0.5)
        arm.start(NEUTRAL_Q)
        own.stop()  # the robot goes away mid-take
        with pytest.raises(BackendError) as info:
            for _ in range(3000):
                arm.command(NEUTRAL_Q, np.zeros(7))
        assert "Franka" in str(info.value)
        arm.stop()  # never raises
        assert arm.error is not None


def test_connecting_to_nothing_is_a_backend_error():
    from stargazer.robot.franky_backend import FrankyBackend

    with pytest.raises(BackendError, match="cannot connect"):
        FrankyBackend("127.254.254.254", allow_no_realtime=True)
