"""LimitMonitor and SafetyGate catch bad streams and commands."""

import numpy as np

from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.limits_check import LimitMonitor, SafetyGate


def test_clean_constant_stream(kin):
    mon = LimitMonitor(kin.limits)
    for _ in range(100):
        mon.observe(NEUTRAL_Q)
    assert mon.total == 0 and mon.samples == 100


def test_monitor_catches_each_kind(kin):
    lim = kin.limits
    # a step in position: velocity, acceleration and jerk all explode
    mon = LimitMonitor(lim)
    for k in range(10):
        mon.observe(NEUTRAL_Q + (0.1 if k >= 5 else 0.0))
    c = mon.counts
    assert c["velocity_violations"] >= 1 and c["acceleration_violations"] >= 1 and c["jerk_violations"] >= 1
    assert c["position_violations"] == 0
    # a smooth ramp just above the velocity limit: only velocity
    mon = LimitMonitor(lim)
    v = lim.velocity * 1.01
    for k in range(50):
        mon.observe(NEUTRAL_Q + v * k * 0.001)
    c = mon.counts
    assert c["velocity_violations"] == 49 and c["acceleration_violations"] == 0 and c["jerk_violations"] == 0
    # just outside the range
    mon = LimitMonitor(lim)
    q = lim.upper.copy()
    q[3] += 1e-4
    mon.observe(q)
    assert mon.counts["position_violations"] == 1
    assert mon.first[0][1:3] == ("position", 3)
    # a constant-acceleration ramp above the acceleration limit, velocity fine
    mon = LimitMonitor(lim)
    a = lim.acceleration * 1.05
    for k in range(20):
        mon.observe(NEUTRAL_Q + 0.5 * a * (k * 0.001) ** 2)
    c = mon.counts
    assert c["acceleration_violations"] == 18 and c["velocity_violations"] == 0
    mon.observe(np.full(7, np.nan))
    assert mon.counts["position_violations"] == 1


def test_safety_gate(kin):
    lim = kin.limits
    gate = SafetyGate(lim)
    assert gate.check(NEUTRAL_Q, np.zeros(7)) is None
    assert gate.check(lim.upper, lim.velocity) is None
    q = NEUTRAL_Q.copy()
    q[1] = lim.upper[1] + 0.01
    assert "joint 2 position" in gate.check(q, np.zeros(7))
    dq = np.zeros(7)
    dq[6] = -3.0
    assert "joint 7 velocity" in gate.check(NEUTRAL_Q, dq)
    assert "not finite" in gate.check(np.full(7, np.nan), np.zeros(7))
    assert "shape" in gate.check(np.zeros(6), np.zeros(6))
    assert gate.blocked == 4
