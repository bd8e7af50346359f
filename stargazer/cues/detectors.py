"""Instructor frames in, cues out: the detectors the director's trees read.

:class:`CueDetector` runs the small detectors of ``detect_hands``, ``detect_pointing``,
``detect_body`` and ``detect_speech`` on each :class:`~stargazer.cues.state.InstructorState`
and assembles one :class:`~stargazer.cues.cueset.Cues` (vocabulary in ``cueset.py``)::

    det = CueDetector()                        # parameters from detectors.yaml
    det = CueDetector(params="tuned.yaml")     # a user file overrides any subset (located errors)
    det = CueDetector(scene=scenario.scene)    # props the pointing ray can meet (default: the bare table)
    for state in frames:
        cues = det.update(state)               # optional: camera_position=[x, y, z] for facing_camera
        cues.flag("point_right"), cues.point("pointing_focus"), cues.value("hands_spread")

Frames must come in time order; a frame older than the previous one, or with a non-finite
time, is ignored (counted in ``det.ignored``) and the previous cues are returned.  Joints
that are missing or not finite are treated as missing; the sides never mix.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from .cueset import Cues
from .detect_body import Facing, Torso
from .detect_hands import HandEstimate, HandSpread, HandTracker, HiddenHand, RaiseHand, finite_joint
from .detect_pointing import Pointing, PointingFocus, Sweep
from .detect_speech import SpeechIntents
from .params import DetectorParams
from .state import SIDES, InstructorState
from .sweep_aim import SweepAim
from .working_hands import WorkingHands


class CueDetector:
    def __init__(self, params: str | Path | Mapping | DetectorParams | None = None, *,
                 pointing_classifier=None, intent_classifier=None, scene=None):
        p = params if isinstance(params, DetectorParams) else DetectorParams.load(params)
        self.params = p
        if scene is None:
            from ..robot.scene import EMPTY_SCENE

            scene = EMPTY_SCENE
        #: what the pointing ray can meet (:class:`stargazer.robot.scene.Scene`)
        self.scene = scene
        self.focus = PointingFocus(scene, p.pointing.focus, p.pointing.focus_distance, p.pointing.ray_range,
                                   p.pointing.ray_margin, p.pointing.focus_hold_s,
                                   still_speed=p.pointing.ray_still_speed)
        self.hands = HandTracker(p.hands.hold_missing_s)
        self.estimate = HandEstimate(_landmark_camera(p) if p.hands.landmarks == "fuse" else None,
                                     p.hands.joint_sigma, p.hands.landmark_px, p.hands.landmark_gate,
                                     p.hands.tip_accel, p.hands.tip_lead_s)
        #: the weight of each hand in ``hands_mid``: a hand that leaves the other counts less (#14)
        self.working = WorkingHands(p.hands.apart, p.hands.apart_fade, p.hands.work_memory_s, p.hands.apart_ahead_s)
        self.spread = HandSpread(p.hands.window_s, p.hands.spread_min, p.hands.spread_max, p.hands.spread_default)
        self.torso = Torso(p.torso.time_constant_s, p.torso.min_shoulder_width)
        self.pointing = Pointing(pointing_classifier, p.pointing.threshold, p.pointing.release_threshold,
                                 p.pointing.on_frames, p.pointing.off_frames, p.pointing.hold_missing_s)
        self.raise_hand = RaiseHand(p.raise_hand.margin, p.raise_hand.release_margin, p.raise_hand.min_frames)
        self.sweep = Sweep(p.sweep.window_s, p.sweep.min_speed, p.sweep.min_straightness,
                           p.sweep.release_speed, p.sweep.release_s, p.sweep.settle_s, p.sweep.max_along,
                           p.sweep.max_vertical, p.sweep.confirm_s, p.sweep.confirm_fraction)
        #: the truck's subject along a sweep: the paper's point fitted as a line (``pointing_aim`` and
        #: ``pointing_aim_velocity`` while a sweep is on, #14)
        self.sweep_aim = SweepAim(p.pointing.focus_distance)
        self._aim_side: str | None = None
        self.hidden = HiddenHand(p.hidden.behind, p.hidden.missing_s, p.hidden.near_plane,
                                 p.hidden.debounce_s, p.hidden.min_on_s)
        self.facing = Facing(p.facing.angle_deg, p.facing.release_deg, p.facing.debounce_s, p.facing.camera,
                             p.facing.hands_margin_deg)
        self.speech = SpeechIntents(intent_classifier, p.speech.hold_s, p.speech.speaking_s)
        self._t: float | None = None
        self._last_body = -math.inf
        self._last_head = -math.inf
        self._last_hands = {s: -math.inf for s in SIDES}
        self._last_person = -math.inf
        self._head: tuple[float, np.ndarray] | None = None
        self._torso_pt: tuple[float, np.ndarray] | None = None
        self.ignored = 0
        self.cues = Cues(t=0.0)

    def update(self, state: InstructorState, camera_position=None) -> Cues:
        t = state.t
        if not isinstance(t, (int, float)) or not math.isfinite(t) or (self._t is not None and t < self._t):
            self.ignored += 1
            return self.cues
        self._t = float(t)
        p = self.params
        self.hands.update(state)
        self.estimate.update(state)
        flags: dict[str, bool] = {}
        points: dict[str, np.ndarray] = {}
        values: dict = {}

        # visibility -----------------------------------------------------------------
        any_joint = any(finite_joint(state, j) is not None for j in state.joints)
        if any_joint:
            self._last_body = t
        head = finite_joint(state, "head")
        if head is not None:
            self._last_head, self._head = t, (t, head)
        for s in SIDES:
            if self.hands.seen_now(s):
                self._last_hands[s] = t
        if head is not None or any(self.hands.seen_now(s) for s in SIDES):
            self._last_person = t
        hold = p.subject.visible_hold_s
        flags["head_visible"] = t - self._last_head <= hold
        flags["hands_visible"] = all(finite_joint(state, f"wrist_{s}") is not None or t - self._last_hands[s] <= hold
                                     for s in SIDES)
        flags["subject_lost"] = t - self._last_body > p.subject.lost_s or t - self._last_person > p.subject.lost_s

        # torso ------------------------------------------------------------------------
        normal = self.torso.update(state)
        if normal is not None:
            values["torso_normal"] = normal.copy()
        spine = finite_joint(state, "spine_mid")
        if spine is not None:
            self._torso_pt = (t, spine)
        if self._torso_pt is not None and t - self._torso_pt[0] <= p.hands.hold_missing_s:
            points["torso"] = self._torso_pt[1]
        if self._head is not None and t - self._head[0] <= p.hands.hold_missing_s:
            h = self._head[1]
            points["head"] = h
            fwd = np.zeros(3) if normal is None else np.array([-normal[0], -normal[1], 0.0])
            points["eyes"] = h + np.array([0.0, 0.0, -0.04]) + 0.08 * fwd

        # hands ------------------------------------------------------------------------
        pointing = self.pointing.update(state)  # (from the webcam's landmarks, not the skeleton)
        tips = {s: self.hands.tip(s) for s in SIDES}
        wrists = {s: self.hands.wrist(s) for s in SIDES}
        # the framed tips are the fused, filtered estimate while the skeleton has the hand (a raw
        # tip otherwise); a pointing hand's tip is held while its point cue stays on, as the focus
        # is: the orbit frames both tips, and a dropout longer than hands.hold_missing_s must not end it
        est = {s: self.estimate.tip(s) if tips[s] is not None else None for s in SIDES}
        shown = {s: est[s] if est[s] is not None else
                 (self.hands.tip(s, p.pointing.focus_hold_s) if pointing[s] else None) for s in SIDES}
        for s in SIDES:
            if shown[s] is not None:
                points[f"fingertip_{s}"] = shown[s]
        if shown["left"] is not None and shown["right"] is not None:
            points["fingertip_mid"] = 0.5 * (shown["left"] + shown["right"])
        weights = self.working.update(t, shown["left"], shown["right"])
        if self.working.mid is not None:  # the hands at work (a hand that leaves the other counts less)
            points["hands_mid"] = self.working.mid.copy()
            values["hands_mid_weights"] = weights
        values["hands_spread"] = self.spread.update(t, tips["left"], tips["right"])

        raised = self.raise_hand.update(state, self.hands)
        for s in SIDES:
            flags[f"raise_hand_{s}"] = raised[s]
        flags["raise_hand"] = raised["left"] or raised["right"]

        chest = None if normal is None else -normal
        hidden = self.hidden.update(state, self.hands, chest)
        flags["hand_hidden"] = hidden["left"] or hidden["right"]

        # pointing ---------------------------------------------------------------------
        for s in SIDES:
            flags[f"point_{s}"] = pointing[s]
            c = self.pointing.confidence[s]
            values[f"pointing_confidence_{s}"] = 0.0 if c is None else c
        flags["point"] = pointing["left"] or pointing["right"]
        flags["two_hand_point"] = pointing["left"] and pointing["right"]
        # the second hand of a two-hand point switches on a few frames after the first: a single-hand
        # point whose other hand the classifier already calls pointing is that, not an object cue
        firm = {s: (self.pointing.confidence[s] or 0.0) >= p.pointing.threshold for s in SIDES}
        flags["two_hand_forming"] = flags["point"] and all(pointing[s] or firm[s] for s in SIDES)
        active = [s for s in SIDES if pointing[s]]
        side = max(active, key=lambda s: self.pointing.started[s]) if active else None
        focus = self.focus.update(t, side, None if side is None else tips[side],
                                  None if side is None else wrists[side])
        if side is not None:
            values["pointing_side"] = side
            if tips[side] is not None:
                points["pointing_tip"] = tips[side]
            if self.focus.aim is not None:
                points["pointing_aim"] = self.focus.aim.copy()
            if focus is not None:
                points["pointing_focus"] = focus.copy()
                if self.focus.prop is not None:
                    values["pointing_prop"] = self.focus.prop
        # a sweep starts only on frames the classifier itself calls pointing (not on the filter's
        # hold while a hand relaxes out of the pose and pulls back)
        sweeping = {s: self.sweep.update(t, s, pointing[s], tips[s], wrists[s], can_start=firm[s]) for s in SIDES}
        flags["sweep"] = sweeping["left"] or sweeping["right"]
        sweep_side = next((s for s in active if sweeping[s]), active[0] if active else None)
        if sweep_side is not None:
            values["sweep_speed"] = self.sweep.speed[sweep_side]
            d = self.sweep.direction[sweep_side]
            if d is not None:
                values["sweep_direction"] = d.copy()
        else:
            values["sweep_speed"] = 0.0
        # along a sweep the truck frames the paper's point fitted as a line at constant speed, with
        # its velocity (this frame's tip and wrist: a tracker's held wrist would turn the finger)
        if side != self._aim_side:
            self.sweep_aim.reset()
            self._aim_side = side
        if side is not None:
            aim, velocity = self.sweep_aim.update(t, finite_joint(state, f"hand_tip_{side}"),
                                                  finite_joint(state, f"wrist_{side}"), sweeping[side],
                                                  self.focus.aim, self.focus.withdrawing)
            if velocity is not None:
                points["pointing_aim"] = aim.copy()
                values["pointing_aim_velocity"] = velocity.copy()

        # face and speech -----------------------------------------------------------------
        flags["facing_camera"] = self.facing.update(state, camera_position, points.get("hands_mid"))
        flags.update(self.speech.update(state))

        self.cues = Cues(t=float(t), flags=flags, points=points, values=values)
        return self.cues


def _landmark_camera(p: DetectorParams):
    """The gesture webcam of ``landmark_camera`` as a pinhole (its image size comes with each frame)."""
    from ..sim.hand import Webcam

    c = p.landmark_camera
    return Webcam(position=tuple(c.position), look_at=tuple(c.look_at), down_hint=tuple(c.down),
                  hfov_deg=float(c.hfov_deg))
