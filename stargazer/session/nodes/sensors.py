"""The sensors node: a source's instructor frames on ``instructor``, and a ``clock`` per director tick."""

from __future__ import annotations

import base64
import collections
import math
import sys
import threading
import time

from ..schedule import tick_times
from .common import Heartbeat, Peers, _now, _stop_flag


class SensorsNode:
    """Publishes a source's InstructorState frames on ``instructor`` and a ``clock`` per tick.

    ``source`` is a :class:`~stargazer.session.inputs.ScenarioSource` (scenario time, lockstep)
    or a live one (``UdpSource``).  ``pace``: 1.0 follows the wall clock, 0 publishes as fast as
    possible (lockstep still keeps the director exact).  With ``wait_director`` the node first
    waits for a director that is ready, so it gets every frame from the first.

    A source with a picture (a camera, ``--camera``) also sends it on ``sensing``, what it sensed
    drawn on, ``preview_fps`` times a second (0: never), for the monitor node's ``/sensing.jpg``.
    """

    def __init__(self, bus, source, *, rate: float = 30.0, pace: float = 1.0, wait_director: bool = True,
                 duration: float | None = None, log=None, quiet: bool = False, preview_fps: float = 5.0):
        from ..stages import as_source

        self.bus = bus
        self.source = source
        self._preview = as_source(source).preview
        self._preview_every = 0 if preview_fps <= 0 else max(1, round(float(rate) / float(preview_fps)))
        self.rate = float(rate)
        self.pace = float(pace)
        self.wait_director = wait_director
        d = duration if duration is not None else getattr(source, "duration", None)
        self.duration = None if d is None or math.isinf(d) else float(d)
        self.lockstep = not getattr(source, "live", False)
        self.stats = collections.Counter()
        self.quiet = quiet
        self.heartbeat = Heartbeat(bus, "sensors", extra=self._hb)
        self.peers = Peers(bus)
        self._t = 0.0
        self._stop = None

    def _hb(self) -> dict:
        return {"scenario": getattr(self.source, "name", None), "duration": self.duration, "lockstep": self.lockstep,
                "session_t": self._t, "frames": self.stats["frames"]}

    def _send_preview(self, t: float, seq: int) -> None:
        try:
            img = self._preview()
            if img is None:
                return
            from ...sensing.draw import preview_jpeg

            jpg = preview_jpeg(img)
        except Exception as err:  # a picture never stops the cues
            self.stats["preview_errors"] += 1
            if self.stats["preview_errors"] == 1 and not self.quiet:
                print(f"sensors: no sensing preview: {type(err).__name__}: {err}", file=sys.stderr, flush=True)
            return
        if jpg is not None:
            self.bus.publish("sensing", {"t": t, "seq": seq, "jpeg": base64.b64encode(jpg).decode("ascii")})
            self.stats["previews"] += 1

    def run(self, stop: threading.Event | None = None) -> dict:
        self._stop = stop = stop or _stop_flag()
        self.heartbeat.start()
        try:
            if self.wait_director:
                if not self.quiet:
                    print("sensors: waiting for a director node ...", file=sys.stderr, flush=True)
                if self.peers.wait("director", lambda m: m.get("ready"), stop=stop.is_set) is None:
                    return dict(self.stats)
                if not self.quiet:
                    print("sensors: director ready, publishing", file=sys.stderr, flush=True)
            wall0 = time.perf_counter()
            seq = 0
            run_id = self.heartbeat.run_id
            for t in tick_times(self.rate):
                if stop.is_set() or (self.duration is not None and t >= self.duration - 1e-9):
                    break
                if self.pace > 0:
                    lag = t / self.pace - (time.perf_counter() - wall0)
                    if lag > 0:
                        if stop.wait(lag):
                            break
                self._t = t
                try:
                    frames = self.source.poll(t)
                except Exception as err:  # a broken sensor never ends the take
                    self.stats["source_errors"] += 1
                    print(f"sensors: source error: {type(err).__name__}: {err}", file=sys.stderr)
                    frames = []
                for f in frames:
                    seq += 1
                    d = f.to_dict()
                    d.update(seq=seq, tp=t, run=run_id, sent=_now())
                    self.bus.publish("instructor", d)
                    self.stats["frames"] += 1
                if self._preview_every and self.stats["ticks"] % self._preview_every == 0:
                    self._send_preview(t, seq)
                exp = None
                try:
                    exp = self.source.expected(t)
                except Exception:
                    pass
                self.bus.publish("clock", {"t": t, "seq": seq, "run": run_id, "expected": exp, "sent": _now(),
                                           "duration": self.duration})
                self.stats["ticks"] += 1
            else:  # pragma: no cover  (the generator is endless)
                pass
            if not stop.is_set():
                self.bus.publish("clock", {"t": self.duration if self.duration is not None else self._t, "seq": seq,
                                           "run": run_id, "end": True, "sent": _now(), "duration": self.duration})
            return dict(self.stats)
        finally:
            self.heartbeat.stop()
            try:
                self.source.close()
            except Exception:
                pass
