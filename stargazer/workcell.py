"""The physical set-up shared by every stage: robot base, workbench and instructor.

All coordinates are metres in the robot base frame: ``x`` points from the robot towards
the instructor, ``y`` to the robot's left, ``z`` up.  The robot base sits on its own stand
at the height of the workbench surface, so the table top is the plane ``z = table_z``.

The paper's set-up: a 1.6 m x 0.8 m workbench whose centre is 1.2 m from the robot base;
the instructor stands behind the far edge, facing the robot::

    from stargazer.workcell import WORKCELL
    WORKCELL.table_center      # array([1.2, 0. , 0. ])
    WORKCELL.instructor_home   # where the instructor's spine base stands
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Workcell:
    table_center: np.ndarray = field(default_factory=lambda: np.array([1.2, 0.0, 0.0]))
    table_size: tuple[float, float] = (0.8, 1.6)  # extent along x (depth), along y (width)
    table_z: float = 0.0
    #: spine base of a standing instructor behind the far table edge
    instructor_home: np.ndarray = field(default_factory=lambda: np.array([1.75, 0.0, -0.05]))
    #: height of the instructor's eyes above the table when standing upright
    eye_height: float = 0.62

    @property
    def table_near_x(self) -> float:
        return float(self.table_center[0] - self.table_size[0] / 2)

    @property
    def table_far_x(self) -> float:
        return float(self.table_center[0] + self.table_size[0] / 2)


WORKCELL = Workcell()
