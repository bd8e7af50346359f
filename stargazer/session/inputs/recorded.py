"""A recorded take (``session.mcap``) as a source: its sensor frames, or its cues for an exact replay."""

from __future__ import annotations

import bisect
from pathlib import Path

from ...cues.cueset import Cues
from ...cues.state import InstructorState
from ...errors import UserError
from ..stages import InstructorSource

class LogSource(InstructorSource):
    """A recorded take (``session.mcap``): its ``/instructor`` frames, or its ``/cues``.

    ``mode="cues"`` (the default for replay) hands the director the recorded cues unchanged;
    ``mode="instructor"`` re-runs the cue detectors on the recorded sensor frames.
    """

    live = False

    def __init__(self, path: str | Path, mode: str = "cues"):
        from ..outputs.log import read_topics

        path = Path(path)
        if path.is_dir():
            path = path / "session.mcap"
        if not path.exists():
            raise UserError(f"{path}: no such session log")
        if mode not in ("cues", "instructor"):
            raise UserError(f"unknown replay stream '{mode}' (use 'cues' or 'instructor')")
        self.path = path
        self.mode = mode
        recs = read_topics(path, ["/session/meta", "/instructor", "/instructor/truth", "/cues", "/expected"])
        if not recs.get("/instructor") and not recs.get("/cues"):
            raise UserError(f"{path}: the log has no /instructor or /cues messages to replay")
        self.meta = (recs.get("/session/meta") or [{}])[0]
        self._frames = [InstructorState.from_dict(d) for d in recs.get("/instructor", [])]
        self._frame_t = [s.t for s in self._frames]
        self._truth = recs.get("/instructor/truth", [])
        self._truth_t = [float(d["t"]) for d in self._truth]
        self._cues = recs.get("/cues", [])
        self._cue_t = [float(d["t"]) for d in self._cues]
        self._exp = recs.get("/expected", [])
        self._exp_t = [float(d["t"]) for d in self._exp]
        ends = [ts[-1] for ts in (self._frame_t, self._cue_t, self._truth_t) if ts]
        self.duration = float(self.meta.get("duration") or (max(ends) if ends else 0.0))
        self.name = f"log:{path}"
        self.scenario = self.meta.get("scenario")
        self._next = 0
        self.stats: dict = {}

    @property
    def provides_cues(self) -> bool:
        return self.mode == "cues" and bool(self._cues)

    def poll(self, t: float) -> list[InstructorState]:
        i = bisect.bisect_right(self._frame_t, t + 1e-9)
        out = self._frames[self._next:i]
        self._next = max(self._next, i)
        return out

    def cues_at(self, t: float) -> Cues | None:
        i = bisect.bisect_right(self._cue_t, t + 1e-9) - 1
        return Cues.from_dict(self._cues[i]) if i >= 0 else None

    def truth(self, t: float) -> InstructorState | None:
        i = bisect.bisect_right(self._truth_t, t + 1e-9) - 1
        if i >= 0:
            return InstructorState.from_dict(self._truth[i])
        j = bisect.bisect_right(self._frame_t, t + 1e-9) - 1
        return self._frames[j] if j >= 0 else None

    def expected(self, t: float) -> str | None:
        i = bisect.bisect_right(self._exp_t, t + 1e-9) - 1
        return self._exp[i].get("shot") if i >= 0 else None
