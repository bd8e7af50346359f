"""Kinematics: the camera frame, Jacobian and limits agree with first principles."""

import math

import numpy as np
import pytest
import pinocchio as pin

from stargazer.robot.kinematics import NEUTRAL_Q, CameraMount, PandaKinematics


def random_qs(kin, n, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.uniform(kin.limits.lower, kin.limits.upper) for _ in range(n)]


def test_reduced_to_seven_arm_joints(kin):
    assert kin.nq == 7
    assert [kin.model.names[i] for i in range(1, 8)] == [f"panda_joint{i}" for i in range(1, 8)]


def test_position_limits_come_from_urdf(kin):
    np.testing.assert_allclose(kin.limits.lower[[3, 5]], [-3.0718, -0.0175])
    np.testing.assert_allclose(kin.limits.upper[[3, 5]], [-0.0698, 3.7525])
    assert kin.limits.velocity.shape == (7,) and kin.limits.jerk[1] == 3750.0


def test_camera_frame_is_link8_times_mount(kin):
    mount = CameraMount().transform().homogeneous
    for q in random_qs(kin, 5):
        np.testing.assert_allclose(kin.camera_pose(q), kin.frame_pose(q, "panda_link8") @ mount, atol=1e-12)
    # the optical axis is 45 deg off the flange axis
    T8, Tc = kin.frame_pose(NEUTRAL_Q, "panda_link8"), kin.camera_pose(NEUTRAL_Q)
    assert math.isclose(math.degrees(math.acos(T8[:3, 2] @ Tc[:3, 2])), 45.0, abs_tol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(Tc[:3, 3] - T8[:3, 3]), np.linalg.norm([0.002, -0.003, 0.087]), atol=1e-12)


def test_neutral_pose_looks_at_the_workbench_level(kin):
    T = kin.camera_pose(NEUTRAL_Q)
    assert T[0, 2] > 0.8  # optical axis towards the instructor (+x)
    assert abs(T[2, 0]) < 0.01  # image x axis horizontal
    assert T[2, 1] < 0  # image y axis points down


def test_jacobian_matches_finite_differences(kin):
    for q in random_qs(kin, 3, seed=1):
        J = kin.camera_jacobian(q)
        eps = 1e-7
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = eps
            Tp, Tm = kin.camera_pose(q + dq), kin.camera_pose(q - dq)
            np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), atol=1e-6)
            dR = Tp[:3, :3] @ Tm[:3, :3].T
            np.testing.assert_allclose(J[3:, i], pin.log3(dR) / (2 * eps), atol=1e-6)


def test_manipulability_vanishes_at_a_singularity(kin):
    q = NEUTRAL_Q.copy()
    assert kin.manipulability(q) > 0.01
    q_straight = np.array([0.0, 0.0, 0.0, -0.0698, 0.0, 0.0, 0.0])  # arm almost straight up
    assert kin.manipulability(q_straight) < 0.2 * kin.manipulability(q)


def test_custom_mount_moves_the_camera():
    k = PandaKinematics(CameraMount(translation=(0.0, 0.0, 0.2), tilt=0.0, yaw=0.0, roll=0.0))
    T8, Tc = k.frame_pose(NEUTRAL_Q, "panda_link8"), k.camera_pose(NEUTRAL_Q)
    np.testing.assert_allclose(Tc[:3, 3], T8[:3, 3] + 0.2 * T8[:3, 2], atol=1e-12)


def test_the_shared_neutral_configuration_cannot_be_changed_in_place():
    # every stage starts from it; a test that once moved "its" copy in place shifted every
    # later planner test in the same process
    with pytest.raises(ValueError, match="read-only"):
        NEUTRAL_Q[0] += 0.2
    q = np.array(NEUTRAL_Q)
    q[0] += 0.2
    assert q[0] != NEUTRAL_Q[0]
