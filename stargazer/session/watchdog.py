"""Stall detection and the last safety checks before a command reaches the robot.

:class:`Watchdog` watches the session's inputs (the cue stream, the director, the planner)
on the session clock.  When one of them has not been fed for longer than its timeout, the
session brings the arm to a jerk-limited stop (``JointSmoother.stop()``); when every input
is fresh again, it resumes::

    wd = Watchdog(WatchdogConfig(cues=0.5, director=0.3, planner=0.5))
    wd.feed("cues", t)                    # a valid sensor frame arrived at t
    wd.stalled(t)                         # [] or e.g. ["cues"]

:class:`KeepOut` re-checks the camera against spheres around the instructor's head and
hands (and a request's own keep-outs) right before commands are sent: the camera may not
*move into* a sphere.  A hand that comes to a still camera is not the arm's fault, and
moving away is always allowed::

    ko = KeepOut(head=0.25, hands=0.08)
    ko.set_instructor(cues)               # head / fingertips from the latest cues
    ko.violation(camera_pos, camera_vel)  # None or "camera 0.21 m from head (keep-out 0.25 m)"
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WatchdogConfig:
    """Seconds (session clock) an input may stay silent before the arm stops."""

    cues: float = 0.5
    director: float = 0.5
    planner: float = 0.5
    #: seconds every input must be fresh again before the arm resumes
    resume_after: float = 0.1


class Watchdog:
    INPUTS = ("cues", "director", "planner")

    def __init__(self, config: WatchdogConfig | None = None, t0: float = 0.0):
        self.config = config or WatchdogConfig()
        self.last: dict[str, float] = dict.fromkeys(self.INPUTS, t0)
        self._fresh_since: float | None = t0

    def feed(self, name: str, t: float) -> None:
        self.last[name] = float(t)

    def stalled(self, t: float) -> list[str]:
        """The inputs silent for longer than their timeout at session time ``t``."""
        cfg = self.config
        return [n for n in self.INPUTS if t - self.last[n] > getattr(cfg, n) + 1e-9]

    def may_resume(self, t: float) -> bool:
        """True once nothing has been stalled for ``resume_after`` seconds."""
        if self.stalled(t):
            self._fresh_since = None
            return False
        if self._fresh_since is None:
            self._fresh_since = t
        return t - self._fresh_since >= self.config.resume_after - 1e-9


class KeepOut:
    """Spheres the camera must not move into."""

    def __init__(self, head: float = 0.25, hands: float = 0.08):
        self.head = float(head)
        self.hands = float(hands)
        self.spheres: list[tuple[str, np.ndarray, float]] = []
        self.extra: list[tuple[str, np.ndarray, float]] = []

    def set_instructor(self, cues) -> None:
        """Spheres from the latest cues (``head``, ``fingertip_left/right`` points)."""
        spheres = []
        for name, radius in (("head", self.head), ("fingertip_left", self.hands), ("fingertip_right", self.hands)):
            p = cues.point(name) if cues is not None else None
            if p is not None and radius > 0:
                p = np.asarray(p, float)
                if p.shape == (3,) and np.all(np.isfinite(p)):
                    spheres.append((name.replace("fingertip_", "hand "), p, radius))
        self.spheres = spheres

    def set_request(self, request, shrink: float = 0.9) -> None:
        """The request's own keep-outs, re-checked slightly smaller than the planner enforces them."""
        extra = []
        for i, s in enumerate(getattr(request, "keepouts", ()) or ()):
            c = np.asarray(s.center, float)
            if c.shape == (3,) and np.all(np.isfinite(c)):
                extra.append((f"keep-out {i + 1}", c, float(s.radius) * shrink))
        self.extra = extra

    def violation(self, position: np.ndarray, velocity: np.ndarray | None = None) -> str | None:
        p = np.asarray(position, float)
        v = None if velocity is None else np.asarray(velocity, float)
        for name, c, r in self.spheres + self.extra:
            d = p - c
            dist = float(np.linalg.norm(d))
            if dist < r and (v is None or float(d @ v) < -1e-6):
                return f"camera {dist:.2f} m from {name} and closing (keep-out {r:.2f} m)"
        return None
