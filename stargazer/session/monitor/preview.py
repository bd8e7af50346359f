"""The camera monitor's preview, drawn on the monitor's own machine from what is on the bus.

In process the session renders the robot camera's picture itself (:mod:`.render`).
``stargazer node monitor`` may run on another machine, so it draws its own: a simulated
workcell posed from the robot's joints and the instructor's sensed pose, or the picture of a
real camera, with the shot's digital zoom. The picture is bare: the monitor page draws its
live widgets (shot icon, pointing, framing) over it::

    p = Preview(size=(640, 360))        # a local PyBullet workcell (EGL when there is one)
    p.robot(q)                          # robot/state: the joints the arm was commanded to
    p.instructor(state)                 # instructor: the sensed pose, drawn as the avatar
    p.zoom(2.0)                         # plan: the shot's digital zoom (eased, like the session's)
    img = p.render()                    # HxWx3 RGB, or None when nothing changed
    p.close()

    p = Preview(camera="0")             # a real camera instead: a device, a stream URL or a file

The avatar follows the *sensed* pose (the sensors' output, noise included), since the true
pose exists only inside a simulation. A camera is opened at once (``OSError`` if it cannot be);
the workcell is built on the first ``render``, so a preview can be created in one thread and
drawn in another. Inputs may come from any thread; draw from one.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

#: seconds for a rendered view's zoom to reach 63 % of a new level (``SessionConfig.zoom_tau``)
ZOOM_TAU = 0.4


def ease_zoom(zoom: float, target: float, dt: float, tau: float = ZOOM_TAU) -> float:
    """The rendered zoom ``dt`` seconds on, easing exponentially from ``zoom`` to ``target``."""
    return zoom + (target - zoom) * (1.0 - math.exp(-dt / max(tau, 1e-6)))


class Preview:
    """One preview source: the simulated workcell (default) or a real camera (``camera=SRC``)."""

    def __init__(self, size: tuple[int, int] = (640, 360), camera: str | None = None,
                 clock=time.monotonic):
        self.size = (int(size[0]), int(size[1]))
        self.camera_source = camera
        self.clock = clock
        self.frames = 0
        self._lock = threading.Lock()
        self._q: np.ndarray | None = None
        self._state = None
        self._zoom_target = 1.0
        self._zoom = 1.0
        self._zoom_t: float | None = None
        self._changed = True
        self._backend = None
        self._camera = None
        if camera is not None:  # opened now, so a wrong source is an error at start (OSError)
            from ...robot.camera_capture import CameraCapture

            self._camera = CameraCapture(camera, size=self.size, clock=clock)

    @property
    def kind(self) -> str:
        return "camera" if self.camera_source is not None else "sim"

    # ------------------------------------------------------------------ inputs (any thread)
    def robot(self, q) -> None:
        q = np.asarray(q, float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f"preview: expected 7 finite joint positions, got {np.shape(q)}")
        with self._lock:
            if self._q is None or not np.array_equal(q, self._q):
                self._q, self._changed = q, True

    def instructor(self, state) -> None:
        """The instructor's pose: an :class:`~stargazer.cues.state.InstructorState` or its ``to_dict()``."""
        from ...cues.state import InstructorState

        if not isinstance(state, InstructorState):
            state = InstructorState.from_dict(state)
        with self._lock:
            self._state, self._changed = state, True

    def zoom(self, level: float) -> None:
        level = float(level)
        if not (math.isfinite(level) and level > 0):
            raise ValueError(f"preview: zoom must be a positive number, got {level!r}")
        with self._lock:
            if level != self._zoom_target:
                self._zoom_target, self._changed = level, True

    # ------------------------------------------------------------------ output (the preview's thread)
    def render(self) -> np.ndarray | None:
        """The next picture, or None when the simulated view has nothing new to show (no joints
        yet, or nothing changed and the zoom has settled) or the camera gave no frame."""
        if self.camera_source is not None:
            img = self._camera_picture()
        else:
            img = self._sim_picture()
        if img is None:
            return None
        self.frames += 1
        return img

    def _eased_zoom(self) -> float:
        now = self.clock()
        dt = 0.0 if self._zoom_t is None else max(now - self._zoom_t, 0.0)
        self._zoom_t = now
        self._zoom = ease_zoom(self._zoom, self._zoom_target, dt)
        if abs(self._zoom - self._zoom_target) < 1e-3:
            self._zoom = self._zoom_target
        return self._zoom

    def _sim_picture(self) -> np.ndarray | None:
        with self._lock:
            q, state = self._q, self._state
            easing = abs(self._zoom - self._zoom_target) > 0
            if q is None or not (self._changed or easing):
                return None
            self._changed = False
        if self._backend is None:
            from ...robot.pybullet_backend import PyBulletBackend

            self._backend = PyBulletBackend(render_size=self.size)
        from ...planner.request import fov_deg

        self._backend.start(q)
        if state is not None:
            self._backend.set_instructor(state)
        fov = fov_deg(self._eased_zoom())
        return self._backend.render(fov_deg=fov, width=self.size[0], height=self.size[1])

    def _camera_picture(self) -> np.ndarray | None:
        if self._camera is None:
            raise RuntimeError("preview: the camera was closed")
        with self._lock:
            target = self._zoom_target
        self._camera.set_zoom(target)
        fr = self._camera.read()
        return None if fr is None else fr.image

    @property
    def renderer(self) -> str | None:
        """``"egl"`` / ``"tiny"`` for the simulated view once it is built, ``"camera"``, or None."""
        if self.camera_source is not None:
            return "camera"
        return None if self._backend is None else self._backend.renderer

    def close(self) -> None:
        for part in (self._backend, self._camera):
            if part is not None:
                try:
                    part.close()
                except Exception:
                    pass
        self._backend = self._camera = None
