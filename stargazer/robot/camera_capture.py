"""The real camera on the arm: any OpenCV capture source, timestamped frames, eased digital zoom.

::

    from stargazer.robot.camera_capture import CameraCapture

    with CameraCapture("http://phone.local:8080/video", size=(640, 360)) as cam:   # or 0, or "take.mp4"
        cam.set_zoom(2.0)                # eases towards 2x (a centred crop), like the phone's zoom
        frame = cam.read()               # Frame(t, index, image HxWx3 uint8 RGB, zoom) or None at the end
        frame.t                          # seconds on the session clock when it was grabbed

``source`` is a device index (``0`` or ``"0"``), a stream URL or a video file.  Zoom is a crop
of 1x..2x around the image centre, resized back to ``size``; the zoom level follows its target
with a smoothstep ease over ``zoom_time`` seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

ZOOM_MIN, ZOOM_MAX = 1.0, 2.0


@dataclass(frozen=True)
class Frame:
    t: float
    index: int
    image: np.ndarray  # HxWx3 uint8, RGB
    zoom: float


class EasedZoom:
    """A zoom level that moves to its target along a smoothstep in ``duration`` seconds."""

    def __init__(self, value: float = 1.0, duration: float = 0.6):
        self.duration = float(duration)
        self._from = self._to = float(np.clip(value, ZOOM_MIN, ZOOM_MAX))
        self._t0 = 0.0

    def set(self, target: float, t: float) -> None:
        target = float(np.clip(target, ZOOM_MIN, ZOOM_MAX))
        if target != self._to:
            self._from = self.value(t)
            self._to = target
            self._t0 = t

    def value(self, t: float) -> float:
        if self.duration <= 0:
            return self._to
        s = float(np.clip((t - self._t0) / self.duration, 0.0, 1.0))
        s = s * s * (3 - 2 * s)
        return self._from + (self._to - self._from) * s

    @property
    def target(self) -> float:
        return self._to


def digital_zoom(image: np.ndarray, zoom: float, size: tuple[int, int] | None = None) -> np.ndarray:
    """Centre crop by ``zoom`` (1..2) resized to ``size`` (width, height; default: the input size)."""
    import cv2

    h, w = image.shape[:2]
    size = size or (w, h)
    zoom = float(np.clip(zoom, ZOOM_MIN, ZOOM_MAX))
    cw, ch = w / zoom, h / zoom
    x0, y0 = (w - cw) / 2, (h - ch) / 2
    # sub-pixel crop through an affine warp, so the zoom animates without 1-px jumps
    sx, sy = size[0] / cw, size[1] / ch
    M = np.array([[sx, 0, -x0 * sx], [0, sy, -y0 * sy]], np.float64)
    return cv2.warpAffine(image, M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


class CameraCapture:
    """Frames from an OpenCV source, stamped with ``clock()`` (default: seconds since opening)."""

    def __init__(self, source, size: tuple[int, int] | None = (640, 360), zoom_time: float = 0.6,
                 clock: Callable[[], float] | None = None):
        import cv2

        self._cv2 = cv2
        if isinstance(source, str) and source.strip().isdigit():
            source = int(source)
        self.source = source
        self.cap = cv2.VideoCapture(source)
        if not self.cap.isOpened():
            raise OSError(f"cannot open camera source {source!r} (a device index, stream URL or video file)")
        self.size = size
        t_open = time.monotonic()
        self.clock = clock or (lambda: time.monotonic() - t_open)
        self.zoom = EasedZoom(1.0, zoom_time)
        self.index = 0
        self.fps = float(self.cap.get(cv2.CAP_PROP_FPS) or 0.0)

    def set_zoom(self, level: float) -> None:
        """Ease towards ``level`` (clamped to 1..2)."""
        self.zoom.set(level, self.clock())

    def read(self) -> Frame | None:
        """The next frame, or ``None`` when the source has ended (or a grab failed)."""
        ok, bgr = self.cap.read()
        if not ok or bgr is None:
            return None
        t = self.clock()
        rgb = self._cv2.cvtColor(bgr, self._cv2.COLOR_BGR2RGB)
        z = self.zoom.value(t)
        size = self.size or (rgb.shape[1], rgb.shape[0])
        if z > 1.0 + 1e-9 or (rgb.shape[1], rgb.shape[0]) != tuple(size):
            rgb = digital_zoom(rgb, z, tuple(size))
        frame = Frame(t, self.index, rgb, z)
        self.index += 1
        return frame

    def __iter__(self):
        while (f := self.read()) is not None:
            yield f

    def close(self) -> None:
        if self.cap is not None:
            self.cap.release()
            self.cap = None

    def __enter__(self) -> "CameraCapture":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
