"""CasADi camera FK against pinocchio."""

import casadi as ca
import numpy as np

from stargazer.planner.casadi_fk import CameraFK


def test_casadi_fk_matches_pinocchio(kin):
    fk = CameraFK(kin)
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(kin.limits.lower, kin.limits.upper)
        assert np.abs(fk.homogeneous(q) - kin.camera_pose(q)).max() < 1e-9
        assert np.abs(fk.jacobian(q) - kin.camera_jacobian(q)).max() < 1e-9


def test_casadi_fk_is_symbolic_and_differentiable(kin):
    fk = CameraFK(kin)
    q = ca.SX.sym("q", 7)
    p, R = fk.pose(q)
    dp = ca.Function("dp", [q], [ca.jacobian(p, q)])
    q0 = np.array([0.1, 0.2, -0.1, -1.9, 0.05, 2.2, 0.7])
    assert np.abs(np.array(dp(q0)) - kin.camera_jacobian(q0)[:3]).max() < 1e-9
    # the rotation is orthonormal
    Rn = np.array(ca.Function("R", [q], [R])(q0))
    assert np.abs(Rn.T @ Rn - np.eye(3)).max() < 1e-12
