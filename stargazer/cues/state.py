"""The instructor as sensors report it: one timestamped :class:`InstructorState` per frame.

Joints are metres in the robot base frame (see :mod:`stargazer.workcell`).  A joint the
sensor did not see is *absent* from ``joints`` (``state.joint("wrist_left")`` returns
``None``); it never shifts or swaps the others.  Hand landmarks are the 21 MediaPipe points
per hand in image pixels of the gesture webcam::

    s = InstructorState(t=1.0, joints={"head": np.array([1.7, 0.0, 0.6])})
    s.joint("head")            # array([1.7, 0. , 0.6])
    s.joint("wrist_left")      # None: not seen this frame
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

#: every skeleton joint a state may carry (Kinect v2 names, lower-cased, side suffixed)
JOINTS: tuple[str, ...] = (
    "head", "neck", "spine_mid", "spine_base",
    "shoulder_left", "shoulder_right", "elbow_left", "elbow_right",
    "wrist_left", "wrist_right", "hand_tip_left", "hand_tip_right",
)
SIDES: tuple[str, ...] = ("left", "right")


@dataclass(frozen=True)
class Utterance:
    """One recognised sentence with its start and end times (seconds, session clock)."""

    text: str
    start: float
    end: float
    #: an intent label already decided upstream ("tight", "high", "normal", "none"), e.g. the
    #: prototype's ``{"shotType": ...}`` packets; ``None`` = classify ``text``
    intent: str | None = None
    #: the recogniser's n-best transcripts with their shares (summing to 1), when it kept them
    #: (:class:`stargazer.cues.asr.Decoding` ``nbest``); the intent is then judged over all of
    #: them (:mod:`stargazer.cues.nbest`).  Empty = ``text`` alone
    alternatives: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class InstructorState:
    t: float
    joints: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: unit vector of where the face points, when the sensor knows it
    head_direction: np.ndarray | None = None
    #: side -> (21, 2) landmark pixels; a missing hand is absent
    landmarks: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: utterances that *ended* since the previous state
    utterances: tuple[Utterance, ...] = ()
    #: image size of the gesture webcam the landmarks are in (width, height)
    image_size: tuple[int, int] = (1280, 720)
    #: side -> pointing confidence decided upstream (the prototype's MediaPipe sender sends
    #: only which hands point); used by the detectors when ``landmarks`` lacks that side
    pointing: Mapping[str, float] = field(default_factory=dict)
    #: seconds from the frame's capture (``t``) to this state being ready, when the sensor
    #: measured it (the camera source of :mod:`stargazer.sensing` does)
    latency: float | None = None
    #: side -> what that hand really points at (a simulated instructor's ground truth, for
    #: scoring; sensors never fill it)
    targets: Mapping[str, np.ndarray] = field(default_factory=dict)

    def joint(self, name: str) -> np.ndarray | None:
        if name not in JOINTS:
            raise KeyError(f"unknown joint '{name}'")
        return self.joints.get(name)

    def to_dict(self, targets: bool = False) -> dict:
        """JSON-ready form, used by the session log and the network schema.

        ``targets=True`` adds the truth-only ``targets`` (a simulated take's ``/instructor/truth``,
        so a replay scores the object shot the same way); the network schema has no such field."""
        return {
            "t": self.t,
            "joints": {k: [float(x) for x in v] for k, v in self.joints.items()},
            "head_direction": None if self.head_direction is None else [float(x) for x in self.head_direction],
            "landmarks": {k: np.asarray(v, float).round(2).tolist() for k, v in self.landmarks.items()},
            "utterances": [{"text": u.text, "start": u.start, "end": u.end, **({"intent": u.intent} if u.intent else {})}
                           for u in self.utterances],
            "image_size": list(self.image_size),
            **({"pointing": {k: float(v) for k, v in self.pointing.items()}} if self.pointing else {}),
            **({"latency": round(float(self.latency), 6)} if self.latency is not None else {}),
            **({"targets": {k: [float(x) for x in v] for k, v in self.targets.items()}} if targets and self.targets else {}),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> "InstructorState":
        return cls(
            t=float(d["t"]),
            joints={k: np.asarray(v, float) for k, v in d.get("joints", {}).items()},
            head_direction=None if d.get("head_direction") is None else np.asarray(d["head_direction"], float),
            landmarks={k: np.asarray(v, float) for k, v in d.get("landmarks", {}).items()},
            utterances=tuple(Utterance(u["text"], u["start"], u["end"], u.get("intent")) for u in d.get("utterances", [])),
            image_size=tuple(d.get("image_size", (1280, 720))),
            pointing={k: float(v) for k, v in d.get("pointing", {}).items()},
            latency=None if d.get("latency") is None else float(d["latency"]),
            targets={k: np.asarray(v, float) for k, v in d.get("targets", {}).items()},
        )
