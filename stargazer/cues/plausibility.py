"""The plausibility gate: a skeleton frame no human body could produce is a sensor glitch.

A tracker that latches onto a reflection, or swaps in a phantom body, moves the whole skeleton
metres between two frames, or stretches one bone across the room.  Such a frame is dropped
(the UDP source counts it as ``implausible``) instead of swinging the camera after it::

    gate = PlausibilityGate(DetectorParams.load().plausibility)
    gate.check(0.000, joints)                  # None: plausible, remembered as the last good frame
    gate.check(0.033, joints_moved_3m)         # "body moved 3.00 m in 0.033 s": dropped
    gate.check(0.040, {"elbow_left": ..., "wrist_left": ...})  # "bone elbow_left-wrist_left 2.10 m"

Two tests, on the joints a frame has (a missing joint is never a failure):

* **body speed**: the *median* displacement of the joints both frames share, since the last
  accepted frame, must stay within ``max_body_speed * dt + jump_slack`` (a fast hand moves
  one joint, not the median);
* **bone lengths**: no bone between adjacent joints (:data:`BONES`) longer than ``max_bone``.

After ``reacquire_s`` without a plausible frame the speed test is skipped once: the body really
is somewhere else now (the tracker re-acquired it), and a frame with plausible bones is accepted
as its new place.  Parameters: the ``plausibility`` section of ``stargazer/cues/detectors.yaml``.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

#: adjacent joints of :data:`~stargazer.cues.state.JOINTS`
BONES: tuple[tuple[str, str], ...] = (
    ("head", "neck"), ("neck", "spine_mid"), ("spine_mid", "spine_base"),
    ("neck", "shoulder_left"), ("neck", "shoulder_right"),
    ("shoulder_left", "elbow_left"), ("shoulder_right", "elbow_right"),
    ("elbow_left", "wrist_left"), ("elbow_right", "wrist_right"),
    ("wrist_left", "hand_tip_left"), ("wrist_right", "hand_tip_right"),
)


class PlausibilityGate:
    """Input: ``check(t, joints)`` per skeleton frame; output: None (accepted) or why not."""

    def __init__(self, params: Any = None):
        if params is None:
            from .params import DetectorParams

            params = DetectorParams.load().plausibility
        self.max_body_speed = float(params.max_body_speed)
        self.jump_slack = float(params.jump_slack)
        self.max_bone = float(params.max_bone)
        self.reacquire_s = float(params.reacquire_s)
        self._last: tuple[float, Mapping[str, np.ndarray]] | None = None

    def check(self, t: float, joints: Mapping[str, np.ndarray]) -> str | None:
        """None if ``joints`` (seen at ``t``) is a plausible next frame (then it becomes the
        reference), else a one-line reason; a frame without joints always passes."""
        if not joints:
            return None
        for a, b in BONES:
            pa, pb = joints.get(a), joints.get(b)
            if pa is not None and pb is not None:
                n = float(np.linalg.norm(np.asarray(pa) - np.asarray(pb)))
                if n > self.max_bone:
                    return f"bone {a}-{b} {n:.2f} m (at most {self.max_bone:g} m)"
        if self._last is not None:
            t0, prev = self._last
            dt = max(0.0, t - t0)
            common = [k for k in joints if k in prev]
            if common and dt < self.reacquire_s:
                d = float(np.median([np.linalg.norm(np.asarray(joints[k]) - prev[k]) for k in common]))
                if d > self.max_body_speed * dt + self.jump_slack:
                    return f"body moved {d:.2f} m in {dt:.3f} s"
        self._last = (t, {k: np.asarray(v, float) for k, v in joints.items()})
        return None

    def reset(self) -> None:
        """Forget the last frame (a new sender, or a new take)."""
        self._last = None
