"""Body detectors: torso direction from the shoulder line, and facing the camera.

::

    torso = Torso(time_constant_s=0.35, min_shoulder_width=0.12)
    torso.update(state)      # ground-plane unit vector the camera should look along (2,)
                             # = minus the chest's forward direction; None until shoulders seen

    facing = Facing(angle_deg=20, release_deg=28, debounce_s=0.25, camera=[0.55, 0, 0.45])
    facing.update(state, camera_position=None)   # True while the face points at the camera
"""

from __future__ import annotations

import numpy as np

from .detect_hands import finite_joint
from .filters import Debounce, DirectionSmoother
from .state import InstructorState


def chest_forward(shoulder_left: np.ndarray, shoulder_right: np.ndarray) -> np.ndarray | None:
    """Ground-plane unit vector out of the chest: ``z x (right - left)``."""
    s = np.asarray(shoulder_right, float) - np.asarray(shoulder_left, float)
    f = np.array([-s[1], s[0]])
    n = float(np.linalg.norm(f))
    return f / n if n > 1e-9 else None


class Torso:
    """Smoothed ``torso_normal``; both shoulders are needed, a missing one keeps the last value."""

    def __init__(self, time_constant_s: float, min_shoulder_width: float):
        self.min_width = min_shoulder_width
        self.smoother = DirectionSmoother(time_constant_s)

    def update(self, state: InstructorState) -> np.ndarray | None:
        sl, sr = finite_joint(state, "shoulder_left"), finite_joint(state, "shoulder_right")
        raw = None
        if sl is not None and sr is not None and np.linalg.norm((sr - sl)[:2]) >= self.min_width:
            f = chest_forward(sl, sr)
            raw = None if f is None else -f
        return self.smoother.update(state.t, raw)

    @property
    def value(self) -> np.ndarray | None:
        return self.smoother.value


class Facing:
    """The reported face direction points at the camera (hysteresis, debounced)."""

    def __init__(self, angle_deg: float, release_deg: float, debounce_s: float, camera, hands_margin_deg: float = 0.0):
        self.cos_on, self.cos_off = np.cos(np.radians(angle_deg)), np.cos(np.radians(release_deg))
        self.debounce = Debounce(debounce_s, debounce_s)
        self.camera = np.asarray(camera, float)
        #: the face must point this much nearer the camera than the hands (deg): a camera framing
        #: the hands from close by sits where an instructor watching their hands looks anyway
        self.hands_margin = np.radians(hands_margin_deg)
        self.raw = False

    def update(self, state: InstructorState, camera_position=None, hands=None) -> bool:
        """``hands``: where the hands are (a point), when known: looking there is not facing."""
        head = finite_joint(state, "head")
        hd = state.head_direction
        cam = self.camera if camera_position is None else np.asarray(camera_position, float)
        if head is None or hd is None:
            self.raw = False
        else:
            hd = np.asarray(hd, float)
            n = float(np.linalg.norm(hd)) if hd.shape == (3,) and np.isfinite(hd).all() else 0.0
            to_cam = cam - head
            m = float(np.linalg.norm(to_cam))
            if n < 1e-6 or m < 1e-6:
                self.raw = False
            else:
                c = float(np.dot(hd / n, to_cam / m))
                self.raw = c >= (self.cos_off if self.raw else self.cos_on)
                to_hands = None if hands is None else np.asarray(hands, float) - head
                k = 0.0 if to_hands is None else float(np.linalg.norm(to_hands))
                if self.raw and k > 1e-6:
                    a_cam = float(np.arccos(np.clip(c, -1.0, 1.0)))
                    a_hands = float(np.arccos(np.clip(np.dot(hd / n, to_hands / k), -1.0, 1.0)))
                    self.raw = a_cam + self.hands_margin < a_hands
        return self.debounce.update(state.t, self.raw)
