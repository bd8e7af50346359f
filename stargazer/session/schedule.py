"""Which stage runs at which step of the session clock: one schedule for the session and the nodes.

The session clock advances in 1 ms steps.  The director ticks at ``director_rate`` (30 Hz:
steps 0, 33, 67, 100, ...), the planner every ``planner_period`` (0.1 s), video frames at
``fps``::

    sched = Schedule(director_rate=30.0, planner_period=0.1, fps=15.0)
    for i in range(n_steps):
        if sched.director(i): ...        # a director tick at step i
        if sched.planner(i): ...         # a planner update
        if sched.frame(i): ...           # a video frame (sched.frames - 1 is its index)

:func:`tick_times` yields the same director tick times for a process that only needs those
(the sensors node, which closes every director tick with a ``clock`` message).
"""

from __future__ import annotations

from typing import Iterator

DT = 0.001


def tick_step(n: int, rate: float) -> int:
    """The 1 ms step of the ``n``-th tick at ``rate`` Hz (rounded to the grid)."""
    return int(round(n * 1000.0 / rate))


def tick_times(rate: float) -> Iterator[float]:
    """Session times of the ticks at ``rate`` Hz, exactly as :class:`Schedule` places them."""
    n = 0
    while True:
        yield tick_step(n, rate) * DT
        n += 1


class _Rate:
    def __init__(self, rate: float):
        self.rate = float(rate)
        self.count = 0
        self._next = 0

    def due(self, i: int) -> bool:
        if i != self._next:
            return False
        self.count += 1
        self._next = tick_step(self.count, self.rate)
        return True


class Schedule:
    def __init__(self, director_rate: float = 30.0, planner_period: float = 0.1, fps: float | None = None):
        self._director = _Rate(director_rate)
        self.planner_every = int(round(planner_period / DT)) or 100
        self._frames = _Rate(fps) if fps else None

    def director(self, i: int) -> bool:
        return self._director.due(i)

    def planner(self, i: int) -> bool:
        return i % self.planner_every == 0

    def frame(self, i: int) -> bool:
        return self._frames is not None and self._frames.due(i)

    @property
    def frames(self) -> int:
        """Video frames scheduled so far."""
        return 0 if self._frames is None else self._frames.count
