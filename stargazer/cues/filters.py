"""Small temporal filters the detectors are built from (input, update, output).

::

    f = FrameHysteresis(on_frames=3, off_frames=4)
    f.update(True); f.update(True); f.update(True)   # -> True on the 3rd frame
    f.update(None)                                   # no evidence: keeps the state

    d = Debounce(on_s=0.3)                           # condition held 0.3 s
    d.update(t, cond)

    s = MinOn(0.3)                                   # once on, stay on >= 0.3 s
    s.update(t, cond)

    k = PointKalman(accel=3.0)                       # a 3-D point at constant velocity
    k.update(t, z, sigma=0.006)                      # isotropic measurement noise (m)
    k.update(t, z, sigma=0.006, axis=d, sigma_across=0.0015)  # 6 mm along d, 1.5 mm across it
    k.position, k.velocity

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


class PointKalman:
    """Constant-velocity Kalman filter of a 3-D point whose measurements have their own noise.

    ``accel`` is the white-acceleration spectral density (m/s^2 per sqrt(Hz)) the point may
    carry; each :meth:`update` gives the measurement's standard deviation, isotropic
    (``sigma``) or, with ``axis``, ``sigma`` along that unit vector and ``sigma_across`` across
    it (a camera ray: precise across, poor in depth).  A gap longer than ``reset_s`` (or the
    first measurement) restarts the filter at the measurement, at rest::

        k = PointKalman(accel=3.0)
        for t, z in samples:
            k.update(t, z, sigma=0.006)
        k.position                                # filtered point (m), None before any sample
    """

    def __init__(self, accel: float, reset_s: float = 0.5, initial_speed: float = 0.3):
        self.accel, self.reset_s, self.initial_speed = float(accel), float(reset_s), float(initial_speed)
        self.t: float | None = None
        self.x = np.zeros(6)
        self.P = np.eye(6)

    @property
    def position(self) -> np.ndarray | None:
        return None if self.t is None else self.x[:3].copy()

    @property
    def velocity(self) -> np.ndarray | None:
        return None if self.t is None else self.x[3:].copy()

    def reset(self) -> None:
        self.t = None

    def update(self, t: float, z, sigma: float, axis=None, sigma_across: float | None = None) -> np.ndarray:
        """Fold in measurement ``z`` taken at ``t``; returns the filtered position."""
        z = np.asarray(z, float)
        R = np.eye(3) * sigma ** 2
        if axis is not None and sigma_across is not None:
            d = np.asarray(axis, float)
            R = sigma_across ** 2 * np.eye(3) + (sigma ** 2 - sigma_across ** 2) * np.outer(d, d)
        if self.t is None or t - self.t > self.reset_s or t < self.t:
            self.t = float(t)
            self.x = np.r_[z, np.zeros(3)]
            self.P = np.zeros((6, 6))
            self.P[:3, :3] = R
            self.P[3:, 3:] = np.eye(3) * self.initial_speed ** 2
            return self.x[:3].copy()
        dt = float(t - self.t)
        self.t = float(t)
        F = np.eye(6)
        F[:3, 3:] = dt * np.eye(3)
        q = self.accel ** 2 * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]])
        Q = np.kron(q, np.eye(3))
        self.x = F @ self.x
        self.P = F @ self.P @ F.T + Q
        S = self.P[:3, :3] + R
        K = self.P[:, :3] @ np.linalg.inv(S)
        self.x = self.x + K @ (z - self.x[:3])
        self.P = self.P - K @ self.P[:3, :]
        return self.x[:3].copy()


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
