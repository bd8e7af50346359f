"""Hand detectors: which hand is where, their spread, a raised hand, a hand hidden behind the body.

Every detector keeps the two sides apart: a missing left wrist leaves the left side without a
wrist, it never borrows the right one.  A lost joint keeps its last position for a short hold
(``hands.hold_missing_s``) and then disappears::

    hands = HandTracker(hold_s=0.5)
    hands.update(state)
    hands.tip("left")          # last seen left hand tip, or None once it is lost for > 0.5 s

    spread = HandSpread(window_s=5, lo=0.10, hi=0.25, default=0.15)
    spread.update(t, hands.tip("left"), hands.tip("right"))   # -> metres

    est = HandEstimate(Webcam.default())      # skeleton tip + the gesture webcam's landmarks
    est.update(state)
    est.tip("left")            # fused, Kalman-filtered left hand tip, or None
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .filters import Debounce, FrameHysteresis, MinOn, PointKalman
from .state import SIDES, InstructorState


def finite_joint(state: InstructorState, name: str) -> np.ndarray | None:
    """The joint if present and a finite 3-vector, else None."""
    v = state.joints.get(name)
    if v is None:
        return None
    v = np.asarray(v, float)
    if v.shape != (3,) or not np.isfinite(v).all():
        return None
    return v


class HandTracker:
    """Per-side last-known wrist and hand tip, held briefly when a joint drops out."""

    def __init__(self, hold_s: float):
        self.hold_s = hold_s
        self.t = 0.0
        self._last: dict[str, tuple[float, np.ndarray]] = {}

    def update(self, state: InstructorState) -> None:
        self.t = state.t
        for side in SIDES:
            for part in ("wrist", "hand_tip"):
                v = finite_joint(state, f"{part}_{side}")
                if v is not None:
                    self._last[f"{part}_{side}"] = (state.t, v)

    def _get(self, key: str, hold: bool = True, hold_s: float | None = None) -> np.ndarray | None:
        rec = self._last.get(key)
        if rec is None:
            return None
        t, v = rec
        if self.t - t > ((self.hold_s if hold_s is None else hold_s) if hold else 1e-9):
            return None
        return v

    def tip(self, side: str, hold_s: float | None = None) -> np.ndarray | None:
        """The hand tip, held ``hold_s`` (default: the tracker's) after it was last seen."""
        return self._get(f"hand_tip_{side}", hold_s=hold_s)

    def wrist(self, side: str) -> np.ndarray | None:
        return self._get(f"wrist_{side}")

    def seen_now(self, side: str) -> bool:
        """Tip or wrist reported in the latest frame."""
        return self._get(f"hand_tip_{side}", hold=False) is not None or self._get(f"wrist_{side}", hold=False) is not None

    def last_seen(self, side: str) -> tuple[float, np.ndarray] | None:
        """(time, position) of the latest tip (or wrist) ever seen."""
        recs = [self._last[k] for k in (f"hand_tip_{side}", f"wrist_{side}") if k in self._last]
        return max(recs, key=lambda r: r[0]) if recs else None


#: landmark indices of the four fingertips (MediaPipe order); the skeleton's hand tip is one of them
_FINGERTIPS = (8, 12, 16, 20)


class HandEstimate:
    """Each hand tip from the skeleton *and* the gesture webcam's hand landmarks, filtered.

    The skeleton places a hand tip in 3-D with about ``joint_sigma`` of noise on every axis.  The
    webcam's 21 landmarks per hand are far finer across its line of sight (``landmark_px`` of
    pixel noise is ``landmark_px * depth / focal`` metres) but say nothing about depth.  So the
    tip is measured on the ray through the fingertip landmark nearest the skeleton's tip, at the
    skeleton's depth along it: precise across the ray, the skeleton's noise along it.  A ray
    farther than ``gate`` from the skeleton's tip (another hand, a missed finger, a camera
    that is not where ``camera`` says) is not used, and the skeleton alone is measured.  A
    :class:`~stargazer.cues.filters.PointKalman` (constant velocity, ``accel``) then weighs each
    measurement by its own noise; ``accel = 0`` turns the filter off.  ``lead`` (s) carries the
    filter's velocity that far ahead (the sensing latency: a frame is stamped on arrival).

    ``camera`` is a pinhole with ``position``, ``rotation`` (camera-to-world, OpenCV axes) and
    ``hfov_deg`` (:class:`stargazer.sim.hand.Webcam`); the focal length comes from each frame's
    ``image_size``.  ``camera=None``: the skeleton alone (filtered)::

        est = HandEstimate(Webcam.default(), joint_sigma=0.006, landmark_px=1.2)
        est.update(state)
        est.tip("right"), est.fused["right"]     # the estimate; whether this frame used the webcam
    """

    def __init__(self, camera=None, joint_sigma: float = 0.006, landmark_px: float = 1.2, gate: float = 0.03,
                 accel: float = 3.0, lead: float = 0.0):
        self.camera = camera
        self.joint_sigma, self.landmark_px, self.gate, self.accel = joint_sigma, landmark_px, gate, accel
        self.lead = lead
        self.filters = {s: PointKalman(max(accel, 1e-9)) for s in SIDES}
        self._tip: dict[str, np.ndarray | None] = {s: None for s in SIDES}
        #: side -> True when the latest frame's tip was measured on a landmark ray
        self.fused = {s: False for s in SIDES}

    def update(self, state: InstructorState) -> None:
        for side in SIDES:
            self.fused[side] = False
            tip = finite_joint(state, f"hand_tip_{side}")
            if tip is None:
                continue
            z, axis, across = tip, None, None
            ray = self._ray(state, side, tip)
            if ray is not None:
                z, axis, across = ray
                self.fused[side] = True
            if self.accel <= 0:
                self._tip[side] = z
                continue
            k = self.filters[side]
            self._tip[side] = k.update(state.t, z, self.joint_sigma, axis, across) + self.lead * k.velocity

    def tip(self, side: str) -> np.ndarray | None:
        """The latest estimate of that hand's tip (held through frames without one)."""
        v = self._tip[side]
        return None if v is None else v.copy()

    def _ray(self, state: InstructorState, side: str, tip: np.ndarray):
        cam = self.camera
        lm = state.landmarks.get(side)
        if cam is None or lm is None:
            return None
        lm = np.asarray(lm, float)
        if lm.shape != (21, 2) or not np.isfinite(lm[list(_FINGERTIPS)]).all():
            return None
        w, h = state.image_size
        f = w / 2.0 / np.tan(np.radians(cam.hfov_deg) / 2.0)
        c = np.asarray(cam.position, float)
        rays = np.column_stack([(lm[list(_FINGERTIPS), 0] - w / 2.0) / f, (lm[list(_FINGERTIPS), 1] - h / 2.0) / f,
                                np.ones(len(_FINGERTIPS))]) @ np.asarray(cam.rotation, float).T
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        depth = rays @ (tip - c)
        feet = c + rays * depth[:, None]
        miss = np.linalg.norm(feet - tip, axis=1)
        k = int(np.argmin(miss))
        if miss[k] > self.gate or depth[k] <= 0:
            return None
        return feet[k], rays[k], self.landmark_px * float(depth[k]) / f


class HandSpread:
    """Mean distance of the hand samples of the last ``window_s`` to their centroid, clipped.

    Returns ``default`` until ``window_s`` of data has been seen (the prototype's "5 s sphere").
    """

    def __init__(self, window_s: float, lo: float, hi: float, default: float):
        self.window_s, self.lo, self.hi, self.default = window_s, lo, hi, default
        self._samples: deque[tuple[float, np.ndarray]] = deque()
        self._first: float | None = None
        self.value = default

    def update(self, t: float, left: np.ndarray | None, right: np.ndarray | None) -> float:
        for p in (left, right):
            if p is not None:
                self._samples.append((t, p))
                if self._first is None:
                    self._first = t
        while self._samples and self._samples[0][0] < t - self.window_s:
            self._samples.popleft()
        if self._first is None or t - self._first < self.window_s - 1e-9 or len(self._samples) < 2:
            self.value = self.default
            return self.value
        P = np.array([p for _, p in self._samples])
        c = P.mean(axis=0)
        self.value = float(np.clip(np.linalg.norm(P - c, axis=1).mean(), self.lo, self.hi))
        return self.value


class RaiseHand:
    """A hand tip above its own shoulder (hold-free: the tree applies the 1 s hold).

    The shoulder reference falls back to the neck (minus 5 cm), then the other shoulder's
    height; the hand falls back from the tip to the wrist.  No reference: no evidence.
    """

    def __init__(self, margin: float, release_margin: float, min_frames: int):
        self.margin, self.release_margin = margin, release_margin
        self.filters = {s: FrameHysteresis(min_frames, min_frames) for s in SIDES}

    def update(self, state: InstructorState, hands: HandTracker) -> dict[str, bool]:
        out = {}
        for side in SIDES:
            other = "right" if side == "left" else "left"
            ref = finite_joint(state, f"shoulder_{side}")
            if ref is None:
                neck = finite_joint(state, "neck")
                ref = None if neck is None else neck - np.array([0, 0, 0.05])
            if ref is None:
                ref = finite_joint(state, f"shoulder_{other}")
            hand = finite_joint(state, f"hand_tip_{side}")
            if hand is None:
                hand = finite_joint(state, f"wrist_{side}")
            f = self.filters[side]
            if ref is None or hand is None:
                out[side] = f.update(None)
                continue
            h = hand[2] - ref[2]
            out[side] = f.update(h > (self.release_margin if f.state else self.margin))
        return out


class HiddenHand:
    """A hand behind the chest plane, or gone while the torso is tracked after last being seen
    near that plane: the reset cue.  Debounced, then held on for at least ``min_on_s``."""

    def __init__(self, behind: float, missing_s: float, near_plane: float, debounce_s: float, min_on_s: float):
        self.behind, self.missing_s, self.near_plane = behind, missing_s, near_plane
        self.debounce = {s: Debounce(debounce_s, 0.1) for s in SIDES}
        self.pulse = {s: MinOn(min_on_s) for s in SIDES}
        self._missing_since: dict[str, float | None] = {s: None for s in SIDES}

    def update(self, state: InstructorState, hands: HandTracker, chest_forward: np.ndarray | None) -> dict[str, bool]:
        t = state.t
        out = {}
        anchor = finite_joint(state, "spine_mid")
        if anchor is None:
            sl, sr = finite_joint(state, "shoulder_left"), finite_joint(state, "shoulder_right")
            anchor = None if sl is None or sr is None else 0.5 * (sl + sr) - np.array([0, 0, 0.2])
        for side in SIDES:
            cond = False
            if chest_forward is not None and anchor is not None:
                f3 = np.array([chest_forward[0], chest_forward[1], 0.0])
                p = finite_joint(state, f"hand_tip_{side}")
                if p is None:
                    p = finite_joint(state, f"wrist_{side}")
                if p is not None:
                    self._missing_since[side] = None
                    cond = float(np.dot(p - anchor, -f3)) > self.behind
                else:
                    if self._missing_since[side] is None:
                        self._missing_since[side] = t
                    last = hands.last_seen(side)
                    if last is not None and t - self._missing_since[side] >= self.missing_s:
                        _, q = last
                        behind_last = float(np.dot(q - anchor, -f3))
                        shoulder = finite_joint(state, f"shoulder_{side}")
                        low = shoulder is None or q[2] < shoulder[2]
                        cond = low and (abs(behind_last) < self.near_plane or behind_last > 0)
            d = self.debounce[side].update(t, cond)
            out[side] = self.pulse[side].update(t, d)
        return out
