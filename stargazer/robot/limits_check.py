"""Independent checks of a 1 kHz joint stream against every limit.

:class:`LimitMonitor` counts violations after the fact (benchmarks, tests, session metrics);
:class:`SafetyGate` is the last check right before a backend receives a command::

    mon = LimitMonitor(limits)            # dt = 0.001
    for q in samples:
        mon.observe(q)                    # velocity/acceleration/jerk by finite differences
    mon.counts                            # {"position_violations": 0, "velocity_violations": 0, ...}
    mon.total                             # sum of the counts

    gate = SafetyGate(limits)
    reason = gate.check(q, dq)            # None, or e.g. "joint 4 velocity 2.9 > 2.61 rad/s"
    if reason: smoother.stop(); log(reason)     # the command never reaches the arm

Finite differences of exact samples of a jerk-limited trajectory stay inside the limits
(each is an average of the true derivative over the stencil), so a small relative tolerance
only absorbs rounding.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .kinematics import Limits

KINDS = ("position", "velocity", "acceleration", "jerk")


class LimitMonitor:
    def __init__(self, limits: Limits, dt: float = 0.001, rel_tol: float = 1e-6, abs_tol: float = 1e-9):
        self.limits = limits
        self.dt = float(dt)
        self.rel_tol = rel_tol
        self.abs_tol = abs_tol
        self._hist: deque[np.ndarray] = deque(maxlen=4)
        self.samples = 0
        self._counts = dict.fromkeys(KINDS, 0)
        #: the largest |value| / limit seen per kind (position: how far outside, in rad)
        self.peak_ratio = {"velocity": 0.0, "acceleration": 0.0, "jerk": 0.0}
        self.position_excess = 0.0
        #: first few violations, for messages: (sample index, kind, joint, value, limit)
        self.first: list[tuple[int, str, int, float, float]] = []

    def reset(self) -> None:
        """Forget the history (e.g. after a deliberate teleport in simulation); keep the counts."""
        self._hist.clear()

    def observe(self, q) -> int:
        """Add one sample; returns the number of violations it revealed."""
        q = np.asarray(q, float)
        self.samples += 1
        bad = 0
        lim = self.limits
        if not np.all(np.isfinite(q)):
            self._note("position", int(np.argmax(~np.isfinite(q))), float("nan"), float("nan"))
            self._hist.clear()
            return 1
        tol = self.abs_tol
        out = (q < lim.lower - tol) | (q > lim.upper + tol)
        if out.any():
            j = int(np.argmax(out))
            self.position_excess = max(self.position_excess, float(np.max(np.maximum(lim.lower - q, q - lim.upper))))
            self._note("position", j, float(q[j]), float(lim.upper[j] if q[j] > lim.upper[j] else lim.lower[j]))
            bad += 1
        self._hist.append(q)
        h = list(self._hist)
        dt = self.dt
        if len(h) >= 2:
            bad += self._check("velocity", (h[-1] - h[-2]) / dt, lim.velocity)
        if len(h) >= 3:
            bad += self._check("acceleration", (h[-1] - 2 * h[-2] + h[-3]) / dt**2, lim.acceleration)
        if len(h) >= 4:
            bad += self._check("jerk", (h[-1] - 3 * h[-2] + 3 * h[-3] - h[-4]) / dt**3, lim.jerk)
        return bad

    def _check(self, kind: str, value: np.ndarray, limit: np.ndarray) -> int:
        ratio = np.abs(value) / limit
        self.peak_ratio[kind] = max(self.peak_ratio[kind], float(ratio.max()))
        # rounding in q (~1e-16 * |q|) is amplified by 1/dt^k in the finite difference
        order = KINDS.index(kind)
        noise = 4.0 * 2.0**order * 1e-15 * 3.0 / self.dt**order
        over = np.abs(value) > limit * (1 + self.rel_tol) + noise
        if over.any():
            j = int(np.argmax(over))
            self._note(kind, j, float(value[j]), float(limit[j]))
            return 1
        return 0

    def _note(self, kind: str, joint: int, value: float, limit: float) -> None:
        self._counts[kind] += 1
        if len(self.first) < 10:
            self.first.append((self.samples - 1, kind, joint, value, limit))

    @property
    def counts(self) -> dict[str, int]:
        return {f"{k}_violations": v for k, v in self._counts.items()}

    @property
    def total(self) -> int:
        return sum(self._counts.values())


class SafetyGate:
    """Per-command check of position and velocity (what a single sample can show)."""

    def __init__(self, limits: Limits, rel_tol: float = 1e-6, abs_tol: float = 1e-9):
        self.limits = limits
        self.rel_tol = rel_tol
        self.abs_tol = abs_tol
        self.blocked = 0
        # the common case in one comparison per array (checked at 1 kHz, often twice per sample)
        self._mid = (limits.upper + limits.lower) / 2.0
        self._half = (limits.upper - limits.lower) / 2.0 + abs_tol
        self._vmax = limits.velocity * (1 + rel_tol) + abs_tol
        self._shape = limits.lower.shape

    def passes(self, q, dq) -> bool:
        """True exactly when :meth:`check` would return ``None`` (for float arrays; not counted)."""
        # NaN compares false, so a non-finite command fails here and check() gives the reason
        return (isinstance(q, np.ndarray) and isinstance(dq, np.ndarray) and q.shape == self._shape
                and dq.shape == self._shape and bool((np.abs(q - self._mid) <= self._half).all())
                and bool((np.abs(dq) <= self._vmax).all()))

    def check(self, q, dq=None) -> str | None:
        """``None`` when ``(q, dq)`` is inside every limit, else the reason (and it is counted)."""
        if dq is not None and self.passes(q, dq):
            return None
        reason = self._reason(q, dq)
        if reason:
            self.blocked += 1
        return reason

    def _reason(self, q, dq) -> str | None:
        lim = self.limits
        try:
            q = np.asarray(q, float)
            dq = np.zeros_like(q) if dq is None else np.asarray(dq, float)
        except (TypeError, ValueError):
            return "command is not numeric"
        n = len(lim.lower)
        if q.shape != (n,) or dq.shape != (n,):
            return f"command has shape {q.shape}/{dq.shape}, expected ({n},)"
        if not np.all(np.isfinite(q)):
            return f"joint {int(np.argmax(~np.isfinite(q))) + 1} position is not finite"
        if not np.all(np.isfinite(dq)):
            return f"joint {int(np.argmax(~np.isfinite(dq))) + 1} velocity is not finite"
        if (
            (q >= lim.lower - self.abs_tol).all()
            and (q <= lim.upper + self.abs_tol).all()
            and (np.abs(dq) <= lim.velocity * (1 + self.rel_tol) + self.abs_tol).all()
        ):
            return None  # the common case, without a Python loop; the loop below names the joint
        for j in range(n):
            if q[j] < lim.lower[j] - self.abs_tol:
                return f"joint {j + 1} position {q[j]:.4f} < lower limit {lim.lower[j]:.4f} rad"
            if q[j] > lim.upper[j] + self.abs_tol:
                return f"joint {j + 1} position {q[j]:.4f} > upper limit {lim.upper[j]:.4f} rad"
            if abs(dq[j]) > lim.velocity[j] * (1 + self.rel_tol) + self.abs_tol:
                return f"joint {j + 1} velocity {dq[j]:.4f} exceeds {lim.velocity[j]:.4f} rad/s"
        return None
