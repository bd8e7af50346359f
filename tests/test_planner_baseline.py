"""The paper's single-step planner."""

import math

import numpy as np

from stargazer.planner.baseline import BOUNDS, BaselinePlanner, cartesian_to_polar, look_at, paper_cost, polar_to_cartesian
from stargazer.planner.request import CameraRequest, PlannerInput, Weights
from stargazer.robot.kinematics import NEUTRAL_Q


def test_paper_cost_hand_computed():
    # camera at (0.5, 0, 0.333), previous at (0.4, 0, 0.333), subject at (1.1, 0, -0.467):
    # r = (0.6, 0, -0.8), |r| = 1
    x, x_prev, f = np.array([0.5, 0, 0.333]), np.array([0.4, 0, 0.333]), np.array([1.1, 0, -0.467])
    look = np.array([0.0, 1.0])  # ground-plane look direction along +y; ours is +x
    # smooth: 2.0 * 0.1^2 = 0.02; orientation: 0.5 * |(1,0)-(0,1)|^2 = 1.0
    # distance: 0.2 * (1 - 0.5)^2 = 0.05; pitch: 1.0 * (0.8 - sin(pi/6))^2 = 0.09
    J = paper_cost(x, x_prev, f, 0.5, look, math.sin(math.pi / 6), w_s=2.0, w_o=0.5, w_z=0.2, w_p=1.0)
    assert J == pytest_approx(0.02 + 1.0 + 0.05 + 0.09)
    # a weight of 0 switches its term off
    assert paper_cost(x, x_prev, f, 0.5, look, 0.5, 2.0, 0.0, 0.0, 0.0) == pytest_approx(0.02)


def pytest_approx(v):
    import pytest

    return pytest.approx(v, abs=1e-12)


def test_polar_roundtrip_and_bounds():
    z = np.array([0.3, -0.5, 0.5])
    assert np.allclose(cartesian_to_polar(polar_to_cartesian(z)), z)
    assert BOUNDS[2] == (0.36, 0.66)


def test_look_at_is_level_and_keeps_x_axis_when_straight_down():
    R = look_at(np.array([0.5, 0.0, 0.5]), np.array([1.2, 0.3, 0.0]))
    assert abs(R[2, 0]) < 1e-12 and np.allclose(R.T @ R, np.eye(3))
    down = look_at(np.array([0.6, 0.0, 0.5]), np.array([0.6, 0.0, 0.0]), prev_x_axis=np.array([0.0, -1.0, 0.0]))
    assert np.all(np.isfinite(down)) and np.allclose(down[:, 0], [0, -1, 0])


def test_baseline_tracks_within_bounds(kin):
    base = BaselinePlanner(kin)
    q, dq = NEUTRAL_Q.copy(), np.zeros(7)
    req = CameraRequest(shot="action", subject=np.array([1.1, 0.2, 0.1]), look_dir=np.array([1.0, 0.0]),
                        weights=Weights(smooth=2.0))
    errs = []
    for i in range(30):
        r = base.update(PlannerInput(t=0.1 * i, q=q, dq=dq, request=req))
        assert np.all(np.abs(r.q - q) <= base.limits.velocity * base.dt + 1e-12)
        q, dq = r.q, r.dq
        errs.append(r.framing_error)
    assert errs[-1] < errs[0] and errs[-1] < 0.05
