"""The robot node follows the planner's horizon (``plan.trajectory``) like the in-process session.

Plans are published from inside the backend every 100 samples (0.1 s of robot time), so the
robot sees the same plans at the same samples however loaded the machine is.
"""

import threading

import numpy as np
import pytest

from stargazer.session.nodes import PublishingPlanner, RobotNode
from stargazer.session.nodes.transport import LocalBus

AMP = np.array([0.3, 0.2, 0.0, 0.25, 0.0, 0.25, 0.3])  # within the smoother's camera limits (half speed)
W = 2 * np.pi * 0.4  # rad/s


def _ref(q0, t):
    t = np.asarray(t, float)[..., None]
    return q0 + AMP * np.sin(W * t), AMP * W * np.cos(W * t)


class _PlanningBackend:
    """Records every command; every 100 samples it publishes the next plan (like a 10 Hz planner)."""

    name = "recording"

    def __init__(self, bus, q0, horizon: bool, extra=None):
        self.bus, self.q0, self.horizon, self.extra = bus, q0, horizon, extra or {}
        self.q, self.seq = [], 0

    def start(self, q0):
        self._plan(0.0)

    def _plan(self, t):
        self.seq += 1
        q, dq = _ref(self.q0, t + 0.1)
        msg = {"t": t, "seq": self.seq, "q": q.tolist(), "dq": dq.tolist(), "dt": 0.1, "sent": None}
        if self.horizon:
            msg["trajectory"] = _ref(self.q0, t + 0.1 * np.arange(11))[0].tolist()
        msg.update(self.extra)
        self.bus.publish("plan", msg)

    def command(self, q, dq):
        self.q.append(np.array(q, float))
        if len(self.q) % 100 == 0:
            self._plan(len(self.q) * 0.001)

    def state(self):
        return None

    def stop(self):
        pass


def _run(horizon: bool, extra=None, seconds=3.0):
    from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics

    kin = default_kinematics()
    q0 = np.asarray(NEUTRAL_Q, float)
    bus = LocalBus()
    backend = _PlanningBackend(bus, q0, horizon, extra)
    robot = RobotNode(bus, backend, kin=kin, q0=q0, quiet=True)
    summary = robot.run(stop=threading.Event(), duration=seconds)
    q = np.array(backend.q[: int(seconds * 1000)])
    # steady state: after the start-up (from rest onto a moving reference) has settled
    jerk = (np.diff(q, 3, axis=0) / 0.001 ** 3)[1500:]
    t = 0.001 * np.arange(1, len(q) + 1)
    err = np.abs(q - _ref(q0, t)[0])[1500:]
    return summary, float(np.sqrt(np.mean(jerk ** 2))), float(err.max())


def test_robot_follows_the_horizon_with_much_lower_jerk_than_waypoints():
    s_follow, jerk_follow, err_follow = _run(horizon=True)
    s_target, jerk_target, err_target = _run(horizon=False)
    # every plan of the 3 s followed: at the start and after each 100 samples up to 2.9 s (+1 when
    # the loop's last burst runs past 3 s; later ones arrive while the arm brakes at the end)
    assert 30 <= s_follow["plans_followed"] <= 31 and s_follow["plans"] >= 31
    assert s_target["plans_followed"] == 0
    print(f"rms jerk follow {jerk_follow:.1f} vs set_target {jerk_target:.1f} rad/s^3; "
          f"max tracking error {err_follow:.4f} vs {err_target:.4f} rad")
    for s in (s_follow, s_target):
        assert s["limit_violations"] == 0 and s["gate_blocked"] == 0 and s["plans_malformed"] == 0
    # the horizon is a C2 path: following it is on the reference with little jerk, while steering to
    # a waypoint every 0.1 s keeps hitting the jerk limit and lags
    assert jerk_follow < 0.1 * jerk_target, (jerk_follow, jerk_target)
    assert err_follow < 0.005 and err_follow < 0.5 * err_target, (err_follow, err_target)


class _StallingBackend(_PlanningBackend):
    """Like the planning backend, but one command blocks for 0.8 s (a slow first call, a loaded machine)."""

    def command(self, q, dq):
        if len(self.q) == 500:
            import time
            time.sleep(0.8)
        super().command(q, dq)


def test_a_stall_of_the_robot_loop_itself_is_not_taken_for_a_silent_director():
    from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics

    kin = default_kinematics()
    q0 = np.asarray(NEUTRAL_Q, float)
    bus = LocalBus()
    backend = _StallingBackend(bus, q0, horizon=True)
    robot = RobotNode(bus, backend, kin=kin, q0=q0, quiet=True)
    summary = robot.run(stop=threading.Event(), duration=1.5)
    # the loop lost 0.8 s of wall time, more than plan_timeout (0.5 s), but plans kept coming
    # every 0.1 s of robot time: the arm goes on following them
    assert summary["stops"] == 0 and robot.events == []
    assert summary["late_skips"] >= 1 and summary["plans_followed"] >= 14


@pytest.mark.parametrize("bad", [
    {"trajectory": [[0.0] * 7]},                                   # one row
    {"trajectory": [[0.0] * 6, [0.0] * 6]},                        # 6 joints
    {"trajectory": [[0.0] * 7, [0.0] * 5]},                        # ragged
    {"trajectory": [[0.0] * 7, [float("nan")] * 7]},               # not finite
    {"trajectory": [[0.0] * 7] * 3, "dt": 0.0},                    # no time step
    {"trajectory": [[0.0] * 7] * 3, "dt": None},
    {"trajectory": "rows"},
])
def test_a_malformed_horizon_drops_the_plan(bad):
    bus = LocalBus()
    robot = RobotNode(bus, backend=None, quiet=True)
    bus.publish("plan", {"t": 0.0, "seq": 1, "q": [0.0] * 7, "dq": [0.0] * 7, "dt": 0.1, **bad})
    assert robot.stats["plans_malformed"] == 1 and robot._plan is None
    bus.publish("plan", {"t": 0.0, "seq": 2, "q": [0.0] * 7, "dq": [0.0] * 7, "dt": 0.1,
                         "trajectory": [[0.0] * 7] * 3})
    assert robot.stats["plans"] == 1 and robot._plan["trajectory"].shape == (3, 7)


def test_the_director_publishes_the_horizon_unless_it_is_the_baseline():
    from stargazer.planner.baseline import BaselinePlanner
    from stargazer.planner.mpc import CameraPlanner
    from stargazer.planner.request import CameraRequest, PlannerInput
    from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics

    kin = default_kinematics()
    bus = LocalBus()
    got = []
    bus.subscribe("plan", lambda tp, m: got.append(m))
    pub = PublishingPlanner(CameraPlanner(kin=kin), bus)
    q0 = np.asarray(NEUTRAL_Q, float)
    pub.reset(q0)
    req = CameraRequest(shot="action", subject=np.array([1.2, 0.1, 0.05]))
    res = pub.update(PlannerInput(t=0.0, q=q0, dq=np.zeros(7), request=req))
    traj = np.array(got[-1]["trajectory"])
    assert traj.shape == (len(res.trajectory), 7) and len(traj) > 2
    assert np.allclose(traj, res.trajectory) and got[-1]["dt"] == pytest.approx(res.dt)

    # the baseline: the session's smoother steers to its waypoints, so does the robot
    base = PublishingPlanner(BaselinePlanner(kin=kin), bus)
    base.reset(q0)
    base.update(PlannerInput(t=0.1, q=q0, dq=np.zeros(7), request=req))
    assert "trajectory" not in got[-1] and len(got[-1]["q"]) == 7
