"""The truck's subject along a finger sweep: the paper's point, fitted as a line at constant speed.

A sweep (the ``sweep`` cue) moves the fingertip along a line at a nearly constant speed (paper
4.3.4: "point along a trajectory").  Its paper's point, 0.12 m beyond the tip along wrist -> tip,
is about 1 cm noisy per frame from the skeleton's 6 mm joint jitter (the direction from a
17 cm wrist -> tip baseline is noisy too), and a finite-difference velocity of it restarts at
zero when the truck begins.  :class:`SweepAim` fits straight lines at constant velocity (least
squares, position and velocity together) to the fingertip and to the finger's offset (``distance``
along wrist -> tip) since the sweep began, seeded with the motion from before the cue rose
(``seed_s``: the sweep detector takes about 0.5 s to call a sweep, and the fingertip has been
moving all that time), so the truck starts with the sweep's velocity::

    s = SweepAim()
    point, velocity = s.update(t, tip, wrist, sweeping=cues.flag("sweep"), aim=focus.aim,
                               withdrawing=focus.withdrawing)
    # velocity is None outside a sweep, and point is then ``aim`` unchanged

``tip`` and ``wrist`` are this frame's measurements (None when not measured this frame): a lost
wrist leaves the tip's line measured and the offset's extrapolated (a tracker's held wrist would
turn the finger as the tip moves on; skateboard's wrist is lost for 0.6 s mid-sweep).

When the fingertip stops (a CUSUM of how far its new points fall behind the line passes
``stop_sigmas``), the point holds where the line was as they began to fall behind; while the
hand withdraws (``withdrawing``: :attr:`~stargazer.cues.detect_pointing.PointingFocus.withdrawing`)
it holds where the line was 0.2 s before (where the withdrawal began): a constant-velocity line
would carry on past the end of the sweep.  A withdrawal latch while the points move on along the
line (a finger turned against its sweep reads as pulling back) is not believed: the same forward
test as after a stop starts a new line, until the latch lets go.  Points moving on along the sweep from a hold start a
new line, as does a new ``sweep`` edge; :meth:`reset` (the point ended) forgets it all.
"""

from __future__ import annotations

from collections import deque

import numpy as np


def _line(ts: np.ndarray, ps: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``p(t) = p0 + v (t - tm)``: the position at ``t`` and the velocity."""
    tm = float(ts.mean())
    a = ts - tm
    den = float(a @ a)
    pm = ps.mean(axis=0)
    v = (a @ (ps - pm)) / den if den > 1e-12 else np.zeros(3)
    return pm + v * (t - tm), v


class SweepAim:
    """Constant-velocity line fit of the paper's point along a sweep (see the module docstring)."""

    def __init__(self, distance: float = 0.12, window_s: float = 1.2, seed_s: float = 0.4,
                 noise: float = 0.01, drift: float = 0.5, stop_sigmas: float = 6.0, min_points: int = 6):
        #: the paper's point: this far beyond the fingertip along wrist -> tip (m)
        self.distance = distance
        #: the line is fitted to the points of the last ``window_s`` at most (s)
        self.window_s = window_s
        #: when the sweep cue rises, the line starts this long before it (the motion it detected)
        self.seed_s = seed_s
        #: the stop test, a CUSUM of how far each new point falls behind the line (in ``noise``, one
        #: point's standard deviation, m), less ``drift`` a point: over ``stop_sigmas`` the sweep has
        #: stopped (4-5 frames after a 0.25 m/s sweep stops; noise alone fires it now and then, and
        #: the same test forwards then starts a new line)
        self.noise, self.drift, self.stop_sigmas = noise, drift, stop_sigmas
        #: the point holds where the line was when its points began to fall behind, at most this
        #: long before the test fired (s)
        self.hold_back_s = 0.1
        #: from this CUSUM on (below ``stop_sigmas``) the point already slides back towards where
        #: the points began to fall behind, and its velocity fades (None: no braking before the stop)
        self.brake_from: float | None = 3.0
        #: fewer points than this since the line started: ``aim`` unchanged
        self.min_points = min_points
        #: a withdrawal is not believed this soon after a line starts (s): the fingertip then moves
        #: across the finger, which no withdrawal does (hmd: a latch at the sweep's start held the
        #: point 10-13 cm behind it for 0.15 s)
        self.fresh_s = 0.4
        #: a line slower than this (m/s) has no direction to fall behind along: no stop test (the
        #: sweep detector's own threshold is 0.15 m/s)
        self.min_speed = 0.1
        self.reset()

    def reset(self) -> None:
        self._tips: deque = deque()  # (t, fingertip) over window_s
        self._offs: deque = deque()  # (t, distance * unit(tip - wrist)), frames that measured both
        self._since: float | None = None  # the line starts here (None: no sweep)
        self._fit: tuple[float, np.ndarray, np.ndarray] | None = None  # (t, point, velocity) last given
        self._hold: np.ndarray | None = None  # the sweep stopped (or the hand withdraws) here
        self._withdrawn: np.ndarray | None = None
        self._cusum, self._tau = 0.0, None  # the stop (or, holding, the restart) test
        self._outs: deque = deque()  # (t, point) the line gave over the last 0.5 s
        self._was = False
        self._edge = -np.inf  # when the line started
        self._moving_on = False  # the points moved on along the sweep while a withdrawal was latched

    @property
    def active(self) -> bool:
        """A sweep's line (or where it stopped) is what :meth:`update` returns."""
        return self._since is not None

    def _test(self, t: float, r: float) -> bool:
        """One CUSUM step on ``r`` (noise units, positive = the evidence sought); True when it fires."""
        self._cusum = max(0.0, self._cusum + r - self.drift)
        if self._cusum == 0.0 or self._tau is None:
            self._tau = t
        return self._cusum > self.stop_sigmas

    def update(self, t: float, tip, wrist, sweeping: bool, aim, withdrawing: bool = False):
        """``(point, velocity)`` at ``t``: the line's (velocity None outside a sweep, point ``aim``).

        ``tip`` and ``wrist`` are this frame's measurements (None: not measured now; a tracker's
        held joint would turn the finger as the tip moves on: a wrist lost for 0.6 s in the middle
        of skateboard's sweep carried the point 4 cm ahead)."""
        z = None
        if tip is not None and np.all(np.isfinite(tip)):
            tip = np.asarray(tip, float)
            self._tips.append((t, tip))
            if wrist is not None:
                d = tip - np.asarray(wrist, float)
                n = float(np.linalg.norm(d))
                if n > 1e-4 and np.all(np.isfinite(d)):
                    self._offs.append((t, self.distance * d / n))
            off = self._offset(t)
            z = None if off is None else tip + off
        for trail in (self._tips, self._offs):
            while len(trail) > 1 and trail[0][0] < t - self.window_s - 1e-9:
                trail.popleft()
        rising = sweeping and not self._was
        self._was = sweeping
        if rising:
            self._start(t)
        if self._since is None or aim is None:
            return aim, None
        if not withdrawing:
            self._moving_on = False
        if withdrawing and t - self._edge >= self.fresh_s - 1e-9 and not self._moving_on:
            if self._withdrawn is None:  # where the line was as the withdrawal began (0.2 s back)
                if self._hold is not None:
                    self._withdrawn = self._hold.copy()
                else:
                    self._withdrawn = next((p for tt, p in self._outs if tt >= t - 0.2 - 1e-9),
                                           np.asarray(aim, float)).copy()
                self._cusum, self._tau = 0.0, None
            elif z is not None and self._fit is not None and self._fit[0] < t:
                v = self._fit[2]
                speed = float(np.linalg.norm(v))
                if speed > self.min_speed and self._test(t, float((z - self._withdrawn) @ v) / (speed * self.noise)):
                    # the points move on along the sweep: the latch was the finger's angle to the
                    # sweep, not a withdrawal (a new line; believed again once it lets go)
                    self._moving_on, self._withdrawn = True, None
                    self._start(t)
                    return self.update(t, None, None, sweeping, aim, withdrawing)
            return self._withdrawn.copy(), np.zeros(3)
        self._withdrawn = None
        if self._hold is not None:
            if z is not None and self._fit is not None and self._fit[0] < t:
                v = self._fit[2]
                if self._test(t, float((z - self._hold) @ v) / (float(np.linalg.norm(v)) * self.noise)):
                    self._start(t)  # it moves on along the sweep: a new line
                    return self.update(t, None, None, sweeping, aim)
            return self._hold.copy(), np.zeros(3)
        if z is not None and self._fit is not None and self._fit[0] < t:
            t0, p0, v0 = self._fit
            speed = float(np.linalg.norm(v0))
            if speed > self.min_speed and self._test(t, -float((z - (p0 + v0 * (t - t0))) @ v0) / (speed * self.noise)):
                # the newest points fell behind the line: the fingertip stopped where they began to
                self._hold = p0 + v0 * (max(self._tau, t - self.hold_back_s) - t0)
                self._cusum, self._tau = 0.0, None
                return self._hold.copy(), np.zeros(3)
        pts = [(tt, p) for tt, p in self._tips if tt >= self._since - 1e-9]
        off = self._offset(t, fit=True)
        if len(pts) < self.min_points or off is None:
            return aim, None
        point, v = _line(np.array([tt for tt, _ in pts]), np.array([p for _, p in pts]), t)
        point, v = point + off[0], v + off[1]
        self._fit = (t, point.copy(), v.copy())
        if self.brake_from is not None and self._tau is not None and self._cusum > self.brake_from:
            # the points start to fall behind: slide back towards where they began to, and slow down
            k = min(1.0, (self._cusum - self.brake_from) / max(self.stop_sigmas - self.brake_from, 1e-9))
            point, v = point + k * v * (max(self._tau, t - self.hold_back_s) - t), (1.0 - k) * v
        self._outs.append((t, point.copy()))
        while self._outs and self._outs[0][0] < t - 0.5:
            self._outs.popleft()
        return point, v

    def _offset(self, t: float, fit: bool = False):
        """The finger's offset (``distance`` along wrist -> tip) at ``t``: this frame's, else the
        latest; with ``fit``, ``(offset, its velocity)`` from a line through those since the sweep
        began (a lost wrist: extrapolated).  None before any."""
        if not self._offs:
            return None
        if not fit:
            return self._offs[-1][1] if self._offs[-1][0] == t else self._offset(t, True)[0]
        since = -np.inf if self._since is None else self._since
        pts = [(tt, o) for tt, o in self._offs if tt >= since - 1e-9]
        span = pts[-1][0] - pts[0][0] if pts else 0.0
        if len(pts) < 3 or span < 0.1:
            return self._offs[-1][1].copy(), np.zeros(3)
        # a lost wrist: the line carries on no farther past its last point than it spans
        te = min(t, pts[-1][0] + span)
        off, v = _line(np.array([tt for tt, _ in pts]), np.array([o for _, o in pts]), te)
        return off, (v if te == t else np.zeros(3))

    def _start(self, t: float) -> None:
        self._edge = t
        self._since, self._hold, self._fit = t - self.seed_s, None, None
        self._cusum, self._tau = 0.0, None
