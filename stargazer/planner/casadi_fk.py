"""The camera frame's forward kinematics as a CasADi function of the seven joint angles.

Pinocchio 4 ships without ``pinocchio.casadi``, so the chain is rebuilt here from the
pinocchio model itself: every arm joint is a revolute joint about its local z axis
(``JointModelRZ`` in the Panda URDF; checked at build time), placed by
``model.jointPlacements[i]``, and the camera is the frame ``kin.camera_frame`` on joint 7::

    import casadi as ca
    fk = CameraFK(default_kinematics())
    p, R = fk.pose(q)                 # q: CasADi SX/MX or numbers -> position (3), rotation (3x3)
    fk.function                       # ca.Function("camera_fk", [q], [p, R])
    fk.jacobian(q)                    # 6x7 world-aligned geometric Jacobian (linear; angular)

The result agrees with ``PandaKinematics.camera_pose`` to machine precision
(tests/test_planner_fk.py).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _rz(c, s):
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


class CameraFK:
    """Symbolic FK of the camera frame built from a :class:`PandaKinematics` model."""

    def __init__(self, kin):
        model = kin.model
        if model.nq != 7 or model.njoints != 8:
            raise ValueError(f"expected the 7-joint reduced Panda model, got nq={model.nq}")
        self.placements = []
        for i in range(1, model.njoints):
            kind = model.joints[i].shortname()
            if kind != "JointModelRZ":
                raise ValueError(f"joint {model.names[i]} is {kind}; CameraFK handles revolute-z joints only")
            if model.parents[i] != i - 1:
                raise ValueError("CameraFK expects a serial chain")
            M = model.jointPlacements[i]
            self.placements.append((np.array(M.rotation), np.array(M.translation)))
        frame = model.frames[kin.camera_frame]
        if frame.parentJoint != model.njoints - 1:
            raise ValueError("the camera frame must hang on the last arm joint")
        self.camera_rotation = np.array(frame.placement.rotation)
        self.camera_translation = np.array(frame.placement.translation)
        q = ca.SX.sym("q", 7)
        p, R = self._chain(q)[-1]
        self.function = ca.Function("camera_fk", [q], [p, R], ["q"], ["p", "R"])
        J = self._jacobian_sx(q)
        self.jacobian_function = ca.Function("camera_jacobian", [q], [J], ["q"], ["J"])

    def _chain(self, q):
        """World placements (p, R) after each joint, the last being the camera frame.

        Entry i (0-based, i < 7) is joint i+1's frame *after* its rotation, so its z axis
        is the joint axis and its origin a point on it.
        """
        R = ca.DM.eye(3)
        p = ca.DM.zeros(3)
        out = []
        for i, (Mr, Mt) in enumerate(self.placements):
            p = p + ca.mtimes(R, ca.DM(Mt))
            R = ca.mtimes(ca.mtimes(R, ca.DM(Mr)), _rz(ca.cos(q[i]), ca.sin(q[i])))
            out.append((p, R))
        pc = p + ca.mtimes(R, ca.DM(self.camera_translation))
        Rc = ca.mtimes(R, ca.DM(self.camera_rotation))
        out.append((pc, Rc))
        return out

    def pose(self, q):
        """Camera position (3) and rotation (3x3, columns = camera x, y, z in the world)."""
        if isinstance(q, (ca.SX, ca.MX)):
            if isinstance(q, ca.SX):
                return self._chain(q)[-1]
            p, R = self.function(q)
            return p, R
        p, R = self.function(np.asarray(q, float))
        return np.array(p).ravel(), np.array(R)

    def joint_axes(self, q):
        """[(origin, axis)] of the seven joints in the world, symbolic if ``q`` is."""
        return [(p, R[:, 2]) for p, R in self._chain(q)[:-1]]

    def _jacobian_sx(self, q):
        chain = self._chain(q)
        pc = chain[-1][0]
        cols = []
        for p, R in chain[:-1]:
            z = R[:, 2]
            cols.append(ca.vertcat(ca.cross(z, pc - p), z))
        return ca.horzcat(*cols)

    def jacobian(self, q):
        """6x7 world-aligned Jacobian of the camera frame (linear rows first)."""
        return np.array(self.jacobian_function(np.asarray(q, float)))

    def homogeneous(self, q) -> np.ndarray:
        p, R = self.pose(np.asarray(q, float))
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        return T
