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


@pytest.fixture(autouse=True)
def _close_arms(monkeypatch):
    """Every FrankyBackend a test opens is closed when it ends, failed or not: franky-sim serves one
    client, and an arm kept alive by a failed test's traceback made the next test's connect wait
    (CI hung on test_waypoint_mode_uses_frankys_ruckig)."""
    from stargazer.robot import franky_backend

    opened = []
    init = franky_backend.FrankyBackend.__init__

    def tracked(self, *a, **k):
        init(self, *a, **k)
        opened.append(self)

    monkeypatch.setattr(franky_backend.FrankyBackend, "__init__", tracked)
    yield
    for arm in opened:
        arm.close()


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
    errors, told = [], []
    arm.trace = []  # (robot time, index of the sample the feeder sent)
    for wp in waypoints:
        sm.set_target(wp)
        for _ in range(100):
            o = sm.update()
            arm.command(o.q, o.dq)
            told.append(o.q)
        # the arm against the sample the feeder last sent it (not the newest queued one, which is up
        # to the 50 ms buffer ahead, and further on a loaded machine: at load 5 that read 0.09 rad)
        q = arm.state().q
        errors.append(np.abs(q - told[arm.trace[-1][1]]).max())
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


def test_collision_thresholds_from_the_command_line_reach_the_arm(sim, tmp_path):
    import argparse

    from stargazer.robot.registry import make_backend
    from stargazer.session import cli_run
    from stargazer.session.build import backend_settings
    from stargazer.session.nodes import cli as cli_node

    p = argparse.ArgumentParser()
    cli_run.add_arguments(p)
    args = p.parse_args(["--scenario", "smoke", "--out", str(tmp_path / "x"), "--backend", "franka",
                         "--robot-host", sim.host, "--ignore-realtime-kernel", "--collision-torque", "30",
                         "--collision-force", "10,11,12,13,14,15"])
    arm = make_backend("franka", **backend_settings(cli_run.config_from_args(args)))  # connects and sets the collision behaviour
    try:
        assert arm.torque_thresholds.tolist() == [30.0] * 7
        assert arm.force_thresholds.tolist() == [10.0, 11.0, 12.0, 13.0, 14.0, 15.0]
    finally:
        arm.close()
    # without the flags: the backend's defaults; the robot node takes the same flags
    from stargazer.robot.backend import DEFAULT_TORQUE_THRESHOLDS

    plain = cli_run.config_from_args(p.parse_args(["--scenario", "smoke", "--out", str(tmp_path / "y")]))
    assert plain.collision_torque == DEFAULT_TORQUE_THRESHOLDS == (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
    node = argparse.ArgumentParser()
    cli_node.add_arguments(node)
    nargs = node.parse_args(["robot", "--backend", "franka", "--robot-host", sim.host, "--collision-torque", "25",
                             "--ignore-realtime-kernel"])
    s = cli_run.franka_settings(nargs)
    assert s["collision_torque"] == (25.0,) * 7 and s["allow_no_realtime"] is True


def test_close_lets_go_of_the_connection_so_another_client_can_connect(sim):
    import threading

    from stargazer.robot.franky_backend import FrankyBackend

    first = FrankyBackend(sim.host, allow_no_realtime=True)
    first.close()
    first.close()  # twice is fine
    with pytest.raises(BackendError, match="closed"):
        first.state()
    got = {}
    # libfranka serves one client: before close() released it, this connect blocked forever
    t = threading.Thread(target=lambda: got.setdefault("arm", FrankyBackend(sim.host, allow_no_realtime=True)),
                         daemon=True)
    t.start()
    t.join(20)
    assert not t.is_alive() and "arm" in got
    assert np.all(np.isfinite(got["arm"].state().q))
    got["arm"].close()


def test_a_franka_that_never_answers_is_a_backend_error_not_a_hang():
    import threading
    import types

    from stargazer.robot.franky_backend import _connect

    held = threading.Event()  # a robot another client holds: libfranka's connect waits for it
    fake = types.SimpleNamespace(Robot=lambda host, realtime_config: held.wait())
    try:
        with pytest.raises(BackendError, match="no answer in 0.2 s"):
            _connect(fake, "10.0.0.2", None, 0.2)
    finally:
        held.set()
