"""Where a request's subject really is, for a simulated take: framing scored as the viewer sees it.

The planner frames the *sensed* subject (noisy, about 50 ms late).  With a simulated instructor
the session also knows the truth, so it scores the camera against the true subject too::

    p = true_subject(request, cues, source.truth(t))   # None when it cannot be told
    framing_error(camera_T, request, subject=p)

The subject is ``cue point + shot offset``; its cue point is built from anchor points (both
fingertips for ``hands_mid``, the head for ``eyes`` ...).  The true subject is the request's
subject moved by the anchors' sensing error: ``subject + mean(true anchors) - mean(sensed
anchors)``.  Props and fixed points are where they are; other points are not scored.
"""

from __future__ import annotations

import numpy as np

#: cue point -> the truth joint it is measured from
_JOINT = {"fingertip_left": "hand_tip_left", "fingertip_right": "hand_tip_right", "head": "head",
          "torso": "spine_mid"}


def _anchors(name: str, cues) -> list[str]:
    if name in ("hands_mid", "fingertip_mid"):
        return [p for p in ("fingertip_left", "fingertip_right") if cues.point(p) is not None]
    if name in ("fingertip_left", "fingertip_right", "head", "torso"):
        return [name]
    if name == "eyes":
        return ["head"]
    if name in ("pointing_tip", "pointing_focus"):
        side = cues.value("pointing_side")
        return [f"fingertip_{side}"] if side in ("left", "right") else []
    return []


def true_subject(request, cues, truth) -> np.ndarray | None:
    """The true position of ``request.subject``, or None (no truth, or a point it cannot map)."""
    if request is None or truth is None or cues is None:
        return None
    source = getattr(request, "subject_source", None) or ""
    subject = np.asarray(request.subject, float)
    if source.startswith("prop:") or source == "fixed":
        return subject
    if not source.startswith("point:"):
        return None
    names = _anchors(source[len("point:"):], cues)
    sensed = [cues.point(n) for n in names]
    real = [truth.joints.get(_JOINT[n]) for n in names]
    if not names or any(p is None for p in sensed) or any(p is None for p in real):
        return None
    out = subject + np.mean(np.asarray(real, float), axis=0) - np.mean(np.asarray(sensed, float), axis=0)
    return out if np.all(np.isfinite(out)) else None
