"""Where the subject lands in the image, and how far that is from where the shot wants it.

::

    err = framing_error(kin.camera_pose(q), request)    # fraction of the frame width
    u, v = project(kin.camera_pose(q), request.subject, request.fov)

The camera frame has OpenCV axes (z forward, x right, y down).  ``(u, v)`` are in [0, 1]
from the top-left corner; ``v`` is a fraction of the frame *height*, so distances are
converted to fractions of the width with the aspect ratio (``request.aspect``).
A subject behind the camera counts as :data:`BEHIND` (a full frame width).
"""

from __future__ import annotations

import math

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
