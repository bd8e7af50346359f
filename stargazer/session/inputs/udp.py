"""Live sensors over UDP, on the session clock."""

from __future__ import annotations

import dataclasses
import time

from ...cues.state import InstructorState
from ..stages import InstructorSource

class UdpSource(InstructorSource):
    """Live sensors over UDP (:class:`~stargazer.cues.udp.UdpInstructorSource`), stamped with the session clock."""

    live = True
    duration = None

    def __init__(self, duration: float | None = None, **udp_kwargs):
        from ...cues.udp import UdpInstructorSource

        self.udp = UdpInstructorSource(**udp_kwargs)
        self.name = "udp"
        self.duration = duration
        self._t0 = time.monotonic()

    @property
    def stats(self) -> dict:
        return dict(getattr(self.udp, "stats", {}) or {})

    def poll(self, t: float) -> list[InstructorState]:
        return [dataclasses.replace(s, t=t) for s in self.udp.poll()]

    def close(self) -> None:
        close = getattr(self.udp, "close", None)
        if close:
            close()
