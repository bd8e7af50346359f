"""Colour + depth aligned to colour, from an Intel RealSense or a ``pyrealsense2`` software device.

``pyrealsense2`` needs the Debian package ``libusb-1.0-0``.  :class:`RealSenseFrames` reads
framesets from a started pipeline (a real camera) or from any object with
``wait_for_frames(timeout_ms)`` (an ``rs.syncer`` fed by a software device), and aligns depth
to colour with ``rs.align``::

    frames = RealSenseFrames.open(size=(640, 480), fps=30)    # the first camera found
    rgb, depth_m, t = frames.read()                           # depth in metres, 0 = hole
    cam = frames.camera_model(T_base_camera)                  # the colour stream's intrinsics

    sim = SoftwareRealSense(K, (640, 480))                    # tests: no camera needed
    sim.push(rgb, depth_mm, t=0.0); sim.push(rgb, depth_mm, t=1 / 30)   # the first comes unpaired
    rgb, depth_m, t = sim.frames.read()
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..errors import UserError
from .camera_model import CameraModel


def _rs():
    try:
        import pyrealsense2 as rs
    except ImportError as err:
        hint = " (install the Debian package libusb-1.0-0)" if "libusb" in str(err) else \
            " (pip install 'stargazer[camera]')"
        raise UserError(f"RealSense depth needs pyrealsense2: {err}{hint}") from None
    return rs


class RealSenseFrames:
    """Aligned framesets; ``read()`` -> (rgb uint8 HxWx3, depth float32 metres HxW, t seconds)."""

    def __init__(self, source, stop=None, depth_scale: float | None = None):
        rs = _rs()
        self._source, self._stop = source, stop
        self._align = rs.align(rs.stream.color)
        self._scale = depth_scale
        self.intrinsics = None

    @classmethod
    def open(cls, serial: str | None = None, size: tuple[int, int] = (640, 480), fps: int = 30) -> "RealSenseFrames":
        rs = _rs()
        cfg = rs.config()
        if serial:
            cfg.enable_device(str(serial))
        cfg.enable_stream(rs.stream.color, size[0], size[1], rs.format.rgb8, fps)
        cfg.enable_stream(rs.stream.depth, size[0], size[1], rs.format.z16, fps)
        pipe = rs.pipeline()
        try:
            profile = pipe.start(cfg)
        except RuntimeError as err:
            raise UserError(f"no RealSense camera could be started ({err})") from None
        scale = profile.get_device().first_depth_sensor().get_depth_scale()
        return cls(pipe, stop=pipe.stop, depth_scale=scale)

    def read(self, timeout_ms: int = 2000) -> tuple[np.ndarray, np.ndarray, float]:
        """The next frameset with both streams (raises RuntimeError after ``timeout_ms``)."""
        while True:
            fs = self._source.wait_for_frames(timeout_ms)
            if fs.size() < 2 or not fs.get_depth_frame() or not fs.get_color_frame():
                continue  # the syncer's first, unmatched frame
            fs = self._align.process(fs)
            c, d = fs.get_color_frame(), fs.get_depth_frame()
            if self.intrinsics is None:
                self.intrinsics = c.profile.as_video_stream_profile().intrinsics
            scale = self._scale or d.get_units()
            depth = np.asanyarray(d.get_data()).astype(np.float32) * np.float32(scale)
            rgb = np.array(np.asanyarray(c.get_data()))
            return rgb, depth, float(c.get_timestamp()) / 1000.0

    def camera_model(self, T_base_camera: np.ndarray) -> CameraModel:
        """The colour stream's factory intrinsics placed at ``T_base_camera`` (after a read)."""
        i = self.intrinsics
        if i is None:
            raise RuntimeError("read a frame first")
        K = np.array([[i.fx, 0, i.ppx], [0, i.fy, i.ppy], [0, 0, 1]])
        dist = np.array(list(i.coeffs)[:5]) if str(i.model).endswith("brown_conrady") else np.zeros(5)
        return CameraModel(K, dist, (i.width, i.height), T_base_camera)

    def close(self) -> None:
        if self._stop is not None:
            try:
                self._stop()
            except RuntimeError:
                pass
            self._stop = None


class SoftwareRealSense:
    """A ``pyrealsense2`` software device with a colour (rgb8) and a depth (Z16, mm) stream;
    the depth camera sits ``baseline`` metres along the colour camera's +x (as on a D435)."""

    def __init__(self, K: np.ndarray, size: tuple[int, int] = (640, 480), fps: int = 30, baseline: float = 0.015,
                 depth_K: np.ndarray | None = None):
        rs = _rs()
        self.size, self._n = (int(size[0]), int(size[1])), 0
        w, h = self.size

        def intr(K):
            i = rs.intrinsics()
            i.width, i.height = w, h
            i.fx, i.fy, i.ppx, i.ppy = float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])
            i.model, i.coeffs = rs.distortion.none, [0.0] * 5
            return i

        self.device = rs.software_device()
        self._ds, self._cs = self.device.add_sensor("Depth"), self.device.add_sensor("Color")
        streams = []
        for kind, uid, bpp, fmt, k in ((rs.stream.depth, 0, 2, rs.format.z16, depth_K if depth_K is not None else K),
                                       (rs.stream.color, 1, 3, rs.format.rgb8, K)):
            v = rs.video_stream()
            v.type, v.index, v.uid, v.width, v.height, v.fps, v.bpp, v.fmt = kind, 0, uid, w, h, fps, bpp, fmt
            v.intrinsics = intr(np.asarray(k, float))
            streams.append(v)
        self._dp = self._ds.add_video_stream(streams[0])
        self._cp = self._cs.add_video_stream(streams[1])
        self._ds.add_read_only_option(rs.option.depth_units, 0.001)
        ex = rs.extrinsics()
        ex.rotation, ex.translation = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], [float(baseline), 0.0, 0.0]
        self._dp.register_extrinsics_to(self._cp, ex)
        self.device.create_matcher(rs.matchers.default)
        self._sync = rs.syncer()
        self._ds.open(self._dp)
        self._cs.open(self._cp)
        self._ds.start(self._sync)
        self._cs.start(self._sync)
        self._keep: deque = deque(maxlen=16)  # librealsense reads the pixels after push returns
        self.frames = RealSenseFrames(self._sync, stop=self._stop)

    def push(self, rgb: np.ndarray, depth_mm: np.ndarray, t: float) -> None:
        """Inject one colour + depth pair captured at ``t`` seconds (depth uint16 millimetres)."""
        rs = _rs()
        w, h = self.size
        for sensor, prof, arr, bpp in ((self._ds, self._dp, np.ascontiguousarray(depth_mm, np.uint16), 2),
                                       (self._cs, self._cp, np.ascontiguousarray(rgb, np.uint8), 3)):
            if arr.shape[:2] != (h, w):
                raise ValueError(f"frame is {arr.shape[1]}x{arr.shape[0]}, the device streams {w}x{h}")
            f = rs.software_video_frame()
            f.pixels, f.bpp, f.stride = arr, bpp, w * bpp
            f.timestamp, f.domain, f.frame_number = t * 1000.0, rs.timestamp_domain.hardware_clock, self._n
            f.profile = prof.as_video_stream_profile()
            if bpp == 2:
                f.depth_units = 0.001
            self._keep.append(arr)
            sensor.on_video_frame(f)
        self._n += 1

    @property
    def pushed(self) -> int:
        """Frames pushed so far (the syncer pairs frames by timestamp: keep them increasing)."""
        return self._n

    def _stop(self) -> None:
        for s in (self._ds, self._cs):
            try:
                s.stop()
                s.close()
            except RuntimeError:
                pass
