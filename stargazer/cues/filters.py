"""Small temporal filters the detectors are built from (input, update, output).

::

    f = FrameHysteresis(on_frames=3, off_frames=4)
    f.update(True); f.update(True); f.update(True)   # -> True on the 3rd frame
    f.update(None)                                   # no evidence: keeps the state

    d = Debounce(on_s=0.3)                           # condition held 0.3 s
    d.update(t, cond)

    s = MinOn(0.3)                                   # once on, stay on >= 0.3 s
    s.update(t, cond)

``PrototypeBinaryFilter`` is the authors' exponential filter, kept as the benchmark baseline.
"""

from __future__ import annotations

import math

import numpy as np


class FrameHysteresis:
    """On after ``on_frames`` consecutive True, off after ``off_frames`` consecutive False.

    ``None`` (no evidence this frame) leaves counters and state unchanged.
    """

    def __init__(self, on_frames: int, off_frames: int):
        self.on_frames, self.off_frames = int(on_frames), int(off_frames)
        self.state = False
        self._run = 0

    def update(self, value: bool | None) -> bool:
        if value is None:
            return self.state
        if value != self.state:
            self._run += 1
            if self._run >= (self.on_frames if value else self.off_frames):
                self.state, self._run = value, 0
        else:
            self._run = 0
        return self.state

    def reset(self) -> None:
        self.state, self._run = False, 0


class Debounce:
    """True once ``cond`` has held for ``on_s``; False once it has been false for ``off_s``."""

    def __init__(self, on_s: float, off_s: float = 0.0):
        self.on_s, self.off_s = on_s, off_s
        self.state = False
        self._since: float | None = None

    def update(self, t: float, cond: bool) -> bool:
        if cond != self.state:
            if self._since is None:
                self._since = t
            if t - self._since >= (self.on_s if cond else self.off_s) - 1e-9:
                self.state, self._since = cond, None
        else:
            self._since = None
        return self.state


class MinOn:
    """Pulse stretcher: once the input turns on, the output stays on at least ``min_s``."""

    def __init__(self, min_s: float):
        self.min_s = min_s
        self._until = -math.inf
        self.state = False

    def update(self, t: float, cond: bool) -> bool:
        if cond and not self.state:
            self._until = t + self.min_s
        if cond:
            self._until = max(self._until, t)
        self.state = bool(cond or t < self._until)
        return self.state

    def trigger(self, t: float, hold_s: float) -> None:
        self._until = max(self._until, t + hold_s)
        self.state = True


class DirectionSmoother:
    """Exponential smoothing of a ground-plane unit vector with time constant ``tau``."""

    def __init__(self, tau: float):
        self.tau = tau
        self.value: np.ndarray | None = None
        self._t: float | None = None

    def update(self, t: float, v: np.ndarray | None) -> np.ndarray | None:
        if v is None:
            return self.value
        v = np.asarray(v, float)
        if self.value is None or self._t is None:
            self.value = v / np.linalg.norm(v)
        else:
            dt = max(0.0, t - self._t)
            a = 1.0 - math.exp(-dt / self.tau) if self.tau > 0 else 1.0
            w = (1 - a) * self.value + a * v
            n = np.linalg.norm(w)
            self.value = w / n if n > 1e-9 else v / np.linalg.norm(v)
        self._t = t
        return self.value


class PrototypeBinaryFilter:
    """The prototype's pointing filter: ``x <- x (1 - c) + c [frame]``, on while ``x >= 0.5``,
    with ``c = 0.1`` for pointing frames and ``0.07`` otherwise (about 7 frames on, 10 off)."""

    def __init__(self, true_co: float = 0.1, false_co: float = 0.07):
        self.true_co, self.false_co = true_co, false_co
        self.x = 0.0

    def update(self, value: bool) -> bool:
        c = self.true_co if value else self.false_co
        self.x = self.x * (1 - c) + (1.0 if value else 0.0) * c
        return self.x >= 0.5

    @property
    def state(self) -> bool:
        return self.x >= 0.5
