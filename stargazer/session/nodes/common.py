"""What every node shares: the 1 ms grid, heartbeats, the peer table and the stop flag."""

from __future__ import annotations

import os
import signal
import threading
import time
import uuid

from ..schedule import DT  # noqa: F401  (the 1 ms grid every node runs on)


def _now() -> float:
    return time.time()


class Heartbeat:
    """Publishes ``{node, run, t, ...}`` on ``heartbeat`` every ``period`` s from a thread."""

    def __init__(self, bus, node: str, period: float = 0.5, extra=None):
        self.bus, self.node, self.period = bus, node, period
        self.run_id = uuid.uuid4().hex[:8]
        self.extra = extra or (lambda: {})
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=f"heartbeat-{node}", daemon=True)

    def start(self) -> "Heartbeat":
        self._thread.start()
        return self

    def beat(self) -> None:
        try:
            insecure = {"insecure": True} if getattr(self.bus, "warnings", None) else {}
            self.bus.publish("heartbeat", {"node": self.node, "run": self.run_id, "t": _now(), "pid": os.getpid(),
                                           **insecure, **self.extra()})
        except Exception:  # a closing session
            pass

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.beat()
            self._stop.wait(self.period)

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)


class Peers:
    """The latest heartbeat of every node seen on the bus."""

    def __init__(self, bus):
        self._lock = threading.Lock()
        self.latest: dict[str, dict] = {}
        bus.subscribe("heartbeat", self._on)

    def _on(self, topic: str, msg: dict) -> None:
        node = msg.get("node")
        if isinstance(node, str):
            with self._lock:
                self.latest[node] = dict(msg, received=_now())

    def get(self, node: str) -> dict | None:
        with self._lock:
            return self.latest.get(node)

    def wait(self, node: str, pred=lambda m: True, timeout: float | None = None, stop=None) -> dict | None:
        t0 = _now()
        while timeout is None or _now() - t0 < timeout:
            m = self.get(node)
            if m is not None and pred(m):
                return m
            if stop is not None and stop():
                return None
            time.sleep(0.02)
        return None


def _stop_flag():
    """A flag set by SIGTERM / SIGINT (in the main thread), so a node ends cleanly."""
    flag = threading.Event()

    def handler(signum, frame):
        flag.set()

    for sig in (signal.SIGTERM, signal.SIGINT):
        try:
            signal.signal(sig, handler)
        except ValueError:  # not the main thread
            pass
    return flag
