"""A small progress bar on stderr (no dependencies).

On a terminal it redraws one line; otherwise (a log file, a pipe) it prints a plain line at
most every ``every`` seconds, so long runs still show they are alive::

    bar = Progress(total=60.0, label="session", unit="s")
    for t in ...:
        bar.update(t, note="3.2x")
    bar.close()
"""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: float | None, label: str = "", unit: str = "s", stream=None, enabled: bool = True,
                 every: float = 1.0):
        self.total = total
        self.label = label
        self.unit = unit
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.every = every
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0
        self._drawn = False

    def update(self, done: float, note: str = "", force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < (0.1 if self.tty else self.every):
            return
        self._last = now
        if self.total:
            frac = min(max(done / self.total, 0.0), 1.0)
            text = f"{self.label} {done:7.1f}/{self.total:.1f} {self.unit} {frac * 100:5.1f}%"
            if self.tty:
                n = 30
                filled = int(round(frac * n))
                text = f"{self.label} [{'#' * filled}{'.' * (n - filled)}] {done:6.1f}/{self.total:.1f} {self.unit} {frac * 100:5.1f}%"
        else:
            text = f"{self.label} {done:7.1f} {self.unit}"
        if note:
            text += f"  {note}"
        if self.tty:
            self.stream.write("\r" + text.ljust(79)[:120])
            self._drawn = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
