"""The robot backend contract: what PyBullet and a real Franka both provide.

The session streams smoothed joint targets (1 kHz samples from the Ruckig smoother)::

    backend.start(q0)                  # move (or teleport, in simulation) to q0
    backend.command(q, dq)             # one 1 kHz sample, already inside every limit
    state = backend.state()            # measured JointState
    image = backend.render(fov_deg=60)  # HxWx3 uint8 camera view, or None if no camera
    backend.stop()

Backends also accept the instructor's state so a simulator can pose its avatar; a real
robot ignores it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class JointState:
    t: float
    q: np.ndarray
    dq: np.ndarray


class BackendError(RuntimeError):
    """A backend could not carry out a command; the session stops the arm and reports it."""


@runtime_checkable
class Backend(Protocol):
    name: str

    def start(self, q0: np.ndarray) -> None: ...

    def command(self, q: np.ndarray, dq: np.ndarray) -> None: ...

    def state(self) -> JointState: ...

    def render(self, fov_deg: float = 60.0, width: int = 640, height: int = 360) -> np.ndarray | None: ...

    def set_instructor(self, state) -> None: ...

    def stop(self) -> None: ...


#: Franka's default collision thresholds are high; camera work wants a sensitive arm
#: (:class:`~stargazer.robot.franky_backend.FrankyBackend`; ``--collision-torque/--collision-force``)
DEFAULT_TORQUE_THRESHOLDS = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)  # Nm
DEFAULT_FORCE_THRESHOLDS = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)  # N, Nm
