"""What stands in the simulated workcell: the workbench, props on it, and the instructor avatar.

Pure geometry (no PyBullet import), so shots and tests can frame "a named prop"::

    from stargazer.robot.scene import PROPS, prop_position, DEFAULT_POSE
    prop_position("mug")          # array([x, y, z]): the prop's centre, robot base frame
    PROPS["box"].top              # centre of its top face
    DEFAULT_POSE["head"]          # where the avatar's head is before any InstructorState

The avatar is drawn from the skeleton joints of :mod:`stargazer.cues.state` (segments between
joints, a head sphere, palms and an index finger from the palm to ``hand_tip_*``).  The
instructor faces ``-x``, so their left hand is on the ``-y`` side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stargazer.workcell import WORKCELL


@dataclass(frozen=True)
class Prop:
    name: str
    shape: str  # "box" | "cylinder"
    #: box: half extents (x, y, z); cylinder: (radius, half height)
    size: tuple[float, ...]
    center: np.ndarray
    rgba: tuple[float, float, float, float]

    @property
    def half_height(self) -> float:
        return float(self.size[2] if self.shape == "box" else self.size[1])

    @property
    def top(self) -> np.ndarray:
        return self.center + np.array([0.0, 0.0, self.half_height])


def _on_table(x: float, y: float, half_height: float) -> np.ndarray:
    return np.array([x, y, WORKCELL.table_z + half_height])


PROPS: dict[str, Prop] = {
    p.name: p
    for p in (
        Prop("lego_base", "box", (0.128, 0.128, 0.0055), _on_table(1.15, 0.0, 0.0055), (0.15, 0.55, 0.2, 1)),
        Prop("lego_brick", "box", (0.032, 0.016, 0.0115), _on_table(1.12, 0.06, 0.011 + 0.0115), (0.85, 0.1, 0.1, 1)),
        Prop("box", "box", (0.07, 0.10, 0.06), _on_table(1.05, 0.45, 0.06), (0.72, 0.55, 0.35, 1)),
        Prop("mug", "cylinder", (0.04, 0.05), _on_table(1.10, -0.42, 0.05), (0.2, 0.35, 0.8, 1)),
        Prop("screwdriver", "box", (0.09, 0.012, 0.012), _on_table(1.30, -0.20, 0.012), (0.95, 0.75, 0.1, 1)),
    )
}


def prop_position(name: str) -> np.ndarray:
    """Centre of a named prop (robot base frame).  Unknown names raise ``KeyError`` listing the known ones."""
    try:
        return PROPS[name].center.copy()
    except KeyError:
        raise KeyError(f"unknown prop '{name}' (known: {', '.join(sorted(PROPS))})") from None


@dataclass(frozen=True)
class TableGeometry:
    center: np.ndarray = field(default_factory=lambda: WORKCELL.table_center.copy())
    size: tuple[float, float] = WORKCELL.table_size
    thickness: float = 0.04
    leg_height: float = 0.75


TABLE = TableGeometry()


def _home(dx: float, dy: float, dz: float) -> np.ndarray:
    return WORKCELL.instructor_home + np.array([dx, dy, dz])


#: a relaxed standing pose behind the far table edge (hands resting near the table)
DEFAULT_POSE: dict[str, np.ndarray] = {
    "spine_base": _home(0.0, 0.0, 0.0),
    "spine_mid": _home(0.0, 0.0, 0.28),
    "neck": _home(0.0, 0.0, 0.53),
    "head": np.array([WORKCELL.instructor_home[0] - 0.02, 0.0, WORKCELL.table_z + WORKCELL.eye_height + 0.02]),
    "shoulder_left": _home(0.0, -0.19, 0.48),
    "shoulder_right": _home(0.0, 0.19, 0.48),
    "elbow_left": _home(-0.05, -0.24, 0.20),
    "elbow_right": _home(-0.05, 0.24, 0.20),
    "wrist_left": _home(-0.28, -0.20, 0.13),
    "wrist_right": _home(-0.28, 0.20, 0.13),
    "hand_tip_left": _home(-0.42, -0.19, 0.11),
    "hand_tip_right": _home(-0.42, 0.19, 0.11),
}

#: avatar segments: (name, from joint, to joint, radius m)
SEGMENTS: tuple[tuple[str, str, str, float], ...] = (
    ("torso_low", "spine_base", "spine_mid", 0.13),
    ("torso_high", "spine_mid", "neck", 0.14),
    ("neck", "neck", "head", 0.045),
    ("upper_arm_left", "shoulder_left", "elbow_left", 0.045),
    ("upper_arm_right", "shoulder_right", "elbow_right", 0.045),
    ("lower_arm_left", "elbow_left", "wrist_left", 0.035),
    ("lower_arm_right", "elbow_right", "wrist_right", 0.035),
)
HEAD_RADIUS = 0.10
PALM_HALF = (0.045, 0.04, 0.015)  # along the hand, across, thickness
FINGER_RADIUS = 0.009
SKIN = (0.93, 0.76, 0.62, 1.0)
SHIRT = (0.25, 0.3, 0.38, 1.0)
