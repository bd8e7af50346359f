"""Vectorised limit checks for the session's 1 kHz stream.

:class:`BatchLimitMonitor` is :class:`~stargazer.robot.limits_check.LimitMonitor` with an
``observe_batch(Q)`` that checks a block of samples at once (one per planner period), with
the same finite differences, tolerances and counts as calling ``observe`` on each row::

    mon = BatchLimitMonitor(limits)
    mon.observe_batch(np.array(samples))     # (n, 7): 100 samples of 1 kHz
    mon.counts                               # {"position_violations": 0, ...}

The per-sample gate's fast path is :meth:`~stargazer.robot.limits_check.SafetyGate.passes`
(True exactly when ``gate.check(q, dq)`` would return ``None``); the session asks the gate for
the reason only when it fails.
"""

from __future__ import annotations

import numpy as np

from .limits_check import KINDS, LimitMonitor


class BatchLimitMonitor(LimitMonitor):
    def observe_batch(self, Q) -> int:
        """Add ``n`` consecutive samples; returns the number of violations they revealed."""
        Q = np.asarray(Q, float)
        if Q.ndim != 2 or len(Q) == 0:
            return 0
        if not np.all(np.isfinite(Q)):
            return sum(self.observe(q) for q in Q)
        lim = self.limits
        start = self.samples
        self.samples += len(Q)
        H = list(self._hist)
        X = np.vstack([np.array(H).reshape(-1, Q.shape[1]), Q]) if H else Q
        h = len(H)
        bad = 0
        notes: list[tuple[int, str, int, float, float]] = []
        tol = self.abs_tol
        out = (Q < lim.lower - tol) | (Q > lim.upper + tol)
        rows = np.flatnonzero(out.any(axis=1))
        if len(rows):
            excess = np.maximum(lim.lower - Q[rows], Q[rows] - lim.upper)
            self.position_excess = max(self.position_excess, float(excess.max()))
            self._counts["position"] += len(rows)
            bad += len(rows)
            for r in rows[:10]:
                j = int(np.argmax(out[r]))
                notes.append((start + int(r), "position", j, float(Q[r, j]),
                              float(lim.upper[j] if Q[r, j] > lim.upper[j] else lim.lower[j])))
        D = X
        dt = self.dt
        for order, (kind, limit) in enumerate((("velocity", lim.velocity), ("acceleration", lim.acceleration),
                                               ("jerk", lim.jerk)), start=1):
            D = np.diff(D, axis=0)
            # row i of D (order k) belongs to sample index i + k of X; keep the rows of new samples
            first = max(h - order, 0)
            V = D[first:] / dt**order
            if len(V) == 0:
                continue
            ratio = np.abs(V) / limit
            self.peak_ratio[kind] = max(self.peak_ratio[kind], float(ratio.max()))
            noise = 4.0 * 2.0 ** KINDS.index(kind) * 1e-15 * 3.0 / dt**order
            over = np.abs(V) > limit * (1 + self.rel_tol) + noise
            rows = np.flatnonzero(over.any(axis=1))
            if len(rows):
                self._counts[kind] += len(rows)
                bad += len(rows)
                for r in rows[:10]:
                    j = int(np.argmax(over[r]))
                    sample = start + (first + int(r) + order - h)
                    notes.append((sample, kind, j, float(V[r, j]), float(limit[j])))
        if notes and len(self.first) < 10:
            notes.sort(key=lambda n: (n[0], KINDS.index(n[1])))
            self.first.extend(notes[: 10 - len(self.first)])
        self._hist.clear()
        for q in X[-4:]:
            self._hist.append(q)
        return bad
