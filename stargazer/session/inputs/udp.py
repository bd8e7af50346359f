"""Live sensors over UDP, on the session clock: each frame keeps its own arrival time."""

from __future__ import annotations

from ...cues.state import InstructorState
from ..stages import InstructorSource


class UdpSource(InstructorSource):
    """Live sensors over UDP (:class:`~stargazer.cues.udp.UdpInstructorSource`, which reads and parses them on
    its own thread); each frame's arrival stamp is mapped onto the session clock
    (:class:`~stargazer.cues.udp.SessionStamps`), so the detectors see the sensors' real rate."""

    live = True
    duration = None

    def __init__(self, duration: float | None = None, **udp_kwargs):
        from ...cues.udp import SessionStamps, UdpInstructorSource

        self.udp = UdpInstructorSource(**udp_kwargs)
        self.name = "udp"
        self.duration = duration
        self._stamps = SessionStamps(self.udp)

    @property
    def stats(self) -> dict:
        return dict(getattr(self.udp, "stats", {}) or {})

    def poll(self, t: float) -> list[InstructorState]:
        return self._stamps.map(self.udp.poll(), t)

    def rebase(self, t: float) -> None:
        self._stamps.rebase(t)

    def close(self) -> None:
        close = getattr(self.udp, "close", None)
        if close:
            close()
