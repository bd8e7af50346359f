"""Scripted cue timelines: tick a tree with no robot and no camera.

A cue script is a small YAML file of spans and events::

    rate: 10                 # ticks per second (default 10)
    duration: 12s            # default: 2 s after the last span ends
    always: [hands_visible, head_visible]
    cues:
      - {flag: raise_hand, from: 1s, to: 2.5s}          # on during [from, to)
      - {flag: [point, point_right], from: 4s, to: 6s,
         points: {pointing_focus: [1.1, -0.2, 0.05]}}  # positions while the span lasts
      - {flag: speech_tight, at: 7s}                   # an event: on for 0.3 s
      - {hide: [hands_mid], from: 9s, to: 11s}         # points missing (subject lost)
      - {planner: infeasible, from: 10s, to: 10.5s}    # planner feedback
    points: {hands_mid: [1.4, 0.0, 0.15]}              # change the default pose
    values: {hands_spread: 0.2}

Points and values not given take a standing instructor's pose at the table, so every
bundled shot has a subject::

    script = CueScript.load("tests/data/cues/raise.yaml")
    for t in script.times():
        out = director.tick(script.cues_at(t), script.feedback_at(t))
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..cues.cueset import FLAGS, POINTS, VALUES, Cues
from ..errors import Location, Problems, did_you_mean
from ..yamlsrc import LocDict, LocList, load_yaml
from .context import PlannerFeedback
from .language import parse_duration

#: points present only while a hand points (unless a span gives them)
POINTING_POINTS = ("pointing_focus", "pointing_tip", "pointing_aim")
EVENT_LENGTH = 0.3  # s an 'at:' event stays on (like the detectors' event flags)

DEFAULT_POINTS = {
    "head": (1.75, 0.0, 1.60), "eyes": (1.73, 0.0, 1.55), "torso": (1.75, 0.0, 1.20),
    "hands_mid": (1.40, 0.0, 0.15), "fingertip_left": (1.40, 0.15, 0.15),
    "fingertip_right": (1.40, -0.15, 0.15), "fingertip_mid": (1.40, 0.0, 0.15),
    "pointing_tip": (1.35, -0.15, 0.12), "pointing_focus": (1.25, -0.15, 0.08),
    "pointing_aim": (1.25, -0.15, 0.08),
}
DEFAULT_VALUES: dict[str, Any] = {
    "hands_spread": 0.15, "torso_normal": (-1.0, 0.0), "sweep_direction": (0.0, 1.0), "sweep_speed": 0.0,
    "pointing_side": "right",
}


@dataclass
class Span:
    t0: float
    t1: float
    flags: tuple[str, ...] = ()
    hide: tuple[str, ...] = ()
    points: dict[str, np.ndarray] = field(default_factory=dict)
    values: dict[str, Any] = field(default_factory=dict)
    planner: str | None = None


@dataclass
class CueScript:
    path: str
    spans: list[Span]
    rate: float = 10.0
    duration: float = 10.0
    always: tuple[str, ...] = ()
    points: dict[str, np.ndarray] = field(default_factory=dict)
    values: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | Path) -> "CueScript":
        """Read and check a cue script; raises UserError listing every problem."""
        problems = Problems()
        script = _parse(load_yaml(path), str(path), problems)
        problems.raise_if_any()
        return script

    def times(self) -> Iterator[float]:
        n = int(round(self.duration * self.rate))
        for i in range(n + 1):
            yield i / self.rate

    def _active(self, t: float) -> list[Span]:
        return [s for s in self.spans if s.t0 - 1e-9 <= t < s.t1 - 1e-9]

    def cues_at(self, t: float) -> Cues:
        flags = {f: True for f in self.always}
        points = dict(self.points)
        values = dict(self.values)
        explicit: set[str] = set()
        for s in self._active(t):
            explicit.update(s.points)
            for f in s.flags:
                flags[f] = True
            points.update(s.points)
            values.update(s.values)
            for h in s.hide:
                points.pop(h, None)
        if "point_left" in flags or "point_right" in flags:
            flags.setdefault("point", True)
        if not flags.get("point"):
            # like the detectors: no pointing focus unless a hand points
            for name in POINTING_POINTS:
                if name not in explicit:
                    points.pop(name, None)
        if flags.get("point_left") and flags.get("point_right"):
            flags.setdefault("two_hand_point", True)
        if flags.get("two_hand_point"):
            flags.setdefault("two_hand_forming", True)
        if "raise_hand_left" in flags or "raise_hand_right" in flags:
            flags.setdefault("raise_hand", True)
        return Cues(t=t, flags=flags, points=points, values=values)

    def feedback_at(self, t: float) -> PlannerFeedback:
        for s in self._active(t):
            if s.planner == "infeasible":
                return PlannerFeedback(status="ok", infeasible=True)
            if s.planner == "fallback":
                return PlannerFeedback(status="fallback", infeasible=False)
        return PlannerFeedback()


def _names(value: Any, loc: Location, vocab: dict, what: str, problems: Problems) -> tuple[str, ...]:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list):
        problems.add(loc, f"{what}: expected a name or a list of names")
        return ()
    out = []
    for i, v in enumerate(items):
        where = items.loc_at(i) if isinstance(items, LocList) else loc
        if v not in vocab:
            problems.add(where, f"unknown {what} '{v}'{did_you_mean(str(v), vocab)}")
        else:
            out.append(v)
    return tuple(out)


def _vectors(value: Any, loc: Location, vocab: dict, what: str, problems: Problems) -> dict:
    out: dict = {}
    if not isinstance(value, LocDict):
        problems.add(loc, f"{what}: expected a mapping of name: value")
        return out
    for k, v in value.items():
        if k not in vocab:
            problems.add(value.loc_of(k), f"unknown {what[:-1]} '{k}'{did_you_mean(str(k), vocab)}")
            continue
        if isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            out[k] = np.asarray(v, float)
        elif isinstance(v, (int, float, str)) and not isinstance(v, bool):
            out[k] = v
        else:
            problems.add(value.value_loc(k), f"{k}: expected a number, a string or a list of numbers")
    return out


def _time(doc: LocDict, key: str, problems: Problems) -> float | None:
    try:
        return parse_duration(doc[key])
    except ValueError as e:
        problems.add(doc.value_loc(key), f"{key}: {e}")
        return None


def _parse(doc: Any, path: str, problems: Problems) -> CueScript:
    script = CueScript(path=path, spans=[])
    script.points = {k: np.asarray(v, float) for k, v in DEFAULT_POINTS.items()}
    script.values = {k: (np.asarray(v, float) if isinstance(v, tuple) else v) for k, v in DEFAULT_VALUES.items()}
    if not isinstance(doc, LocDict):
        problems.add(Location(path, 1, 1), "a cue script is a mapping with 'cues:'")
        return script
    allowed = ("rate", "duration", "always", "cues", "points", "values", "description")
    for k in doc:
        if k not in allowed:
            problems.add(doc.loc_of(k), f"unknown key '{k}'{did_you_mean(str(k), allowed)}")
    if "rate" in doc:
        if isinstance(doc["rate"], (int, float)) and not isinstance(doc["rate"], bool) and doc["rate"] > 0:
            script.rate = float(doc["rate"])
        else:
            problems.add(doc.value_loc("rate"), "rate: expected ticks per second (a positive number)")
    if "always" in doc:
        script.always = _names(doc["always"], doc.value_loc("always"), FLAGS, "cue", problems)
    if "points" in doc:
        script.points.update(_vectors(doc["points"], doc.value_loc("points"), POINTS, "points", problems))
    if "values" in doc:
        script.values.update(_vectors(doc["values"], doc.value_loc("values"), VALUES, "values", problems))
    items = doc.get("cues", [])
    if not isinstance(items, LocList):
        problems.add(doc.value_loc("cues"), "cues: expected a list of spans and events")
        items = []
    end = 0.0
    span_keys = ("flag", "hide", "points", "values", "planner", "from", "to", "at")
    for i, item in enumerate(items):
        loc = items.loc_at(i)
        if not isinstance(item, LocDict):
            problems.add(loc, "expected a span like {flag: point, from: 1s, to: 2s} or an event {flag: speech_tight, at: 3s}")
            continue
        for k in item:
            if k not in span_keys:
                problems.add(item.loc_of(k), f"unknown key '{k}'{did_you_mean(str(k), span_keys)}")
        if "at" in item:
            t0 = _time(item, "at", problems)
            t1 = None if t0 is None else t0 + EVENT_LENGTH
            if "from" in item or "to" in item:
                problems.add(item.loc_of("at"), "use either 'at:' (an event) or 'from:'/'to:' (a span)")
        else:
            if "from" not in item or "to" not in item:
                problems.add(loc, "a span needs 'from:' and 'to:' (or 'at:' for an event)")
                continue
            t0, t1 = _time(item, "from", problems), _time(item, "to", problems)
            if t0 is not None and t1 is not None and t1 <= t0:
                problems.add(item.value_loc("to"), "to: must be after from:")
        if t0 is None or t1 is None:
            continue
        span = Span(t0, t1)
        if "flag" in item:
            span.flags = _names(item["flag"], item.value_loc("flag"), FLAGS, "cue", problems)
        if "hide" in item:
            span.hide = _names(item["hide"], item.value_loc("hide"), POINTS, "point", problems)
        if "points" in item:
            span.points = _vectors(item["points"], item.value_loc("points"), POINTS, "points", problems)
        if "values" in item:
            span.values = _vectors(item["values"], item.value_loc("values"), VALUES, "values", problems)
        if "planner" in item:
            if item["planner"] in ("infeasible", "fallback"):
                span.planner = item["planner"]
            else:
                problems.add(item.value_loc("planner"), "planner: expected infeasible or fallback")
        script.spans.append(span)
        end = max(end, t1)
    if "duration" in doc:
        d = _time(doc, "duration", problems)
        script.duration = d if d is not None else end + 2.0
    else:
        script.duration = end + 2.0
    return script
