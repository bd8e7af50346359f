"""What the director reads: one :class:`Cues` snapshot per tick.

Cues are produced by the detectors from :class:`~stargazer.cues.state.InstructorState`
frames.  Trees refer to them by name, so the names below are the cue vocabulary that
``stargazer tree check`` validates against.

* **flags** are booleans that tree conditions test (``raise_hand for 1.0 s``).
  Event-like flags (``speech_*``, ``hand_hidden``) stay true for at least 0.3 s so a tree
  ticking at 10 Hz or more cannot miss them.
* **points** are 3-D positions shots frame (``head``, ``hands_mid`` ...); a point that
  cannot be computed this tick is absent.
* **values** are scalars and vectors shots use (``hands_spread``, ``torso_normal`` ...).

::

    c = Cues(t=3.2, flags={"point_right": True}, points={"pointing_focus": np.array([1.1, 0.1, 0.05])})
    c.flag("point_right")      # True
    c.flag("raise_hand")       # False (absent flags are false)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

#: boolean cues, with a one-line meaning each (shown by ``stargazer tree check``)
FLAGS: dict[str, str] = {
    "raise_hand": "a hand is above the shoulder (hold time is the tree's job)",
    "raise_hand_left": "the left hand is above the left shoulder",
    "raise_hand_right": "the right hand is above the right shoulder",
    "point": "either hand is pointing (classifier >= 0.85, temporally filtered)",
    "point_left": "the left hand is pointing",
    "point_right": "the right hand is pointing",
    "two_hand_point": "both hands are pointing",
    "two_hand_forming": "both hands point, or one does and the classifier already calls the other pointing "
                        "(a two-hand point forming: its second hand's filter is a few frames behind)",
    "sweep": "a pointing fingertip sweeps horizontally fast (truck cue)",
    "hand_hidden": "a hand is hidden behind the body (reset cue, debounced)",
    "facing_camera": "the instructor faces the robot camera",
    "speaking": "an utterance is in progress or ended within the last 2 s",
    "speech_tight": "speech asked for a closer look",
    "speech_high": "speech asked for a view from above",
    "speech_normal": "speech asked for the normal view",
    "subject_lost": "the joints the current shots need are missing",
    "hands_visible": "both wrists are tracked",
    "head_visible": "the head is tracked",
}

#: 3-D points shots may frame
POINTS: dict[str, str] = {
    "head": "the head joint (proxy for the face)",
    "eyes": "estimated eye position (head lowered slightly)",
    "hands_mid": "midpoint of the hand tips at work: a hand farther than hands.apart from the other counts less, "
                 "down to 0 at apart + apart_fade (stargazer/cues/working_hands.py); both within it: their midpoint",
    "pointing_focus": "what the pointing finger's ray (wrist -> tip) meets: a prop's centre or a table point; "
                      "the paper's point 0.12 m beyond the fingertip when it meets nothing (detectors.yaml "
                      "pointing.focus)",
    "pointing_aim": "the paper's pointing focus: 0.12 m beyond the pointing fingertip along wrist -> tip, every "
                    "frame, held while the hand withdraws along its finger (the truck follows it); while a sweep "
                    "is on, a line fitted to it at constant speed (stargazer/cues/sweep_aim.py)",
    "fingertip_left": "left hand tip: the skeleton's; with detectors.yaml hands.landmarks: fuse, moved onto "
                      "the gesture webcam's fingertip ray and Kalman-filtered (HandEstimate)",
    "fingertip_right": "right hand tip (as fingertip_left)",
    "fingertip_mid": "midpoint of both hand tips (two-hand pointing)",
    "pointing_tip": "tip of the pointing hand",
    "torso": "spine mid",
}

#: scalar or vector values
VALUES: dict[str, str] = {
    "hands_spread": "mean hand distance to their centroid over the last 5 s, m, clipped to [0.10, 0.25]",
    "hands_mid_weights": "weight of the left and right tip in hands_mid, (2,) (0: missing or away from the work)",
    "torso_normal": "ground-plane unit vector the camera should look along to face the shoulders (2,)",
    "sweep_direction": "ground-plane unit vector of the finger trace (2,)",
    "sweep_speed": "horizontal fingertip speed, m/s",
    "pointing_aim_velocity": "velocity of pointing_aim (m/s, (3,)) while a sweep is on: the line fitted to its "
                             "points (stargazer/cues/sweep_aim.py); shots framing pointing_aim use it",
    "pointing_confidence_left": "classifier confidence, 0..1",
    "pointing_confidence_right": "classifier confidence, 0..1",
    "pointing_side": "'left' or 'right': the hand whose pointing focus is reported",
    "pointing_prop": "name of the prop the pointing ray meets (absent: the table or nothing)",
}


@dataclass(frozen=True)
class Cues:
    t: float
    flags: Mapping[str, bool] = field(default_factory=dict)
    points: Mapping[str, np.ndarray] = field(default_factory=dict)
    values: Mapping[str, Any] = field(default_factory=dict)

    def flag(self, name: str) -> bool:
        return bool(self.flags.get(name, False))

    def point(self, name: str) -> np.ndarray | None:
        return self.points.get(name)

    def value(self, name: str, default: Any = None) -> Any:
        return self.values.get(name, default)

    def to_dict(self) -> dict:
        def plain(v: Any) -> Any:
            if isinstance(v, np.ndarray):
                return [float(x) for x in v]
            if isinstance(v, (np.floating, np.integer)):
                return float(v)
            return v

        return {
            "t": self.t,
            "flags": {k: bool(v) for k, v in self.flags.items()},
            "points": {k: plain(v) for k, v in self.points.items()},
            "values": {k: plain(v) for k, v in self.values.items()},
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "Cues":
        return cls(
            t=float(d["t"]),
            flags=dict(d.get("flags", {})),
            points={k: np.asarray(v, float) for k, v in d.get("points", {}).items()},
            values={k: (np.asarray(v, float) if isinstance(v, list) else v) for k, v in d.get("values", {}).items()},
        )
