"""Stall detection: inputs that fall silent stop the arm, and their return lets it resume.

:class:`Watchdog` watches the session's inputs (the cue stream, the director, the planner)
on the session clock.  When one of them has not been fed for longer than its timeout, the
session brings the arm to a jerk-limited stop (``JointSmoother.stop()``); when every input
is fresh again, it resumes::

    wd = Watchdog(WatchdogConfig(cues=0.5, director=0.3, planner=0.5))
    wd.feed("cues", t)                    # a valid sensor frame arrived at t
    wd.stalled(t)                         # [] or e.g. ["cues"]

The keep-out spheres around the instructor are re-checked by the guarded stream
(:class:`~stargazer.robot.keepout.KeepOut`, :class:`~stargazer.robot.guarded_stream.GuardedStream`).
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
    """``timeouts`` names the inputs watched (default: the session's cues, director and planner).

    The robot node watches one input, its plans: ``Watchdog(timeouts={"plan": 0.5}, resume_after=0.2)``.
    """

    INPUTS = ("cues", "director", "planner")

    def __init__(self, config: WatchdogConfig | None = None, t0: float = 0.0, *,
                 timeouts: dict[str, float] | None = None, resume_after: float | None = None):
        self.config = config or WatchdogConfig()
        if timeouts is None:
            timeouts = {n: getattr(self.config, n) for n in self.INPUTS}
        self.timeouts = dict(timeouts)
        self.resume_after = self.config.resume_after if resume_after is None else float(resume_after)
        self.last: dict[str, float] = dict.fromkeys(self.timeouts, t0)
        self._fresh_since: float | None = t0

    def feed(self, name: str, t: float) -> None:
        self.last[name] = float(t)

    def stalled(self, t: float) -> list[str]:
        """The inputs silent for longer than their timeout at session time ``t``."""
        return [n for n, limit in self.timeouts.items() if t - self.last[n] > limit + 1e-9]

    def may_resume(self, t: float) -> bool:
        """True once nothing has been stalled for ``resume_after`` seconds."""
        if self.stalled(t):
            self._fresh_since = None
            return False
        if self._fresh_since is None:
            self._fresh_since = t
        return t - self._fresh_since >= self.resume_after - 1e-9

