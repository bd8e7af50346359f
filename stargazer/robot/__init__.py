"""The arm: kinematics, 1 kHz smoothing, limit checks and backends (PyBullet, Franka).

::

    from stargazer.robot import JointSmoother, LimitMonitor, SafetyGate, make_backend
    backend = make_backend("pybullet")          # or make_backend("franka", host="172.16.0.2", ...): robot/registry.py

Heavy modules (pybullet, franky) are imported only when a backend is made.
"""

import importlib

#: name -> the submodule that defines it; imported on first use (PEP 562), so importing one
#: light submodule (``stargazer.robot.registry``, say) does not load pinocchio and scipy
_WHERE = {
    "Backend": "backend", "BackendError": "backend", "JointState": "backend",
    "NEUTRAL_Q": "kinematics", "Limits": "kinematics", "PandaKinematics": "kinematics", "default_kinematics": "kinematics",
    "LimitMonitor": "limits_check", "SafetyGate": "limits_check",
    "BACKENDS": "registry", "make_backend": "registry",
    "CAMERA_SCALE": "smoother", "NO_SCALE": "smoother", "JointSmoother": "smoother", "SafetyScale": "smoother",
    "SmootherOutput": "smoother", "camera_limits": "smoother",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "Backend", "BackendError", "JointState", "NEUTRAL_Q", "Limits", "PandaKinematics", "default_kinematics",
    "LimitMonitor", "SafetyGate", "CAMERA_SCALE", "NO_SCALE", "JointSmoother", "SafetyScale", "SmootherOutput",
    "camera_limits", "BACKENDS", "make_backend",
]

