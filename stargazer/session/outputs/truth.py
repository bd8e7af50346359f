"""Where a request's subject really is, for a simulated take: framing scored as the viewer sees it.

The planner frames the *sensed* subject (noisy, about 50 ms late).  With a simulated instructor
the session also knows the truth, so it scores the camera against the true subject too::

    p = true_subject(request, cues, source.truth(t))   # None when it cannot be told
    framing_error(camera_T, request, subject=p)

The subject is ``cue point + shot offset``; its cue point is built from anchor points (both
fingertips for ``hands_mid``, the head for ``eyes`` ...).  The true subject is the request's
subject moved by the anchors' sensing error: ``subject + mean(true anchors) - mean(sensed
anchors)``; for ``hands_mid`` the mean is weighted as the cue weighs its tips (``hands_mid_weights``:
a hand that has left the work counts less, or not at all, :mod:`stargazer.cues.working_hands`).  Props and fixed points are where they are; other points are not scored.

``pointing_focus`` is scored against what the finger truly points at: the truth's
``targets[side]`` (what a simulated instructor's held ``point``/``sweep`` ray meets, for the whole
gesture: reaching in and pulling back too; ``SimulatedInstructor.pointed_at``), else the ray of the true wrist -> tip meeting the scene's props
or the table (``scene``, the scenario's; default the bare table), whatever the detector's
``pointing.focus`` mode.  So the paper's point in the air scores as far
from the pointed-at thing as it is.  ``pointing_aim`` (the truck's subject, the paper's point
beyond the fingertip) is scored against the sweep's trace where the truth has it
(``targets["trace_<side>"]``: the truck follows the hand "along a trajectory", paper 4.3.4,
while the object shot frames what the ray meets), else ``targets[side]``, else as a point on
the fingertip::

    true_subject(request, cues, truth, scene=scenario.scene)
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
    if name in ("pointing_tip", "pointing_focus", "pointing_aim"):
        side = cues.value("pointing_side")
        return [f"fingertip_{side}"] if side in ("left", "right") else []
    return []


def _weights(name: str, names: list[str], cues) -> list[float] | None:
    """The anchors' weights for ``hands_mid`` (the cue value ``hands_mid_weights``, left then right;
    :class:`~stargazer.cues.working_hands.WorkingHands`), None for an equal mean."""
    w = cues.value("hands_mid_weights") if name == "hands_mid" else None
    if w is None or len(w) != 2:
        return None
    by = {"fingertip_left": float(w[0]), "fingertip_right": float(w[1])}
    out = [by.get(n, 0.0) for n in names]
    return out if sum(out) > 0 else None


def true_subject(request, cues, truth, scene=None) -> np.ndarray | None:
    """The true position of ``request.subject``, or None (no truth, or a point it cannot map)."""
    if request is None or truth is None or cues is None:
        return None
    source = getattr(request, "subject_source", None) or ""
    subject = np.asarray(request.subject, float)
    if source.startswith("prop:") or source == "fixed":
        return subject
    if not source.startswith("point:"):
        return None
    name = source[len("point:"):]
    if name == "pointing_focus":
        return _true_focus(request, cues, truth, scene)
    if name == "pointing_aim":  # the truck: the sweep's trace, where it is known
        aimed = _true_target(request, cues, truth, name, trace=True)
        if aimed is not None:
            return aimed
    names = _anchors(name, cues)
    weights = _weights(name, names, cues)
    if weights is not None:  # hands_mid weighs the hands at work: so does its sensing error
        names = [n for n, w in zip(names, weights) if w > 0]
        weights = [w for w in weights if w > 0]
    sensed = [cues.point(n) for n in names]
    real = [truth.joints.get(_JOINT[n]) for n in names]
    if not names or any(p is None for p in sensed) or any(p is None for p in real):
        return None
    error = np.asarray(real, float) - np.asarray(sensed, float)
    out = subject + np.average(error, axis=0, weights=weights)
    return out if np.all(np.isfinite(out)) else None


def _true_focus(request, cues, truth, scene) -> np.ndarray | None:
    from ...cues.detect_pointing import ray_focus
    from ...robot.scene import EMPTY_SCENE

    side = cues.value("pointing_side")
    if side not in ("left", "right"):
        return None
    aimed = _true_target(request, cues, truth, "pointing_focus")
    if aimed is not None:  # a simulated instructor knows what it points at
        return aimed
    tip, wrist = truth.joints.get(f"hand_tip_{side}"), truth.joints.get(f"wrist_{side}")
    if tip is None or wrist is None:
        return None
    point, _ = ray_focus(tip, wrist, EMPTY_SCENE if scene is None else scene)
    return None if point is None else _offset(point, request, cues, "pointing_focus")


def _true_target(request, cues, truth, name: str, trace: bool = False) -> np.ndarray | None:
    """What the pointing hand truly points at (``truth.targets[side]``, a simulated instructor's
    ``point``/``sweep`` target), plus the shot's offset from the cue point ``name``; None when
    the truth does not say.  ``trace``: a sweep's trace (``targets["trace_<side>"]``, the
    paper's point moving along the scenario's ``from`` -> ``to``) where there is one."""
    side = cues.value("pointing_side")
    targets = getattr(truth, "targets", None) or {}
    target = None
    if side in ("left", "right"):
        target = targets.get(f"trace_{side}") if trace else None
        target = targets.get(side) if target is None else target
    return None if target is None else _offset(np.asarray(target, float), request, cues, name)


def _offset(point, request, cues, name: str) -> np.ndarray | None:
    """``point`` moved by the request's offset from the cue point ``name`` (None if not finite)."""
    offset = np.asarray(request.subject, float) - np.asarray(cues.point(name), float) \
        if cues.point(name) is not None else np.zeros(3)
    out = point + offset
    return out if np.all(np.isfinite(out)) else None
