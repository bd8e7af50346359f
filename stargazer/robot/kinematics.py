"""Panda kinematics with a camera frame, from example-robot-data's URDF through pinocchio.

::

    kin = PandaKinematics()                 # the prototype's camera mount by default
    T = kin.camera_pose(q)                  # 4x4 world <- camera (OpenCV axes: z forward, x right, y down)
    J = kin.camera_jacobian(q)              # 6x7, world-aligned (linear; angular)
    kin.manipulability(q)                   # sqrt(det(J J^T)) of the camera frame
    kin.limits.velocity                     # per-joint rad/s, Franka's published values

The model is reduced to the seven arm joints (fingers locked).  The camera frame is a
pinocchio frame on ``panda_joint7`` at ``panda_link8 * mount``.
"""

from __future__ import annotations

import functools
import math
import site
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))

#: the prototype's recovery configuration; a good, well-conditioned start pose
NEUTRAL_Q = np.array([-0.0912, 0.2390, 0.1224, -2.0232, -0.0508, 2.5641, 0.8076])
NEUTRAL_Q.setflags(write=False)  # shared by every stage: copy it (np.array(NEUTRAL_Q)) to change it


def _share_dir() -> Path:
    for base in [*site.getsitepackages(), site.getusersitepackages()]:
        p = Path(base) / "cmeel.prefix" / "share"
        if (p / "example-robot-data").is_dir():
            return p
    raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data)")


def panda_urdf_path() -> Path:
    """Path of example-robot-data's Panda URDF."""
    return _share_dir() / "example-robot-data/robots/panda_description/urdf/panda.urdf"


def panda_urdf_text(absolute_meshes: bool = True) -> str:
    """The URDF text; with ``absolute_meshes``, ``package://`` mesh paths become absolute (for PyBullet)."""
    text = panda_urdf_path().read_text()
    if absolute_meshes:
        text = text.replace("package://", str(_share_dir()) + "/")
    return text


@dataclass(frozen=True)
class Limits:
    """Per-joint limits.  Position from the URDF; the rest are Franka's published values."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]))
    acceleration: np.ndarray = field(default_factory=lambda: np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]))
    jerk: np.ndarray = field(default_factory=lambda: np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]))

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0, jerk: float = 1.0, margin: float = 0.0) -> "Limits":
        """A tighter copy: dynamic limits scaled, position range shrunk by ``margin`` rad each side."""
        return replace(
            self,
            lower=self.lower + margin,
            upper=self.upper - margin,
            velocity=self.velocity * velocity,
            acceleration=self.acceleration * acceleration,
            jerk=self.jerk * jerk,
        )


@dataclass(frozen=True)
class CameraMount:
    """Placement of the camera's optical frame relative to ``panda_link8``.

    Default: the prototype's phone mount, (0.002, -0.003, 0.087) m from the flange, rotated
    -pi/4 about the flange axis, with the optical axis tilted 45 deg off the flange axis.
    """

    translation: tuple[float, float, float] = (0.002, -0.003, 0.087)
    yaw: float = -math.pi / 4  # about the flange z axis
    tilt: float = math.pi / 4  # optical axis away from the flange axis (about the mount's y axis)
    roll: float = math.pi / 2  # about the optical axis: landscape image, x right, y down

    def transform(self) -> pin.SE3:
        rot = pin.utils.rotate("z", self.yaw) @ pin.utils.rotate("y", self.tilt) @ pin.utils.rotate("z", self.roll)
        return pin.SE3(rot, np.array(self.translation, float))


class PandaKinematics:
    def __init__(self, mount: CameraMount | None = None):
        self.mount = mount or CameraMount()
        full = pin.buildModelFromXML(panda_urdf_text(absolute_meshes=False))
        lock = [full.getJointId(n) for n in full.names[1:] if n not in ARM_JOINTS]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full))
        self.data = self.model.createData()
        link8 = self.model.frames[self.model.getFrameId("panda_link8")]
        self.joint7 = self.model.getJointId("panda_joint7")
        placement = link8.placement * self.mount.transform()
        self.camera_frame = self.model.addFrame(
            pin.Frame("camera", self.joint7, link8.parentFrame, placement, pin.FrameType.OP_FRAME)
        )
        self.data = self.model.createData()
        self.limits = Limits(lower=self.model.lowerPositionLimit.copy(), upper=self.model.upperPositionLimit.copy())

    @property
    def nq(self) -> int:
        return self.model.nq

    def camera_pose(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return self.data.oMf[self.camera_frame].homogeneous.copy()

    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous.copy()

    def camera_jacobian(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, self.camera_frame, pin.LOCAL_WORLD_ALIGNED).copy()

    def manipulability(self, q: np.ndarray) -> float:
        J = self.camera_jacobian(q)
        return float(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


@functools.lru_cache(maxsize=1)
def default_kinematics() -> PandaKinematics:
    """A shared instance with the default mount (building the model takes ~50 ms)."""
    return PandaKinematics()
