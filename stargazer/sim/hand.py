"""A parametric hand: finger curls -> 21 MediaPipe landmarks, seen by a virtual webcam.

The simulated instructor's hands are rendered the way the gesture webcam would see them, so
the real pointing classifier runs on them unchanged.  A :class:`HandPose` is one curl per
finger (0 = straight, 1 = fully curled) plus a little thumb/finger spread; :func:`hand_points`
places it in the world from the wrist position, the direction the fingers point and the palm
normal; :class:`Webcam` projects the 21 points to pixels::

    from stargazer.sim.hand import POSES, hand_points, Webcam
    pts = hand_points(POSES["point"], "right", wrist=[1.45, 0.1, 0.12],
                      forward=[-1, 0, -0.3], palm=[0, 0, -1])      # (21, 3) metres
    cam = Webcam.default()
    px = cam.project(pts)          # (21, 2) pixels, or None when the hand is out of view
    normalise_landmarks(px)        # the dataset's form: wrist-relative, / max |value|

Landmark order is MediaPipe's: 0 wrist; 1-4 thumb CMC, MCP, IP, tip; 5-8 index MCP, PIP,
DIP, tip; 9-12 middle; 13-16 ring; 17-20 pinky.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

#: finger order used by :class:`HandPose` curls
FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")
#: landmark index of each fingertip
TIPS: dict[str, int] = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "pinky": 20}

# hand-local geometry (metres): u = wrist -> middle knuckle, v = towards the thumb, n = out of the palm
_MCP = {"index": (0.085, 0.026), "middle": (0.090, 0.004), "ring": (0.084, -0.016), "pinky": (0.074, -0.034)}
_PHALANX = {"index": (0.040, 0.024, 0.020), "middle": (0.045, 0.028, 0.021),
            "ring": (0.041, 0.026, 0.020), "pinky": (0.032, 0.019, 0.018)}
_FLEX = np.radians([85.0, 105.0, 70.0])  # MCP, PIP, DIP flexion at curl 1
_THUMB_CMC = np.array([0.028, 0.022, 0.0])
_FLEX.setflags(write=False)
_THUMB_CMC.setflags(write=False)
_THUMB_LEN = (0.036, 0.031, 0.026)


@dataclass(frozen=True)
class HandPose:
    """Curl per finger (0 straight .. 1 fist) and spread (radians between neighbouring fingers)."""

    thumb: float = 0.2
    index: float = 0.2
    middle: float = 0.2
    ring: float = 0.2
    pinky: float = 0.2
    spread: float = 0.12

    def curls(self) -> dict[str, float]:
        return {f: float(np.clip(getattr(self, f), 0.0, 1.0)) for f in FINGERS}

    def blend(self, other: "HandPose", a: float) -> "HandPose":
        """Linear blend: ``a = 0`` is self, ``a = 1`` is ``other``."""
        return HandPose(**{f: (1 - a) * getattr(self, f) + a * getattr(other, f) for f in FINGERS + ("spread",)})

    @property
    def is_pointing(self) -> bool:
        """Ground truth of the dataset's definition: index extended, the other three curled."""
        c = self.curls()
        return c["index"] < 0.25 and min(c["middle"], c["ring"], c["pinky"]) > 0.6


#: named poses the scenarios use
POSES: dict[str, HandPose] = {
    "open": HandPose(0.05, 0.05, 0.05, 0.05, 0.05, spread=0.18),
    "relaxed": HandPose(0.3, 0.3, 0.35, 0.4, 0.45, spread=0.1),
    "grasp": HandPose(0.5, 0.55, 0.6, 0.6, 0.65, spread=0.05),
    "pinch": HandPose(0.55, 0.5, 0.3, 0.3, 0.35, spread=0.08),
    "fist": HandPose(0.8, 0.95, 0.95, 0.95, 0.95, spread=0.02),
    "point": HandPose(0.75, 0.0, 0.92, 0.95, 0.95, spread=0.04),
    "flat": HandPose(0.1, 0.0, 0.0, 0.0, 0.0, spread=0.03),
}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = float(np.sqrt(v @ v))
    return v / n if n > 1e-12 else v


def _cross(a, b) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def hand_local(pose: HandPose) -> np.ndarray:
    """(21, 3) landmark positions in the hand frame (u, v, n), wrist at the origin."""
    c = pose.curls()
    out = np.zeros((21, 3))
    for k, finger in enumerate(("index", "middle", "ring", "pinky")):
        base = 5 + 4 * k
        mu, mv = _MCP[finger]
        p = np.array([mu, mv, 0.0])
        out[base] = p
        # abduction fans the fingers about the middle finger
        yaw = pose.spread * (1.5 - k) * 0.8
        cy, sy = math.cos(yaw), math.sin(yaw)
        theta = np.cumsum(_FLEX * c[finger])
        ct, st = np.cos(theta), np.sin(theta)
        steps = np.column_stack([ct * cy, ct * sy, st]) * np.asarray(_PHALANX[finger])[:, None]
        out[base + 1:base + 4] = p + np.cumsum(steps, axis=0)
    # thumb: swings from out-sideways (curl 0) across the palm (curl 1)
    ct = c["thumb"]
    out[1] = _THUMB_CMC
    d0 = _unit([0.75, 0.65 + pose.spread, 0.0])
    d1 = _unit([0.55, -0.55, 0.62])
    p = _THUMB_CMC.copy()
    for j in range(3):
        a = min(1.0, ct * (0.7 + 0.3 * j))
        d = _unit((1 - a) * d0 + a * d1)
        p = p + _THUMB_LEN[j] * d
        out[2 + j] = p
    return out


def hand_frame(side: str, forward, palm) -> np.ndarray:
    """3x3 rotation whose columns are the hand axes (u, v, n) in the world."""
    u = _unit(forward)
    n = _unit(np.asarray(palm, float) - np.dot(palm, u) * u)
    if np.linalg.norm(n) < 1e-9:  # palm parallel to forward: pick any perpendicular
        n = _unit(_cross(u, [0.0, 1.0, 0.0]) if abs(u[1]) < 0.9 else _cross(u, [1.0, 0.0, 0.0]))
    v = _cross(u, n) if side == "right" else _cross(n, u)
    return np.column_stack([u, v, n])


def hand_points(pose: HandPose, side: str, wrist, forward, palm) -> np.ndarray:
    """(21, 3) world landmark positions for a hand with its wrist at ``wrist``."""
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right', not {side!r}")
    R = hand_frame(side, forward, palm)
    return np.asarray(wrist, float) + hand_local(pose) @ R.T


def aim_hand(pose: HandPose, side: str, tip_target, direction, palm, finger: str = "index"):
    """Wrist position and forward axis so that ``finger``'s wrist -> tip line runs along
    ``direction`` and its tip lands on ``tip_target``, for the hand that :func:`hand_points`
    draws from them with the same ``palm``.  Returns ``(wrist, forward)``.

    The forward axis is turned until the drawn finger lines up (a few iterations): ``hand_points``
    re-derives the palm axis from ``palm`` against the new forward axis, so one rotation of the
    whole frame left the drawn tip 3-4 mm off and its line 1.2 deg off, and the paper's point
    0.12 m beyond the tip 6 mm from the target (#14, the truck's truth)::

        wrist, fwd = aim_hand(POSES["point"], "right", tip, d, palm)
        pts = hand_points(POSES["point"], "right", wrist, fwd, palm)   # pts[8] == tip
    """
    d = _unit(direction)
    tip_local = hand_local(pose)[TIPS[finger]]
    fwd, best = d, (np.inf, d)
    for _ in range(12):
        R = hand_frame(side, fwd, palm)
        tip_dir = _unit(R @ tip_local)
        # small rotation taking the drawn wrist->tip direction onto d
        axis = _cross(tip_dir, d)
        s, cth = float(np.linalg.norm(axis)), float(np.dot(tip_dir, d))
        if cth > 0 and s < best[0]:
            best = (s, fwd)
        if s < 1e-10:
            break
        k = axis / s
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        fwd = _unit((np.eye(3) + s * K + (1 - cth) * K @ K) @ R[:, 0])
    fwd = best[1]  # (a finger along the palm's normal, which no hand does, may not converge)
    R = hand_frame(side, fwd, palm)
    wrist = np.asarray(tip_target, float) - R @ tip_local
    return wrist, fwd


def normalise_landmarks(px) -> np.ndarray:
    """The dataset's normalisation: relative to the wrist, divided by the largest |value|.

    ``pointing.csv`` rows are in this form; the classifier applies it to raw pixels itself.
    """
    px = np.asarray(px, float).reshape(21, 2)
    rel = (px - px[0]).reshape(-1)
    m = np.max(np.abs(rel))
    return rel / m if m > 0 else rel


@dataclass(frozen=True)
class Webcam:
    """A pinhole gesture webcam (OpenCV axes: z forward, x right, y down)."""

    position: tuple[float, float, float] = (1.25, 0.0, 1.25)
    look_at: tuple[float, float, float] = (1.3, 0.0, 0.0)
    #: world direction that appears *down* in the image (towards the instructor)
    down_hint: tuple[float, float, float] = (1.0, 0.0, 0.0)
    hfov_deg: float = 75.0
    size: tuple[int, int] = (1280, 720)

    @classmethod
    def default(cls) -> "Webcam":
        """Above the bench on the robot's side, looking down: the instructor's hands appear
        fingers-up, right hand on the right, as in a mirrored selfie webcam."""
        return cls()

    def with_size(self, w: int, h: int) -> "Webcam":
        return replace(self, size=(w, h))

    @property
    def rotation(self) -> np.ndarray:
        """3x3 camera-to-world rotation (columns: camera x, y, z in the world)."""
        z = _unit(np.subtract(self.look_at, self.position))
        y = _unit(np.asarray(self.down_hint, float) - np.dot(self.down_hint, z) * z)
        x = _cross(y, z)
        return np.column_stack([x, y, z])

    @property
    def focal(self) -> float:
        return self.size[0] / 2 / np.tan(np.radians(self.hfov_deg) / 2)

    def project(self, points, margin: float = 0.0) -> np.ndarray | None:
        """Pixels of world points; ``None`` if any is behind the camera or all are outside
        the image (MediaPipe would not find such a hand)."""
        P = (np.asarray(points, float) - np.asarray(self.position)) @ self.rotation
        if np.any(P[:, 2] < 0.05):
            return None
        f = self.focal
        u = f * P[:, 0] / P[:, 2] + self.size[0] / 2
        v = f * P[:, 1] / P[:, 2] + self.size[1] / 2
        px = np.column_stack([u, v])
        w, h = self.size
        inside = (u >= -margin) & (u < w + margin) & (v >= -margin) & (v < h + margin)
        if not inside.all():
            return None
        return px

    def view_cosine(self, point, normal) -> float:
        """|cos| between a surface normal at ``point`` and the ray to the camera (1 = facing)."""
        ray = _unit(np.subtract(self.position, point))
        return abs(float(np.dot(ray, _unit(normal))))
