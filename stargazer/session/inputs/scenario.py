"""A bundled or user scenario, played by the simulated instructor through its sensor model."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ...cues.state import InstructorState
from ..stages import InstructorSource

class ScenarioSource(InstructorSource):
    """A bundled or user scenario played by the simulated instructor, through its sensor model."""

    live = False

    def __init__(self, scenario, seed: int = 0, sensor=None):
        from ...sim.instructor import SimulatedInstructor
        from ...sim.scenario import Scenario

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

    @property
    def scene(self):
        return getattr(self.scenario, "scene", None)

    def observe_camera(self, position) -> None:
        self.instructor.camera_position = None if position is None else position.copy()

    def sensor_model(self) -> dict | None:
        model = getattr(self.instructor, "sensor", None)
        return dataclasses.asdict(model) if model is not None and dataclasses.is_dataclass(model) else None
