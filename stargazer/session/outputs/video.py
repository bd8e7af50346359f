"""Record the robot camera's view to an MP4 file, through OpenCV.

::

    rec = VideoRecorder("out/video.mp4", fps=30, size=(640, 360))
    for t, frame in frames:            # HxWx3 uint8, RGB
        rec.write(frame, t)
    rec.close()                        # rec.frames == number written, rec.times == their t

    # the camera-monitor version, with the shot icon and pointing indicators drawn on it
    over = VideoRecorder("out/video_overlay.mp4", fps=30, size=(640, 360))
    over.write(draw_overlay(frame, {"kind": "action", "framing": "tight"}), t)

The codec is H.264 (``avc1``) when this OpenCV build can encode it, else MPEG-4 Part 2
(``mp4v``, always available in the opencv-python wheels).  Frames of another size are resized
to ``size``.  One ``write`` is one video frame: the session writes frames at ``fps`` of session
time, and ``/camera/frame`` messages in the log map frame indices to session time.
"""

from __future__ import annotations

import functools
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .overlay import draw_overlay  # noqa: F401  (part of this module's API)

__all__ = ["VideoRecorder", "draw_overlay", "read_frames", "video_info", "best_fourcc"]


@contextmanager
def _quiet_stderr():
    """Silence C-level stderr (FFmpeg prints errors while probing codecs)."""
    try:
        fd = os.dup(2)
    except OSError:  # pragma: no cover
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(fd, 2)
        os.close(fd)


@functools.lru_cache(maxsize=None)
def best_fourcc(prefer: tuple[str, ...] = ("avc1", "mp4v")) -> str:
    """The first fourcc in ``prefer`` that this OpenCV build can write to an .mp4 file."""
    import cv2

    with tempfile.TemporaryDirectory() as d:
        for cc in prefer:
            path = os.path.join(d, f"probe_{cc}.mp4")
            with _quiet_stderr():
                w = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*cc), 10, (32, 32))
                ok = w.isOpened()
                if ok:
                    w.write(np.zeros((32, 32, 3), np.uint8))
                w.release()
            if ok and os.path.getsize(path) > 0:
                return cc
    raise RuntimeError(f"OpenCV cannot write MP4 with any of {prefer}")


class VideoRecorder:
    """Write RGB frames to ``path`` at ``fps`` frames per second, ``size = (width, height)``.

    With ``fill_gaps`` a frame written at time ``t`` (seconds from the first frame at 0) after
    frames were skipped repeats the previous picture for each missing slot first, so frame
    ``k`` always shows time ``k / fps`` (a live take that drops frames keeps true timestamps);
    ``repeated`` counts those fillers.
    """

    def __init__(self, path, fps: float, size: tuple[int, int], fourcc: str | None = None, fill_gaps: bool = False):
        import cv2

        self.path = Path(path)
        self.fps = float(fps)
        if self.fps <= 0:
            raise ValueError(f"VideoRecorder: fps must be positive, got {fps}")
        self.size = (int(size[0]), int(size[1]))
        if min(self.size) <= 0:
            raise ValueError(f"VideoRecorder: size must be (width, height) > 0, got {size}")
        self.fourcc = fourcc or best_fourcc()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with _quiet_stderr():
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*self.fourcc), self.fps, self.size)
        if not self._writer.isOpened():
            raise RuntimeError(f"{self.path}: OpenCV could not open a {self.fourcc} video writer")
        self.frames = 0
        self.times: list[float] = []
        self.closed = False
        self.fill_gaps = fill_gaps
        self.repeated = 0
        self._last = None

    def write(self, frame: np.ndarray, t: float | None = None, bgr: bool = False) -> int:
        """Append one frame (HxWx3 uint8, RGB unless ``bgr``); returns its frame index."""
        import cv2

        if self.closed:
            raise RuntimeError(f"{self.path}: write after close")
        img = np.asarray(frame)
        if img.ndim != 3 or img.shape[2] not in (3, 4):
            raise ValueError(f"VideoRecorder.write: expected an HxWx3 image, got shape {img.shape}")
        if img.dtype != np.uint8:
            if np.issubdtype(img.dtype, np.floating) and img.max(initial=0) <= 1.0:
                img = img * 255.0
            img = np.clip(img, 0, 255).astype(np.uint8)
        img = img[:, :, :3]
        if (img.shape[1], img.shape[0]) != self.size:
            img = cv2.resize(img, self.size, interpolation=cv2.INTER_AREA)
        if not bgr:
            img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
        img = np.ascontiguousarray(img)
        if self.fill_gaps and t is not None:
            fill = self._last if self._last is not None else img  # before the first picture: the first one
            while self.frames < round(float(t) * self.fps):  # skipped slots show the previous picture
                self._writer.write(fill)
                self.times.append(self.frames / self.fps)
                self.frames += 1
                self.repeated += 1
        self._writer.write(img)
        if self.fill_gaps:
            self._last = img
        self.times.append(float(t) if t is not None else self.frames / self.fps)
        self.frames += 1
        return self.frames - 1

    def pad_to(self, t_end: float) -> None:
        """``fill_gaps``: repeat the last picture up to the slots of a take that ended at ``t_end``."""
        if self.fill_gaps and self._last is not None and not self.closed:
            while self.frames < math.ceil(float(t_end) * self.fps - 1e-9):  # the slots k / fps < t_end
                self._writer.write(self._last)
                self.times.append(self.frames / self.fps)
                self.frames += 1
                self.repeated += 1

    def close(self) -> None:
        if not self.closed:
            self._writer.release()
            self.closed = True

    def __enter__(self) -> "VideoRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover
        try:
            self.close()
        except Exception:
            pass


def video_info(path) -> dict:
    """``{"frames", "fps", "width", "height"}`` of a video file (frames counted by decoding)."""
    import cv2

    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise FileNotFoundError(f"{path}: cannot open video")
    fps = cap.get(cv2.CAP_PROP_FPS)
    w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
    h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    n = 0
    while cap.grab():
        n += 1
    cap.release()
    return {"frames": n, "fps": fps, "width": w, "height": h}


def read_frames(path, indices=None):
    """Yield ``(index, frame_rgb)`` for every frame, or only for ``indices`` (sorted, unique).

    Far-apart indices are reached by seeking, near ones by decoding forward.
    """
    import cv2

    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise FileNotFoundError(f"{path}: cannot open video")
    try:
        if indices is None:
            i = 0
            while True:
                ok, img = cap.read()
                if not ok:
                    return
                yield i, cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
                i += 1
        pos = 0
        for want in sorted(set(int(i) for i in indices)):
            if want < 0:
                continue
            if want - pos > 30:
                cap.set(cv2.CAP_PROP_POS_FRAMES, want)
                pos = want
            while pos < want:
                if not cap.grab():
                    return
                pos += 1
            ok, img = cap.read()
            if not ok:
                return
            pos += 1
            yield want, cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    finally:
        cap.release()
