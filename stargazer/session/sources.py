"""Where a session's instructor frames come from: a scenario, UDP sensors, or a recorded log.

Every source answers the same three questions on the session clock::

    src = ScenarioSource("lego", seed=0)     # or UdpSource(), or LogSource("out/session.mcap")
    src.poll(t)        # sensor frames (InstructorState) that arrived up to t, oldest first
    src.truth(t)       # the noise-free instructor at t (poses the simulator's avatar), or None
    src.expected(t)    # the shot kind the scenario expects at t, or None
    src.duration       # seconds, or None for a live source that runs until stopped

A :class:`LogSource` in ``"cues"`` mode also hands back the recorded :class:`~stargazer.cues.
cueset.Cues` (``src.cues_at(t)``), so a replay feeds the director exactly the cues of the take.
"""

from __future__ import annotations

import bisect
import dataclasses
import time
from pathlib import Path
from typing import Protocol, runtime_checkable

from ..cues.cueset import Cues
from ..cues.state import InstructorState
from ..errors import UserError


@runtime_checkable
class CueSource(Protocol):
    name: str
    duration: float | None
    #: True when the source follows the wall clock (the session must run in real time)
    live: bool

    def poll(self, t: float) -> list[InstructorState]: ...

    def truth(self, t: float) -> InstructorState | None: ...

    def expected(self, t: float) -> str | None: ...

    def close(self) -> None: ...


class ScenarioSource:
    """A bundled or user scenario played by the simulated instructor, through its sensor model."""

    live = False

    def __init__(self, scenario, seed: int = 0, sensor=None):
        from ..sim.instructor import SimulatedInstructor
        from ..sim.scenario import Scenario

        self.scenario = scenario if not isinstance(scenario, (str, Path)) else Scenario.load(scenario)
        kwargs = {"seed": seed}
        if sensor is not None:
            kwargs["sensor"] = sensor
        self.instructor = SimulatedInstructor(self.scenario, **kwargs)
        self.name = str(getattr(self.scenario, "name", None) or scenario)
        self.duration = float(self.scenario.duration)
        self.stats: dict = {}

    def poll(self, t: float) -> list[InstructorState]:
        return list(self.instructor.sense(t))

    def truth(self, t: float) -> InstructorState | None:
        return self.instructor.truth(t)

    def expected(self, t: float) -> str | None:
        return self.scenario.expected_shot(t)

    def close(self) -> None:
        pass


class UdpSource:
    """Live sensors over UDP (:class:`~stargazer.cues.udp.UdpInstructorSource`), stamped with the session clock."""

    live = True
    duration = None

    def __init__(self, duration: float | None = None, **udp_kwargs):
        from ..cues.udp import UdpInstructorSource

        self.udp = UdpInstructorSource(**udp_kwargs)
        self.name = "udp"
        self.duration = duration
        self._t0 = time.monotonic()

    @property
    def stats(self) -> dict:
        return dict(getattr(self.udp, "stats", {}) or {})

    def poll(self, t: float) -> list[InstructorState]:
        return [dataclasses.replace(s, t=t) for s in self.udp.poll()]

    def truth(self, t: float) -> InstructorState | None:
        return None

    def expected(self, t: float) -> str | None:
        return None

    def close(self) -> None:
        close = getattr(self.udp, "close", None)
        if close:
            close()


class LogSource:
    """A recorded take (``session.mcap``): its ``/instructor`` frames, or its ``/cues``.

    ``mode="cues"`` (the default for replay) hands the director the recorded cues unchanged;
    ``mode="instructor"`` re-runs the cue detectors on the recorded sensor frames.
    """

    live = False

    def __init__(self, path: str | Path, mode: str = "cues"):
        from .log import read_topics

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

    def close(self) -> None:
        pass


def open_source(spec: str | None, scenario: str | None, seed: int = 0, duration: float | None = None, sensor=None,
                **udp) -> CueSource:
    """The source a ``--source`` argument names: ``scenario`` (default), ``udp``, ``log:PATH``."""
    spec = spec or "scenario"
    if spec == "scenario":
        if not scenario:
            raise UserError("a scenario is needed (--scenario NAME|FILE), or pick --source udp|log:PATH")
        return ScenarioSource(scenario, seed=seed, sensor=sensor)
    if spec == "udp":
        return UdpSource(duration=duration, **udp)
    if spec.startswith("log:"):
        return LogSource(spec[4:], mode="instructor")
    raise UserError(f"unknown cue source '{spec}' (use scenario, udp or log:PATH)")
