"""Where the subject lands in the image, and how far that is from where the shot wants it.

::

    err = framing_error(kin.camera_pose(q), request)    # fraction of the frame width
    u, v = project(kin.camera_pose(q), request.subject, request.fov)
    off = framing_offset(kin.camera_pose(q), request)   # metres at the subject, and that over
    off.metres, off.shot_width                          # the width the shot asks for

``framing_error`` is a fraction of the width *at the subject's depth*, so a camera that stands
farther back than the shot asks shows the same offset as a smaller error.  ``framing_offset``
puts planners on an equal footing: the subject's distance from the ray it should lie on
(through ``image_target``), measured in the plane at the subject's depth, in metres, and that
distance as a fraction of the width the shot asks for (the frame's width at
``request.desired_distance()``).

The camera frame has OpenCV axes (z forward, x right, y down).  ``(u, v)`` are in [0, 1]
from the top-left corner; ``v`` is a fraction of the frame *height*, so distances are
converted to fractions of the width with the aspect ratio (``request.aspect``).
A subject behind the camera counts as :data:`BEHIND` (a full frame width).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

#: framing error reported when the subject is behind the camera
BEHIND = 1.0


def desired_direction(image_target, fov: float, aspect: float) -> np.ndarray:
    """Unit vector in the camera frame along which a subject appears at ``image_target``."""
    u, v = float(image_target[0]), float(image_target[1])
    t = math.tan(fov / 2.0)
    d = np.array([(u - 0.5) * 2.0 * t, (v - 0.5) * 2.0 * t / aspect, 1.0])
    return d / np.linalg.norm(d)


def project(camera_T: np.ndarray, point: np.ndarray, fov: float, aspect: float = 16 / 9):
    """Image coordinates (u, v) of ``point``, or None when it is behind the camera."""
    T = np.asarray(camera_T, float)
    pc = T[:3, :3].T @ (np.asarray(point, float) - T[:3, 3])
    if pc[2] <= 1e-9:
        return None
    t = math.tan(fov / 2.0)
    u = 0.5 + pc[0] / pc[2] / (2.0 * t)
    v = 0.5 + pc[1] / pc[2] * aspect / (2.0 * t)
    return float(u), float(v)


def framing_error(camera_T: np.ndarray, request, subject: np.ndarray | None = None) -> float:
    """Image-plane distance of the subject from ``request.image_target``, as a fraction of the width.

    ``subject`` overrides ``request.subject`` (e.g. the true position at frame time).
    Capped at :data:`BEHIND`.
    """
    aspect = float(getattr(request, "aspect", 16 / 9))
    uv = project(camera_T, request.subject if subject is None else subject, request.fov, aspect)
    if uv is None:
        return BEHIND
    du = uv[0] - request.image_target[0]
    dv = (uv[1] - request.image_target[1]) / aspect
    return float(min(math.hypot(du, dv), BEHIND))


class FramingOffset(NamedTuple):
    """Where the subject is off its ray, independent of how far the camera stands."""

    #: the subject's distance (m) from the ray through ``image_target``, at the subject's depth
    metres: float
    #: ``metres`` over the frame's width at the shot's own distance (``desired_distance()``),
    #: capped at :data:`BEHIND`
    shot_width: float


def framing_offset(camera_T: np.ndarray, request, subject: np.ndarray | None = None) -> FramingOffset:
    """The framing error as a distance at the subject, and as a fraction of the width the shot asks.

    ``framing_error = metres / (2 tan(fov / 2) depth)``; ``shot_width = metres / (2 tan(fov / 2)
    D)`` with ``D = request.desired_distance()``.  A subject behind the camera counts its whole
    distance from the lens, and :data:`BEHIND` of the shot's width.
    """
    aspect = float(getattr(request, "aspect", 16 / 9))
    T = np.asarray(camera_T, float)
    p = np.asarray(request.subject if subject is None else subject, float)
    pc = T[:3, :3].T @ (p - T[:3, 3])
    t = math.tan(float(request.fov) / 2.0)
    width = 2.0 * t * max(float(request.desired_distance()), 1e-9)
    if pc[2] <= 1e-9:
        return FramingOffset(float(np.linalg.norm(pc)), BEHIND)
    d = desired_direction(request.image_target, request.fov, aspect)
    on_ray = d * (pc[2] / d[2])
    metres = float(math.hypot(pc[0] - on_ray[0], pc[1] - on_ray[1]))
    return FramingOffset(metres, float(min(metres / width, BEHIND)))
