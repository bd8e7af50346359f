"""What the sensors make of the instructor: rate, latency, jitter and dropouts.

A Kinect-like skeleton at 30 Hz, a gesture webcam for hand landmarks, and a speech
recogniser that delivers each utterance a little after it ends.  Frames are stamped with
their *arrival* time (capture + latency), the clock the UDP source uses too::

    model = SensorModel(rate_hz=30, latency_s=0.05, jitter_m=0.008, frame_drop=0.01)
    sim = SimulatedInstructor(Scenario.load("smoke"), sensor=model, seed=1)
    frames = sim.sense(1.0)        # about 28 frames (1 s at 30 Hz, minus latency and drops)

Randomness is drawn frame by frame in capture order from ``seed``, so the same seed gives
the same frames however often :meth:`SensorStream.until` is called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..cues.state import JOINTS, InstructorState, Utterance


#: SensorModel fields that are probabilities
_PROBABILITIES = ("frame_drop", "joint_dropout", "landmark_miss")


@dataclass(frozen=True)
class SensorModel:
    rate_hz: float = 30.0
    #: capture -> arrival delay of skeleton and landmark frames
    latency_s: float = 0.05
    #: standard deviation of joint position noise (m), per axis
    jitter_m: float = 0.006
    #: standard deviation of landmark pixel noise
    landmark_jitter_px: float = 1.2
    #: probability that a whole frame is lost
    frame_drop: float = 0.01
    #: per joint and frame, probability that a dropout starts
    joint_dropout: float = 0.002
    #: mean length of a joint dropout (s), exponentially distributed
    dropout_s: float = 0.25
    #: per hand and frame, probability that the webcam misses the hand
    landmark_miss: float = 0.02
    #: a hand behind the torso plane is hidden from the skeleton sensor
    occlusion: bool = True
    #: the face direction is reported (a face tracker is running)
    head_direction: bool = True
    head_direction_noise_deg: float = 4.0
    #: end of an utterance -> its transcript arrives
    asr_latency_s: float = 0.45

    def replaced(self, **values: str) -> "SensorModel":
        """A copy with fields given as text (``latency_s="0.1"``, ``occlusion="false"``).

        Raises ``ValueError`` naming the field for an unknown field or a value out of range::

            SensorModel().replaced(latency_s="0.1", frame_drop="0.05")
        """
        from dataclasses import fields

        from ..errors import did_you_mean

        types = {f.name: f.type for f in fields(self)}
        out = {}
        for key, text in values.items():
            if key not in types:
                raise ValueError(f"unknown sensor setting '{key}'{did_you_mean(key, types)}; "
                                 f"settings: {', '.join(types)}")
            text = str(text).strip()
            if types[key] in (bool, "bool"):
                if text.lower() not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
                    raise ValueError(f"sensor setting '{key}' is true or false, got '{text}'")
                out[key] = text.lower() in ("true", "1", "yes", "on")
                continue
            try:
                v = float(text)
            except ValueError:
                raise ValueError(f"sensor setting '{key}' is a number, got '{text}'") from None
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"sensor setting '{key}' must be a finite number >= 0, got '{text}'")
            if key in _PROBABILITIES and v > 1:
                raise ValueError(f"sensor setting '{key}' is a probability in [0, 1], got '{text}'")
            if key == "rate_hz" and not 1 <= v <= 1000:
                raise ValueError(f"sensor setting 'rate_hz' must be in [1, 1000] Hz, got '{text}'")
            out[key] = v
        return replace(self, **out)

    @classmethod
    def perfect(cls) -> "SensorModel":
        """No noise, no loss, no latency (30 Hz): for scripted tests."""
        return cls(latency_s=0.0, jitter_m=0.0, landmark_jitter_px=0.0, frame_drop=0.0, joint_dropout=0.0,
                   landmark_miss=0.0, head_direction_noise_deg=0.0, asr_latency_s=0.0)

    def with_(self, **kw) -> "SensorModel":
        return replace(self, **kw)

    def stream(self, instructor, seed: int = 0) -> "SensorStream":
        return SensorStream(self, instructor, seed)


@dataclass
class SensorStream:
    """Sequential frame generator for one :class:`SimulatedInstructor`."""

    model: SensorModel
    instructor: object
    seed: int = 0
    _k: int = 0
    _down_until: dict = field(default_factory=dict)
    _delivered_utts: int = 0
    dropped_frames: int = 0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng([7, self.seed])
        sc = self.instructor.scenario
        self._utts = sorted(sc.utterances(), key=lambda u: u[1])

    def until(self, t: float) -> list[InstructorState]:
        m = self.model
        out: list[InstructorState] = []
        dt = 1.0 / m.rate_hz
        while True:
            tc = self._k * dt
            ta = tc + m.latency_s
            if ta > t + 1e-9:
                break
            self._k += 1
            frame = self._frame(tc, ta)
            if frame is not None:
                out.append(frame)
        return out

    def _frame(self, tc: float, ta: float) -> InstructorState | None:
        m, rng = self.model, self._rng
        truth = self.instructor.truth(tc)
        # utterances whose transcript is due by this arrival time
        utts = []
        while self._delivered_utts < len(self._utts) and self._utts[self._delivered_utts][1] + m.asr_latency_s <= ta:
            s0, s1, txt, _ = self._utts[self._delivered_utts]
            utts.append(Utterance(txt, s0, s1))
            self._delivered_utts += 1
        # draw every random number each frame so streams stay aligned across settings
        drop_frame = rng.uniform() < m.frame_drop
        starts = rng.uniform(size=len(JOINTS))
        lengths = rng.exponential(max(m.dropout_s, 1e-6), size=len(JOINTS))
        noise = rng.normal(0.0, 1.0, size=(len(JOINTS), 3))
        lm_miss = rng.uniform(size=2)
        lm_noise = rng.normal(0.0, 1.0, size=(2, 21, 2))
        hd_noise = rng.normal(0.0, 1.0, size=3)
        if drop_frame and not utts:
            self.dropped_frames += 1
            return None
        joints = {}
        torso_f = None
        if "shoulder_left" in truth.joints:
            s = truth.joints["shoulder_right"] - truth.joints["shoulder_left"]
            torso_f = np.array([-s[1], s[0], 0.0])  # chest forward = z x (right - left)
            torso_f /= max(np.linalg.norm(torso_f), 1e-9)
        hidden = {j for t0, t1, js in getattr(self.instructor, "occlusions", ()) if t0 <= tc < t1 for j in js}
        for i, name in enumerate(JOINTS):
            if name in hidden:
                continue
            if starts[i] < m.joint_dropout:
                self._down_until[name] = tc + lengths[i]
            if self._down_until.get(name, -1.0) > tc:
                continue
            p = truth.joints.get(name)
            if p is None:
                continue
            if m.occlusion and torso_f is not None and ("wrist" in name or "hand_tip" in name):
                behind = float(np.dot(p - truth.joints["spine_mid"], -torso_f))
                if behind > 0.04:
                    continue
            joints[name] = p + m.jitter_m * noise[i]
        landmarks = {}
        for j, side in enumerate(("left", "right")):
            px = truth.landmarks.get(side)
            if px is None or lm_miss[j] < m.landmark_miss:
                continue
            landmarks[side] = px + m.landmark_jitter_px * lm_noise[j]
        head_dir = None
        if m.head_direction and truth.head_direction is not None and "head" in joints:
            hd = truth.head_direction + np.radians(m.head_direction_noise_deg) * hd_noise
            head_dir = hd / np.linalg.norm(hd)
        return InstructorState(t=ta, joints=joints, head_direction=head_dir, landmarks=landmarks,
                               utterances=tuple(utts), image_size=truth.image_size)
