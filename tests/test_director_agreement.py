"""Agreement of the default director with the expected shots on pieces of the `corners` scenario (#14).

Each piece is a run of consecutive actions cut from ``stargazer/sim/scenarios/corners.yaml`` (its
props and seed kept), played by the simulated instructor through its sensor model, the cue
detectors and the director at the session's 30 Hz, off the wall clock as in ``--fast`` (no planner
and no robot: the camera stays where the scenario says, and the instructor looks at it there).
Deterministic, a few seconds each.  ``stargazer bench session`` scores the whole takes.
"""

from __future__ import annotations

import bisect
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from stargazer.cues.cueset import Cues
from stargazer.cues.detectors import CueDetector
from stargazer.director.director import Director
from stargazer.session.inputs.scenario import ScenarioSource
from stargazer.shots.library import ShotLibrary
from stargazer.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "stargazer" / "sim" / "scenarios"
RATE = 30.0


def piece(tmp_path: Path, first: int, last: int, durations: dict[int, float] | None = None,
          scenario: str = "corners") -> Scenario:
    """Timeline entries ``first..last`` (inclusive, 0-based) of a bundled scenario; ``durations``
    shortens some of them."""
    doc = yaml.safe_load((SCENARIOS / f"{scenario}.yaml").read_text())
    timeline = [dict(a) for a in doc["timeline"][first:last + 1]]
    for i, d in (durations or {}).items():
        timeline[i - first]["duration"] = d
    p = tmp_path / f"{scenario}-{first}-{last}.yaml"
    p.write_text(yaml.safe_dump({"name": p.stem, "seed": doc["seed"], "props": doc["props"], "timeline": timeline}))
    return Scenario.load(p)


@dataclasses.dataclass
class Take:
    scenario: Scenario
    shots: list[tuple[float, str]]      # (t, kind) at each change of shot kind
    duration: float

    def kind(self, t: float) -> str:
        return self.shots[bisect.bisect_right([s[0] for s in self.shots], t) - 1][1]

    def agreement(self) -> float:
        grid = np.arange(0.0, self.duration, 0.01)
        return float(np.mean([self.kind(t) == self.scenario.expected_shot(t) for t in grid]))

    def intervals(self, kind: str) -> list[tuple[float, float]]:
        ends = [s[0] for s in self.shots[1:]] + [self.duration]
        return [(t0, t1) for (t0, k), t1 in zip(self.shots, ends) if k == kind]

    def expected(self, kind: str) -> list[tuple[float, float]]:
        return [(t0, t1) for t0, t1, k in self.scenario.expected_intervals() if k == kind]


def direct(scenario: Scenario, tree: Path = ROOT / "trees" / "stargazer.yaml") -> Take:
    src = ScenarioSource(scenario, seed=0)
    det = CueDetector(scene=src.scene)
    d = Director.load(tree, ShotLibrary.load())
    cues, shots = None, []
    try:
        for i in range(int(round(scenario.duration * RATE))):
            t = i / RATE
            for f in src.poll(t):
                cues = det.update(f)
            out = d.tick(Cues(t=t) if cues is None else dataclasses.replace(cues, t=t))
            if not shots or shots[-1][1] != out.kind:
                shots.append((t, out.kind))
    finally:
        d.close()
    return Take(scenario, shots, scenario.duration)


@pytest.fixture(scope="module")
def look_and_show(tmp_path_factory):
    """The occluded point at the bulb, the look at the camera while working, the 6 s presentation."""
    return direct(piece(tmp_path_factory.mktemp("look"), 7, 11, durations={11: 2.5}))


def test_a_look_at_the_camera_gives_the_instructor_shot_while_it_lasts(look_and_show):
    (e0, e1), = look_and_show.expected("instructor")
    (a0, a1), = look_and_show.intervals("instructor")
    # 1 s of looking (the detector's 0.25 s and the tree's 0.75 s) after the head has turned
    assert e0 - 0.1 <= a0 <= e0 + 0.35, (a0, e0)
    # the shot ends 0.25 s after the look (it used to outlive it by the instructor shot's 2 s dwell)
    assert e1 - 0.1 <= a1 <= e1 + 0.3, (a1, e1)


def test_a_short_presentation_orbits_while_the_hands_present(look_and_show):
    (e0, e1), = look_and_show.expected("orbit")
    (a0, a1), = look_and_show.intervals("orbit")
    assert e0 - 0.1 <= a0 <= e0 + 0.3, (a0, e0)
    assert e1 <= a1 <= e1 + 0.6, (a1, e1)  # the hands' release takes ~0.3 s to detect, 0.25 s debounce


def test_the_occluded_point_is_one_object_shot_from_its_recognised_start(look_and_show):
    (e0, e1), = look_and_show.expected("object")
    (a0, a1), = look_and_show.intervals("object")[:1]
    assert abs(a0 - e0) <= 0.15, (a0, e0)   # the shape is a point from half the reach, then 6 frames
    assert e1 <= a1 <= e1 + 0.3, (a1, e1)


def test_agreement_on_the_look_and_the_presentation(look_and_show):
    # 7 shot changes in 22 s, each costing its detection latency (0.93 here; 0.85 before #14's fix,
    # when the look's shot outlived it by 0.7 s and the expectation waited for the arm to arrive)
    assert look_and_show.agreement() >= 0.92


def test_no_object_shot_walking_back_to_the_bench_or_turning(tmp_path):
    """The issue's false object shots: right after walking back to the bench, and in a 45 deg turn."""
    sc = piece(tmp_path, 12, 18, durations={15: 4.0, 17: 5.0})
    assert [a.kind for a in sc.actions] == ["walk_to", "idle", "walk_to", "work", "turn", "work", "turn"]
    take = direct(sc)
    assert {k for _, k in take.shots} <= {"hold", "action"}, take.shots
    assert take.agreement() >= 0.99
