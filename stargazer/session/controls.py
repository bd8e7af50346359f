"""The live controls of a take: pause, step one tick, inject a cue, reload the tree.

A reload is parsed off the tick thread; its result (``reload`` or ``reload_error``) comes back at
the director's next reload check, like an edit of the file.

They come from the monitor (the web page in process, or the ``control`` topic on the bus)
and act at director-tick boundaries::

    controls = LiveControls(monitor, director, events=session_event)
    controls.poll(t)                  # apply what the monitor sent since the last tick
    waited = controls.wait(t, stop)   # while paused (and no step is owed): wall seconds waited
    cues = controls.inject(cues, t)   # injected cue flags stay on for their duration
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable


def _field(c, name: str, default=None):
    return c.get(name, default) if isinstance(c, dict) else getattr(c, name, default)


class LiveControls:
    def __init__(self, monitor, director, *, events: Callable):
        self.monitor = monitor
        self.director = director
        self._event = events
        self.paused = False
        self.step_ticks = 0
        #: cue name -> session time until which it is held on
        self.injected: dict[str, float] = {}

    def poll(self, t: float) -> None:
        if self.monitor is None:
            return
        try:
            controls = self.monitor.controls()
        except Exception:
            return
        for c in controls:
            kind = getattr(c, "kind", None) or (c.get("kind") if isinstance(c, dict) else str(c))
            if kind == "pause":
                self.paused = True
            elif kind in ("resume", "play"):
                self.paused = False
            elif kind == "step":
                self.paused = True
                self.step_ticks += int(_field(c, "n") or 1)
            elif kind in ("inject", "inject_cue", "cue"):
                name = _field(c, "cue") or _field(c, "name")
                if name:
                    self.injected[str(name)] = t + float(_field(c, "duration") or 1.0)
                    self._event(t, "inject", f"cue {name} injected")
            elif kind == "reload":  # parsed off the tick thread; the result comes back through poll_reload
                try:
                    self.director.request_reload()
                    self._event(t, "reload_requested", "tree reload requested (monitor)")
                except Exception as err:
                    self._event(t, "reload_error", str(err))

    def wait(self, t: float, stopped: Callable[[], bool]) -> float:
        """Before a director tick: hold while paused (a step lets one tick through); wall seconds held."""
        if self.monitor is None:
            return 0.0
        self.poll(t)
        waited = 0.0
        while self.paused and self.step_ticks == 0 and not stopped():
            time.sleep(0.05)
            self.poll(t)
            waited += 0.05  # paused time is not session time
        if self.step_ticks:
            self.step_ticks -= 1
        return waited

    def inject(self, cues, t: float):
        """``cues`` with every injected flag that is still on set to True."""
        if not self.injected:
            return cues
        flags = dict(cues.flags)
        for name, until in list(self.injected.items()):
            if t <= until:
                flags[name] = True
            else:
                del self.injected[name]
        return dataclasses.replace(cues, flags=flags)
