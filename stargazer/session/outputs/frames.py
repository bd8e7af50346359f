"""The take's pictures: ``video.mp4`` / ``video_overlay.mp4`` and the monitor's preview JPEGs.

A frame is the backend's render (in a second process for PyBullet,
:class:`~stargazer.session.outputs.render.RenderWorker`) or a real camera's picture
(``--camera``), at the shot's eased digital zoom::

    frames = Frames(cfg, out, emit=log_write, faults=on_fault, events=on_event, publish=monitor_publish,
                    monitor_frames=True, scene=foxglove_scene)   # scene: small JPEGs for the log (optional)
    frames.open(backend_name, outputs)              # recorders / render worker / camera
    frames.frame(t, index, q=sent, request=req, info=overlay_info, source=src, backend=arm)
    frames.drop(t, index, "behind the wall clock")  # a live take: skip it, the video repeats the last picture
    frames.close(t_end) -> (frames written, render worker peak RSS or None)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from ...planner.request import fov_deg
from ..monitor.preview import ease_zoom


class Frames:
    def __init__(self, cfg, out: Path, *, emit: Callable, faults: Callable, events: Callable, publish: Callable,
                 monitor_frames: bool, clock: Callable[[], float], scene=None, props=None):
        self.cfg = cfg
        self.out = Path(out)
        self._emit = emit
        self._fault = faults
        self._event = events
        self._publish = publish
        #: a monitor that shows the picture (the in-process page; not the director node's bus)
        self.monitor_frames = monitor_frames
        self._clock = clock
        #: a :class:`~.foxglove.FoxgloveScene` that keeps every Nth picture, small, in the log
        self.scene = scene
        #: what stands on the bench (:class:`~stargazer.robot.scene.Scene`), drawn by the render worker
        self.props = props
        self._log_pending: dict[int, tuple[float, float, tuple[int, int]]] = {}  # index -> (t, zoom, size)
        self.recorder = self.overlay_recorder = self.render_worker = None
        self.camera = None
        self.camera_held = 0
        self._camera_last = None
        self.zoom = 1.0
        self.outputs: dict[str, Path] = {}
        #: frames not rendered because a live take was behind the wall clock (the video repeats the previous picture)
        self.dropped = 0

    # ------------------------------------------------------------------ open / close
    def open(self, backend_name: str, outputs: dict) -> None:
        """Open the camera (raises OSError if it cannot be opened), the render worker or the recorders."""
        cfg = self.cfg
        self.outputs = outputs
        if cfg.camera is not None and (cfg.video or self.monitor_frames):
            from ...robot.camera_capture import CameraCapture

            # stamped on the session clock; raises OSError (one-line CLI error) if it cannot open
            self.camera = CameraCapture(cfg.camera, size=tuple(cfg.size), zoom_time=cfg.camera_zoom_time,
                                        clock=self._clock)
            self._event(0.0, "camera", f"video from camera {cfg.camera!r} (not the {cfg.backend} render)",
                        source=str(cfg.camera))
        if not cfg.video:
            return
        use_worker = cfg.render_process
        if use_worker is None:
            use_worker = backend_name == "pybullet"
        if self.camera is not None:
            use_worker = False  # the pictures come from the camera
        if use_worker:
            try:
                from .render import RenderWorker

                self.render_worker = RenderWorker(self.out, fps=cfg.fps, size=tuple(cfg.size), overlay=cfg.overlay,
                                                  scene=self.props)
                outputs["video"] = self.out / "video.mp4"
                if cfg.overlay:
                    outputs["video_overlay"] = self.out / "video_overlay.mp4"
            except Exception as err:
                self._fault(0.0, "render worker", err)
                self.render_worker = None
        if self.render_worker is None:
            self._open_recorders()

    def _open_recorders(self, suffix: str = "") -> None:
        from .video import VideoRecorder

        cfg = self.cfg
        self.outputs["video"] = self.out / f"video{suffix}.mp4"
        self.recorder = VideoRecorder(self.outputs["video"], fps=cfg.fps, size=tuple(cfg.size), fill_gaps=True)
        if cfg.overlay:
            self.outputs["video_overlay"] = self.out / f"video_overlay{suffix}.mp4"
            self.overlay_recorder = VideoRecorder(self.outputs["video_overlay"], fps=cfg.fps, size=tuple(cfg.size),
                                                  fill_gaps=True)

    def close(self, t_end: float) -> tuple[int | None, float | None]:
        """Finish the videos; ``(frames written, render worker peak RSS MB)``."""
        frames = worker_rss = None
        if self.render_worker is not None:
            try:
                frames = self.render_worker.close(t_end=t_end if self.dropped else None)
                worker_rss = self.render_worker.peak_rss_mb
                self._log_jpegs()  # the frames finished while closing
                for e in self.render_worker.errors[:5]:
                    self._event(t_end, "error", f"render worker: {e}")
            except Exception as err:
                self._fault(t_end, "render worker", err)
        elif self.recorder is not None:
            if self.dropped:
                for rec in (self.recorder, self.overlay_recorder):
                    if rec is not None:
                        rec.pad_to(t_end)
            frames = self.recorder.frames  # with the fillers for dropped frames
        if self.camera is not None:
            try:
                self.camera.close()
            except Exception as err:
                self._fault(t_end, "camera", err)
        for closer in (self.recorder, self.overlay_recorder):
            if closer is not None:
                try:
                    closer.close()
                except Exception as err:
                    self._fault(t_end, "video", err)
        return frames, worker_rss

    # ------------------------------------------------------------------ one frame
    def drop(self, t: float, index: int, why: str) -> None:
        """Skip this frame: a live take keeps the wall clock, the pictures give (the video repeats the last one)."""
        if not (self.recorder or self.render_worker or self.monitor_frames):
            return
        self.dropped += 1
        self._emit("/camera/frame", {"t": t, "index": index, "dropped": True})
        if self.dropped == 1 or self.dropped % 100 == 0:
            self._event(t, "video", f"video frame dropped ({why}; {self.dropped} so far): the take keeps the wall clock",
                        count=self.dropped)

    def busy(self) -> bool:
        """True when rendering this frame now would hold up the loop (the render worker's queue is full)."""
        try:
            return self.render_worker is not None and self.render_worker.busy()
        except Exception:
            return False

    def frame(self, t: float, index: int, *, q, request, info: dict, source, backend) -> None:
        if not (self.recorder or self.render_worker or self.monitor_frames):
            return  # the avatar only matters for pictures
        want_jpeg = self.monitor_frames and index % 2 == 0
        log_spec = None if self.scene is None else self.scene.image_spec(index, self.cfg.fps)
        if self.recorder is None and self.render_worker is None and not want_jpeg and self.camera is None:
            return
        if self.camera is not None:
            self._camera_frame(t, index, request, info, want_jpeg, log_spec)
            return
        truth = None
        try:
            truth = source.truth(t)
        except Exception as err:
            self._fault(t, "source", err)
        truth_d = None if truth is None else truth.to_dict(targets=True)  # what the hand really points at, for scoring
        if truth_d is not None:
            self._emit("/instructor/truth", truth_d)
        target_zoom = float(getattr(request, "zoom", 1.0) or 1.0)
        self.zoom = ease_zoom(self.zoom, target_zoom, 1.0 / self.cfg.fps, self.cfg.zoom_tau)
        fov = fov_deg(self.zoom)
        if self.recorder is not None or self.render_worker is not None:
            self._emit("/camera/frame", {"t": t, "index": index, "zoom": round(self.zoom, 4)})
        if self.render_worker is not None:
            try:
                self.render_worker.submit(index, t, q, truth_d, fov, info, want_jpeg=want_jpeg, log_jpeg=log_spec)
                if log_spec is not None:
                    self._log_pending[index] = (t, self.zoom, log_spec[:2])
                for _, jpg in self.render_worker.poll_jpegs():
                    self._publish("frame", jpg)
                self._log_jpegs()
                return
            except Exception as err:  # the worker died: render here from now on
                self._fault(t, "render worker", err)
                self.render_worker = None
                if self.cfg.video and self.recorder is None:
                    self._open_recorders(suffix="_rest")
        if truth is not None:
            try:
                backend.set_instructor(truth)
            except Exception as err:
                self._fault(t, "backend.set_instructor", err)
        try:
            w, h = self.cfg.size
            img = backend.render(fov_deg=fov, width=w, height=h)
        except Exception as err:
            self._fault(t, "backend.render", err)
            img = None
        if img is None:
            img = np.zeros((self.cfg.size[1], self.cfg.size[0], 3), np.uint8)
        self._write_picture(img, t, info, want_jpeg, log_spec)

    def _log_jpegs(self) -> None:
        """Hand the render worker's small JPEGs that came back to the scene, at their frame's time and zoom."""
        if self.render_worker is None:
            return
        for index, jpg in self.render_worker.poll_log_jpegs():
            pending = self._log_pending.pop(index, None)
            if pending is not None:
                t, zoom, size = pending
                self.scene.image(t, jpg, zoom, size)

    def _camera_frame(self, t: float, index: int, request, info: dict, want_jpeg: bool, log_spec=None) -> None:
        """A video frame from the real camera: the shot's zoom drives the eased digital crop."""
        cam = self.camera
        target = float(getattr(request, "zoom", 1.0) or 1.0)
        fr, source_t = None, None
        try:
            cam.set_zoom(target)
            fr = cam.read()
            if fr is not None:
                pos = float(cam.cap.get(cam._cv2.CAP_PROP_POS_MSEC))
                source_t = round(pos / 1000.0, 6) if math.isfinite(pos) and pos >= 0 else None
        except Exception as err:
            self._fault(t, "camera", err)
            fr = None
        if fr is None:  # the source ended or a grab failed: hold the last picture, the video goes on
            self.camera_held += 1
            if self.camera_held == 1 or self.camera_held % 100 == 0:
                self._event(t, "camera", f"camera gave no frame ({self.camera_held} so far): holding the last one",
                            count=self.camera_held)
            img = self._camera_last
            if img is None:
                img = np.zeros((self.cfg.size[1], self.cfg.size[0], 3), np.uint8)
            zoom = cam.zoom.value(t)
        else:
            img, zoom = fr.image, fr.zoom
            self._camera_last = img
        self.zoom = zoom
        self._emit("/camera/frame", {"t": t, "index": index, "zoom": round(zoom, 4), "source_t": source_t,
                                     "source_index": None if fr is None else fr.index})
        self._write_picture(img, t, info, want_jpeg, log_spec)

    def _write_picture(self, img, t: float, info: dict, want_jpeg: bool, log_spec=None) -> None:
        if self.recorder is not None:
            self.recorder.write(img, t)
            if self.overlay_recorder is not None:
                from .video import draw_overlay

                self.overlay_recorder.write(draw_overlay(img, info), t)
        from .render import encode_jpeg

        if want_jpeg:  # the bare picture: the monitor page draws its own live widgets over it
            try:
                jpg = encode_jpeg(img)
                if jpg is not None:
                    self._publish("frame", jpg)
            except Exception:
                pass
        if log_spec is not None:  # the log's small copy (foxglove.CompressedImage)
            try:
                self.scene.image(t, encode_jpeg(img, size=log_spec[:2], quality=log_spec[2]), self.zoom, log_spec[:2])
            except Exception as err:
                self._fault(t, "foxglove image", err)
