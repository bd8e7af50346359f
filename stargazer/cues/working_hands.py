"""Which hands are at work: the weights of the action shot's ``hands_mid``.

The action shot frames the midpoint of both hand tips (paper 4.3.1).  A hand that leaves the
work (raised to ask a question, going behind the back, pointing at a far corner, or the held
last position of a hand that vanished there) drags that midpoint off both hands: on the smoke
take the camera framed a point 0.3 m from either hand for over a second (#14).  So a hand counts
less the farther it is from the other one beyond ``apart``: its weight fades from 1 at ``apart``
to 0 at ``apart + fade`` (metres between the tips).  The weight is a function of the distance,
so ``hands_mid`` moves continuously while a hand leaves or comes back, and a hand that is
already out of the frame can vanish or reappear without a jump.  A hand that flies off (or back)
is not at work yet: the distance is taken ``ahead_s`` on at the rate the tips part or close
(``d + ahead_s * |dd/dt|``, the rate smoothed over ``rate_tau_s``), so a hand leaving at 2 m/s
drops out before it has dragged the midpoint away, not 0.1 s after.

The hand that leaves is the one farther from where the hands have been working: ``hands_mid``
itself, smoothed over ``memory_s``.  The other hand keeps weight 1.  While the tips are within
``apart`` both count fully, as the paper has it::

    wh = WorkingHands(apart=0.40, fade=0.15, memory_s=1.5, ahead_s=0.3)
    w = wh.update(t, left_tip, right_tip)    # array([w_left, w_right]); a missing tip weighs 0
    mid = wh.mid                             # the weighted midpoint, or None with no tip
"""

from __future__ import annotations

import math

import numpy as np


class WorkingHands:
    """The weight of each hand in ``hands_mid`` (see the module's doc)."""

    def __init__(self, apart: float = 0.40, fade: float = 0.15, memory_s: float = 1.5, ahead_s: float = 0.3,
                 switch: float = 0.05, rate_tau_s: float = 0.1):
        self.apart, self.fade, self.memory_s, self.switch = float(apart), max(float(fade), 1e-6), float(memory_s), float(switch)
        self.ahead_s, self.rate_tau_s = float(ahead_s), float(rate_tau_s)
        #: how fast the tips part or close (m/s, smoothed over ``rate_tau_s``)
        self.rate = 0.0
        self._d: tuple[float, float] | None = None
        #: where the hands have been working (``hands_mid`` smoothed over ``memory_s``)
        self.ref: np.ndarray | None = None
        #: 0 (left) or 1 (right): the hand that is leaving, None while both count
        self.leaving: int | None = None
        self.weights = np.zeros(2)
        self.mid: np.ndarray | None = None
        self._t: float | None = None

    def update(self, t: float, left, right) -> np.ndarray:
        tips = [None if p is None else np.asarray(p, float) for p in (left, right)]
        w = np.array([0.0 if p is None else 1.0 for p in tips])
        if tips[0] is not None and tips[1] is not None:
            d = float(np.linalg.norm(tips[0] - tips[1]))
            if self._d is not None and t > self._d[0]:
                a = 1.0 - math.exp(-(t - self._d[0]) / max(self.rate_tau_s, 1e-6))
                self.rate += a * ((d - self._d[1]) / (t - self._d[0]) - self.rate)
            self._d = (t, d)
            d = d + self.ahead_s * abs(self.rate)  # a hand flying off (or still coming back) is not at work yet
            if d > self.apart:
                ref = self.ref if self.ref is not None else 0.5 * (tips[0] + tips[1])
                far = [float(np.linalg.norm(p - ref)) for p in tips]
                k = int(np.argmax(far))
                if self.leaving is None or (k != self.leaving and far[k] > far[self.leaving] + self.switch):
                    self.leaving = k
                w[self.leaving] = min(max(1.0 - (d - self.apart) / self.fade, 0.0), 1.0)
            else:
                self.leaving = None
        else:
            self._d, self.rate = None, 0.0
        if w.sum() <= 0:
            self.weights, self.mid = w, None
            self._t = t
            return w.copy()
        self.weights = w
        self.mid = sum(wi * p for wi, p in zip(w, tips) if wi > 0) / w.sum()
        if self.ref is None or self._t is None:
            self.ref = self.mid.copy()
        else:
            a = 1.0 - math.exp(-max(t - self._t, 0.0) / max(self.memory_s, 1e-6))
            self.ref = self.ref + a * (self.mid - self.ref)
        self._t = t
        return w.copy()
