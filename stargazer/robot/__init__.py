"""The arm: kinematics, 1 kHz smoothing, limit checks and backends (PyBullet, Franka).

::

    from stargazer.robot import JointSmoother, LimitMonitor, SafetyGate, make_backend
    backend = make_backend("pybullet")          # or make_backend("franka", host="172.16.0.2", ...): robot/registry.py

Heavy modules (pybullet, franky) are imported only when a backend is made.
"""

from .backend import Backend, BackendError, JointState
from .kinematics import NEUTRAL_Q, Limits, PandaKinematics, default_kinematics
from .limits_check import LimitMonitor, SafetyGate
from .registry import BACKENDS, make_backend
from .smoother import CAMERA_SCALE, NO_SCALE, JointSmoother, SafetyScale, SmootherOutput, camera_limits

__all__ = [
    "Backend", "BackendError", "JointState", "NEUTRAL_Q", "Limits", "PandaKinematics", "default_kinematics",
    "LimitMonitor", "SafetyGate", "CAMERA_SCALE", "NO_SCALE", "JointSmoother", "SafetyScale", "SmootherOutput",
    "camera_limits", "BACKENDS", "make_backend",
]

