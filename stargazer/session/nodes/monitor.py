"""The monitor node: the web camera monitor fed from the bus; its controls go out on ``control``."""

from __future__ import annotations

import base64
import collections
import math
import sys
import threading
import time

from .common import Heartbeat, _stop_flag


class MonitorNode:
    """The web camera monitor fed from the bus; its controls go out on ``control``.

    Its camera preview is drawn here (:class:`~stargazer.session.monitor.preview.Preview`), since the
    director node has no camera: by default a local simulated workcell posed from
    ``robot/state`` (or, with no robot node, the plans' joints) and the sensed ``instructor``,
    zoomed by each ``plan``'s ``zoom``; with ``camera=SRC`` a real camera's picture;
    ``preview=False`` for none.  A sensors node's camera picture (``sensing``) is served as
    ``/sensing.jpg``, whatever the preview.  It renders only when something changed, at most
    ``preview_fps`` times a second.  ``token`` / ``tls``: see
    :class:`~stargazer.session.monitor.server.MonitorServer` (a token is made when ``host`` is not
    loopback; it is printed at start, never sent on the bus).
    """

    KINDS = ("tick", "shot", "cues", "tree", "event")

    def __init__(self, bus, port: int = 0, host: str = "127.0.0.1", quiet: bool = False, preview: bool = True,
                 camera: str | None = None, preview_fps: float = 5.0, size: tuple[int, int] = (640, 360),
                 token: str | None = None, tls: tuple[str, str] | None = None):
        from ..monitor.server import MonitorServer

        self.bus = bus
        self.server = MonitorServer(port=port, host=host, token=token, tls=tls)
        self.quiet = quiet
        self.stats = collections.Counter()
        self.preview = None
        if preview or camera is not None:
            from ..monitor.preview import Preview

            self.preview = Preview(size=size, camera=camera)
        self.preview_fps = float(preview_fps)
        self._state_seen = -math.inf
        self.heartbeat = Heartbeat(bus, "monitor", extra=self._hb)
        self._started = False
        for kind in self.KINDS:
            bus.subscribe(kind, self._forward)
        bus.subscribe("sensing", self._on_sensing)
        if self.preview is not None:
            bus.subscribe("robot/state", self._on_preview_input)
            bus.subscribe("instructor", self._on_preview_input)
            bus.subscribe("plan", self._on_preview_input)

    def _hb(self) -> dict:
        return {"url": self.server.url if self._started else None,
                "preview": None if self.preview is None else self.preview.kind,
                "preview_frames": 0 if self.preview is None else self.preview.frames}

    def _forward(self, topic: str, msg: dict) -> None:
        try:
            self.server.publish(topic, msg)
            self.stats[topic] += 1
        except (ValueError, TypeError):
            self.stats["dropped_malformed"] += 1

    #: the largest sensing picture accepted (base64 characters); a bigger one is dropped unread
    max_sensing_chars = 4 << 20

    def _on_sensing(self, topic: str, msg: dict) -> None:
        """``sensing``: the sensors node's camera picture (base64 JPEG) -> ``/sensing.jpg``."""
        b64 = msg.get("jpeg")
        jpg = None
        if isinstance(b64, str) and len(b64) <= self.max_sensing_chars:
            try:
                jpg = base64.b64decode(b64, validate=True)
            except ValueError:
                jpg = None
        if not jpg or not jpg.startswith(b"\xff\xd8"):  # not a JPEG
            self.stats["dropped_malformed"] += 1
            return
        self.server.publish("sensing", jpg)
        self.stats["sensing"] += 1

    #: seconds without ``robot/state`` after which the plans' own joints pose the preview
    #: (a director and sensors run without a robot node)
    state_timeout = 0.5

    def _on_preview_input(self, topic: str, msg: dict) -> None:
        try:
            if topic == "robot/state":
                self.preview.robot(msg["q"])
                self._state_seen = time.monotonic()
            elif topic == "instructor":
                self.preview.instructor(msg)
            else:  # plan
                if msg.get("zoom") is not None:
                    self.preview.zoom(msg["zoom"])
                if time.monotonic() - self._state_seen > self.state_timeout:
                    self.preview.robot(msg["q"])
        except (KeyError, TypeError, ValueError, AttributeError):
            self.stats["dropped_malformed"] += 1

    def _preview_loop(self, stop: threading.Event) -> None:
        period = 1.0 / max(self.preview_fps, 1e-3)
        failed = False
        while not stop.wait(period):
            try:
                img = self.preview.render()
            except Exception as err:  # no renderer, no camera: the monitor goes on without a picture
                self.stats["preview_errors"] += 1
                if not failed and not self.quiet:
                    print(f"monitor: no camera preview: {type(err).__name__}: {err}", file=sys.stderr, flush=True)
                failed = True
                if self.preview.kind == "sim":
                    return  # a workcell that cannot be built will not build on the next try
                continue
            if img is not None:
                self.server.publish("frame", img)
                self.stats["preview_frames"] += 1

    def run(self, stop: threading.Event | None = None, duration: float | None = None) -> dict:
        stop = stop or _stop_flag()
        self.server.start()
        self._started = True
        if not self.quiet:
            print(f"camera monitor: {self.server.login_url}", file=sys.stderr, flush=True)
            if self.server.token and not self.server.tls:
                print("camera monitor: WARNING: the token travels in plain HTTP; use --https on a shared network",
                      file=sys.stderr, flush=True)
        self.heartbeat.start()
        preview_stop = threading.Event()
        drawer = None
        if self.preview is not None:
            drawer = threading.Thread(target=self._preview_loop, args=(preview_stop,), name="monitor-preview",
                                      daemon=True)
            drawer.start()
        t0 = time.monotonic()
        try:
            while not stop.wait(0.05):
                for c in self.server.controls():
                    self.bus.publish("control", c.to_dict())
                    self.stats["controls"] += 1
                if duration is not None and time.monotonic() - t0 >= duration:
                    break
        finally:
            preview_stop.set()
            if drawer is not None:
                drawer.join(5)
                self.preview.close()
            self.heartbeat.stop()
            self.server.stop()
        return dict(self.stats)
