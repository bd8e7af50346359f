"""Packet parsers for the network cue inputs: our JSON schema and the prototype's formats.

Every parser takes the raw datagram bytes and returns a :class:`Packet`, or raises
:class:`PacketError` whose ``reason`` is one of :data:`REASONS`.  Nothing else escapes a
parser, whatever the bytes::

    parse_json(b'{"type": "state", "seq": 1, "joints": {"head": [1.7, 0, 0.7]}}')
    parse_kinect(b"head=0.1:0.7:1.7 leftWrist=...", KinectCalibration())
    parse_mediapipe(b'{"handedness": ["Left"], "face_found": false, "face_orientation": []}')
    parse_speech(b'{"shotType": "close-up"}')

The formats are documented in ``stargazer/cues/SCHEMA.md``; :data:`STATE_SCHEMA` is the JSON
schema of our own state packets.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .state import JOINTS

MAX_PACKET = 65507
MAX_COORD = 10.0          # metres from the robot base
MAX_TEXT = 1000
#: why a datagram was dropped (``stats[reason]`` of the UDP source): ``flood`` = not parsed because
#: the reader was over its parse budget; ``implausible`` = failed the plausibility gate
REASONS = ("oversize", "malformed", "truncated", "schema", "nan", "out_of_range", "duplicate", "out_of_order",
           "implausible", "flood")


class PacketError(Exception):
    def __init__(self, reason: str, detail: str = ""):
        assert reason in REASONS, reason
        self.reason, self.detail = reason, detail
        super().__init__(f"{reason}: {detail}" if detail else reason)


@dataclass
class Packet:
    """What one datagram says. ``None`` fields were not in the packet."""

    kind: str                                   # "state" | "hands" | "utterance"
    joints: dict[str, np.ndarray] | None = None
    head_direction: np.ndarray | None = None
    landmarks: dict[str, np.ndarray] = field(default_factory=dict)
    pointing: dict[str, float] = field(default_factory=dict)
    utterances: list[tuple[str, float | None, float | None, str | None]] = field(default_factory=list)
    image_size: tuple[int, int] | None = None
    seq: int | None = None
    t: float | None = None


# ----------------------------------------------------------------------------- helpers
def _decode_json(data: bytes) -> Any:
    if len(data) > MAX_PACKET:
        raise PacketError("oversize", f"{len(data)} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise PacketError("malformed", "not UTF-8") from None
    try:
        return json.loads(text, parse_constant=lambda c: float("nan"))
    except json.JSONDecodeError as err:
        stripped = text.rstrip()
        if stripped and err.pos >= len(stripped) and stripped[0] in "{[":
            raise PacketError("truncated", "JSON ends early") from None
        raise PacketError("malformed", f"not JSON ({err.msg})") from None
    except (RecursionError, ValueError):
        raise PacketError("malformed", "not JSON") from None


def _number(v: Any, what: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PacketError("schema", f"{what} must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise PacketError("nan", what)
    if not lo <= v <= hi:
        raise PacketError("out_of_range", f"{what} = {v:g}")
    return v


def _vector(v: Any, n: int, what: str, bound: float = MAX_COORD) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        raise PacketError("schema", f"{what} must be a list of {n} numbers")
    return np.array([_number(x, what, -bound, bound) for x in v])


def _side(label: Any) -> str:
    if not isinstance(label, str) or label.strip().lower() not in ("left", "right"):
        raise PacketError("schema", f"hand label {label!r} is not 'Left' or 'Right'")
    return label.strip().lower()


def _landmarks(v: Any, size: tuple[int, int], what: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != 21:
        raise PacketError("schema", f"{what} must be 21 [x, y] points")
    pts = np.array([_vector(p, 2, what, bound=1e6) if isinstance(p, list) and len(p) == 2
                    else _vector(p[:2] if isinstance(p, list) and len(p) == 3 else p, 2, what, 1e6) for p in v])
    w, h = size
    if (pts[:, 0] < -w).any() or (pts[:, 0] > 2 * w).any() or (pts[:, 1] < -h).any() or (pts[:, 1] > 2 * h).any():
        raise PacketError("out_of_range", f"{what} outside the image")
    return pts


def _image_size(v: Any) -> tuple[int, int]:
    if not isinstance(v, list) or len(v) != 2 or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
        raise PacketError("schema", "image_size must be [width, height] integers")
    if not all(16 <= x <= 16384 for x in v):
        raise PacketError("out_of_range", "image_size")
    return int(v[0]), int(v[1])


def _utterance(u: Any) -> tuple[str, float | None, float | None, str | None]:
    if not isinstance(u, dict):
        raise PacketError("schema", "an utterance must be an object")
    text = u.get("text", "")
    if not isinstance(text, str):
        raise PacketError("schema", "utterance text must be a string")
    if len(text) > MAX_TEXT:
        raise PacketError("out_of_range", "utterance text too long")
    start = None if u.get("start") is None else _number(u["start"], "utterance start", 0, 1e7)
    end = None if u.get("end") is None else _number(u["end"], "utterance end", 0, 1e7)
    if start is not None and end is not None and end < start:
        raise PacketError("out_of_range", "utterance ends before it starts")
    intent = u.get("intent")
    if intent is not None and (not isinstance(intent, str) or intent not in INTENT_LABELS):
        raise PacketError("schema", f"unknown intent {intent!r}")
    return text, start, end, intent


INTENT_LABELS = ("tight", "high", "normal", "none")


# ----------------------------------------------------------------------------- our JSON
STATE_SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "stargazer/instructor-packet/1",
    "title": "Stargazer instructor packet (UDP, one JSON object per datagram)",
    "type": "object",
    "properties": {
        "type": {"enum": ["state", "utterance"], "default": "state"},
        "seq": {"type": "integer", "minimum": 0, "description": "per-sender counter; repeats and small regressions are dropped, a large one is a sender restart"},
        "t": {"type": "number", "minimum": 0, "description": "sender clock, seconds; used for ordering when seq is absent"},
        "joints": {"type": "object", "propertyNames": {"enum": list(JOINTS)},
                   "additionalProperties": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
                   "description": "metres in the robot base frame; a missing joint is simply absent"},
        "head_direction": {"type": ["array", "null"], "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        "landmarks": {"type": "object", "propertyNames": {"enum": ["left", "right"]},
                      "additionalProperties": {"type": "array", "minItems": 21, "maxItems": 21,
                                               "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 3}}},
        "pointing": {"type": "object", "propertyNames": {"enum": ["left", "right"]},
                     "additionalProperties": {"type": "number", "minimum": 0, "maximum": 1}},
        "image_size": {"type": "array", "items": {"type": "integer"}, "minItems": 2, "maxItems": 2},
        "utterances": {"type": "array", "items": {"$ref": "#/$defs/utterance"}},
        "text": {"type": "string", "maxLength": MAX_TEXT},
        "start": {"type": "number"}, "end": {"type": "number"},
        "intent": {"enum": list(INTENT_LABELS) + [None]},
    },
    "additionalProperties": False,
    "$defs": {"utterance": {"type": "object", "required": ["text"], "properties": {
        "text": {"type": "string", "maxLength": MAX_TEXT}, "start": {"type": "number"}, "end": {"type": "number"},
        "intent": {"enum": list(INTENT_LABELS) + [None]}}}},
}
_STATE_KEYS = set(STATE_SCHEMA["properties"])


def parse_json(data: bytes) -> Packet:
    """Our schema (:data:`STATE_SCHEMA`): ``type`` ``state`` (default) or ``utterance``."""
    d = _decode_json(data)
    if not isinstance(d, dict):
        raise PacketError("schema", "top level must be an object")
    extra = set(d) - _STATE_KEYS
    if extra:
        raise PacketError("schema", f"unknown field(s) {sorted(extra)[:3]}")
    kind = d.get("type", "state")
    if kind not in ("state", "utterance"):
        raise PacketError("schema", f"unknown type {kind!r}")
    seq = d.get("seq")
    if seq is not None and (isinstance(seq, bool) or not isinstance(seq, int) or seq < 0 or seq > 2 ** 63):
        raise PacketError("schema" if not isinstance(seq, (int, float)) else "out_of_range", "seq")
    t = None if d.get("t") is None else _number(d["t"], "t", 0.0, 1e9)
    if kind == "utterance":
        return Packet("utterance", utterances=[_utterance(d)], seq=seq, t=t)
    size = _image_size(d["image_size"]) if "image_size" in d else (1280, 720)
    joints: dict[str, np.ndarray] = {}
    jd = d.get("joints", {})
    if not isinstance(jd, dict):
        raise PacketError("schema", "joints must be an object")
    for name, v in jd.items():
        if name not in JOINTS:
            raise PacketError("schema", f"unknown joint {name!r}")
        joints[name] = _vector(v, 3, f"joint {name}")
    hd = None
    if d.get("head_direction") is not None:
        hd = _vector(d["head_direction"], 3, "head_direction", bound=2.0)
        n = float(np.linalg.norm(hd))
        if not 0.5 <= n <= 1.5:
            raise PacketError("out_of_range", "head_direction must be a unit vector")
        hd = hd / n
    lms = {}
    ld = d.get("landmarks", {})
    if not isinstance(ld, dict):
        raise PacketError("schema", "landmarks must be an object")
    for side, v in ld.items():
        lms[_side(side)] = _landmarks(v, size, f"landmarks {side}")
    pointing = {}
    pd = d.get("pointing", {})
    if not isinstance(pd, dict):
        raise PacketError("schema", "pointing must be an object")
    for side, v in pd.items():
        pointing[_side(side)] = _number(v, "pointing confidence", 0.0, 1.0)
    ud = d.get("utterances", [])
    if not isinstance(ud, list) or len(ud) > 16:
        raise PacketError("schema", "utterances must be a list (at most 16)")
    utts = [_utterance(u) for u in ud]
    return Packet("state", joints=joints, head_direction=hd, landmarks=lms, pointing=pointing, utterances=utts,
                  image_size=size, seq=seq, t=t)


# ----------------------------------------------------------------------------- Kinect text
#: Kinect v2 / Creepy Tracker joint names -> ours
KINECT_NAMES: dict[str, str] = {
    "head": "head", "neck": "neck", "spineShoulder": "neck", "spineMid": "spine_mid", "spineBase": "spine_base",
    "leftShoulder": "shoulder_left", "rightShoulder": "shoulder_right",
    "leftElbow": "elbow_left", "rightElbow": "elbow_right",
    "leftWrist": "wrist_left", "rightWrist": "wrist_right",
    "leftHandTip": "hand_tip_left", "rightHandTip": "hand_tip_right",
}
#: a token starts at a word boundary: no match attempt starts inside a word, so finding the tokens
#: is linear in the text (without the look-behind, text without ``=`` took quadratic time)
_TOKEN = re.compile(r"(?<![A-Za-z0-9_])([A-Za-z][A-Za-z0-9_]*)=([^\s=/;,|]*)")
_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


@dataclass(frozen=True)
class KinectCalibration:
    """Kinect camera space -> robot base frame: ``p_base = R @ flip(p) + t``.

    ``flip_x`` mirrors x first, as the prototype did (Kinect camera space is left-handed in
    the Creepy Tracker stream).  The default transform is the identity: the sender already
    expresses joints in the robot base frame, mirrored in x.  Use :meth:`prototype` for the
    authors' calibration chain, or :meth:`load` for a YAML file::

        flip_x: true
        rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]   # or quaternion: [x, y, z, w]
        translation: [0, 0, 0]
    """

    flip_x: bool = True
    rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    translation: tuple = (0.0, 0.0, 0.0)

    def to_base(self, p: np.ndarray) -> np.ndarray:
        q = np.array(p, float)
        if self.flip_x:
            q[0] = -q[0]
        return np.asarray(self.rotation) @ q + np.asarray(self.translation)

    def to_kinect(self, p: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_base` (used by senders and tests)."""
        q = np.asarray(self.rotation).T @ (np.asarray(p, float) - np.asarray(self.translation))
        if self.flip_x:
            q[0] = -q[0]
        return q

    @classmethod
    def from_quaternion(cls, translation, quaternion, flip_x: bool = True) -> "KinectCalibration":
        from scipy.spatial.transform import Rotation

        R = Rotation.from_quat(quaternion).as_matrix()
        return cls(flip_x, tuple(map(tuple, R)), tuple(map(float, translation)))

    @classmethod
    def prototype(cls) -> "KinectCalibration":
        """The authors' chain ``panda_link0 -> c930_camera -> kinect`` (static transforms of
        their ``start_sensors.launch``)."""
        from scipy.spatial.transform import Rotation

        R1 = Rotation.from_quat([0.999383, -0.0317308, 0.0100134, -0.0112099]).as_matrix()
        t1 = np.array([0.99006, -0.0839353, 1.27123])
        R2 = Rotation.from_quat([0.495875, 0.528110, -0.488846, -0.486041]).as_matrix()
        t2 = np.array([1.06315327, 0.58704665, 2.1859963])
        R, t = R1 @ R2, R1 @ t2 + t1
        return cls(True, tuple(map(tuple, R)), tuple(map(float, t)))

    @classmethod
    def load(cls, path: str | Path) -> "KinectCalibration":
        from ..errors import Problems
        from ..yamlsrc import LocDict, load_yaml

        doc = load_yaml(path)
        problems = Problems()
        if not isinstance(doc, LocDict):
            from ..errors import Location, UserError

            raise UserError("a calibration must be a mapping (flip_x, rotation|quaternion, translation)", Location(str(path), 1, 1))
        for k in doc:
            if k not in ("flip_x", "rotation", "quaternion", "translation"):
                from ..errors import did_you_mean

                problems.add(doc.loc_of(k), f"unknown key '{k}'{did_you_mean(str(k), ['flip_x', 'rotation', 'quaternion', 'translation'])}")
        flip = doc.get("flip_x", True)
        if not isinstance(flip, bool):
            problems.add(doc.value_loc("flip_x"), "'flip_x' must be true or false")
        t = doc.get("translation", [0, 0, 0])
        if not (isinstance(t, list) and len(t) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in t)):
            problems.add(doc.value_loc("translation"), "'translation' must be [x, y, z] metres")
            t = [0, 0, 0]
        R = np.eye(3)
        if "quaternion" in doc and "rotation" in doc:
            problems.add(doc.loc_of("quaternion"), "give 'rotation' or 'quaternion', not both")
        elif "quaternion" in doc:
            q = doc["quaternion"]
            if isinstance(q, list) and len(q) == 4 and all(isinstance(x, (int, float)) for x in q) and np.linalg.norm(q) > 1e-6:
                from scipy.spatial.transform import Rotation

                R = Rotation.from_quat(q).as_matrix()
            else:
                problems.add(doc.value_loc("quaternion"), "'quaternion' must be [x, y, z, w]")
        elif "rotation" in doc:
            r = doc["rotation"]
            ok = isinstance(r, list) and len(r) == 3 and all(isinstance(row, list) and len(row) == 3 for row in r)
            if ok:
                R = np.asarray(r, float)
                ok = np.allclose(R @ R.T, np.eye(3), atol=1e-3) and np.linalg.det(R) > 0
            if not ok:
                problems.add(doc.value_loc("rotation"), "'rotation' must be a 3x3 rotation matrix (orthonormal, det +1)")
        problems.raise_if_any()
        return cls(bool(flip), tuple(map(tuple, R)), tuple(map(float, t)))


def parse_kinect(data: bytes, calibration: KinectCalibration | None = None) -> Packet:
    """Kinect skeleton text: ``name=x:y:z`` tokens (Creepy Tracker), in metres.

    Unknown names (legs, ids) are ignored.  An empty datagram, or the person count ``0`` alone
    (what Creepy Tracker sends when it tracks no one), means "no body in view": a state with no
    joints.
    """
    if len(data) > MAX_PACKET:
        raise PacketError("oversize", f"{len(data)} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise PacketError("malformed", "not UTF-8") from None
    cal = calibration or KinectCalibration()
    if not text.strip() or text.strip() == "0":
        return Packet("state", joints={})
    tokens = _TOKEN.findall(text)
    if not tokens:
        raise PacketError("malformed", "no name=x:y:z tokens")
    joints: dict[str, np.ndarray] = {}
    for i, (name, value) in enumerate(tokens):
        parts = value.split(":")
        last = i == len(tokens) - 1 and text.rstrip().endswith(value)
        if len(parts) != 3 or not all(parts):
            if name in KINECT_NAMES or last:
                raise PacketError("truncated" if last and len(parts) < 3 else "malformed", f"token {name}")
            continue
        if name not in KINECT_NAMES:
            continue
        vals = []
        for p in parts:
            low = p.lower().lstrip("+-")
            if low in ("nan", "inf", "infinity"):
                raise PacketError("nan", f"joint {name}")
            if not _NUM.match(p):
                raise PacketError("malformed", f"joint {name}: {p!r}")
            vals.append(float(p))
        v = np.array(vals)
        if not np.isfinite(v).all():
            raise PacketError("nan", f"joint {name}")
        if (np.abs(v) > MAX_COORD).any():
            raise PacketError("out_of_range", f"joint {name}")
        ours = KINECT_NAMES[name]
        if ours in joints and name == "spineShoulder":
            continue  # prefer the real neck joint when both are sent
        joints[ours] = cal.to_base(v)
    return Packet("state", joints=joints)


# ----------------------------------------------------------------------------- MediaPipe
def parse_mediapipe(data: bytes, mirror_handedness: bool = False) -> Packet:
    """The prototype's hands JSON: ``{"handedness": ["Left", ...], "face_found": bool,
    "face_orientation": [...]}`` where ``handedness`` lists the hands the sender classified as
    pointing.  Optional ``hands: [{"handedness": "Left", "landmarks": [[x, y], ...21]}]`` and
    ``image_size`` carry raw landmarks for our own classifier."""
    d = _decode_json(data)
    if not isinstance(d, dict) or "handedness" not in d:
        raise PacketError("schema", "expected an object with 'handedness'")
    hs = d["handedness"]
    if not isinstance(hs, list) or len(hs) > 4:
        raise PacketError("schema", "'handedness' must be a list of 'Left'/'Right'")
    flip = {"left": "right", "right": "left"}
    sides = {_side(h) for h in hs}
    if mirror_handedness:
        sides = {flip[s] for s in sides}
    size = _image_size(d["image_size"]) if "image_size" in d else (1280, 720)
    ff = d.get("face_found", False)
    if not isinstance(ff, bool):
        raise PacketError("schema", "'face_found' must be true or false")
    fo = d.get("face_orientation", [])
    if not isinstance(fo, list) or len(fo) not in (0, 3):
        raise PacketError("schema", "'face_orientation' must be [] or 3 numbers")
    for x in fo:
        _number(x, "face_orientation", -2.0, 2.0)
    landmarks = {}
    hands = d.get("hands", [])
    if not isinstance(hands, list) or len(hands) > 4:
        raise PacketError("schema", "'hands' must be a list")
    for h in hands:
        if not isinstance(h, dict):
            raise PacketError("schema", "each of 'hands' must be an object")
        s = _side(h.get("handedness"))
        s = flip[s] if mirror_handedness else s
        landmarks[s] = _landmarks(h.get("landmarks"), size, f"{s} hand landmarks")
    pointing = {s: (1.0 if s in sides else 0.0) for s in ("left", "right")}
    return Packet("hands", landmarks=landmarks, pointing=pointing, image_size=size)


# ----------------------------------------------------------------------------- speech labels
SHOT_TYPES = {"close-up": "tight", "closeup": "tight", "tight": "tight", "overhead": "high", "high": "high",
              "normal": "normal", "none": "none"}


def parse_speech(data: bytes) -> Packet:
    """The prototype's speech label: ``{"shotType": "close-up"|"overhead"|"normal"}``
    (optional ``text``, the transcript it came from)."""
    d = _decode_json(data)
    if not isinstance(d, dict) or "shotType" not in d:
        raise PacketError("schema", "expected an object with 'shotType'")
    st = d["shotType"]
    if not isinstance(st, str) or st.strip().lower() not in SHOT_TYPES:
        raise PacketError("schema", f"unknown shotType {st!r}")
    text = d.get("text", "")
    if not isinstance(text, str) or len(text) > MAX_TEXT:
        raise PacketError("schema", "'text' must be a string")
    return Packet("utterance", utterances=[(text, None, None, SHOT_TYPES[st.strip().lower()])])


PARSERS = {"json": parse_json, "kinect": parse_kinect, "mediapipe": parse_mediapipe, "speech": parse_speech}
