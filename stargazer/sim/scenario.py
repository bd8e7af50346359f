"""Scenario scripts: a timeline of instructor actions, and the shots they should produce.

A scenario is a YAML file (format in ``stargazer/sim/SCENARIOS.md``).  Bundled scenarios are
named by their file stem::

    sc = Scenario.load("lego")                 # stargazer/sim/scenarios/lego.yaml
    sc.duration                                # seconds
    sc.expected_shot(12.0)                     # 'action' | 'instructor' | 'object' | 'truck' | 'orbit'
    sc.expected_modifiers(12.0)                # ('normal'|'tight', 'standard'|'high')
    sc.expected_intervals()                    # [(t0, t1, kind), ...] covering [0, duration]
    bundled_scenarios()                        # ['clay', 'corners', 'hmd', 'lego', 'skateboard', 'smoke']
    sc.scene.props['bricks']                   # a Prop (shape, size, colour): drawn, met by the pointing ray

Errors in a scenario file raise :class:`~stargazer.errors.UserError` located at
``file:line:col`` (all problems of a file are reported at once).

The expected shot follows the paper's behaviour: a raised hand (held 1 s) gives an instructor
shot that persists until the instructor points; pointing gives an object shot while it lasts,
a horizontal finger sweep a truck, two-hand pointing an orbit; otherwise an action shot.
Speech asks for tight framing or a high angle until a hand is hidden behind the body (reset).
Each change is expected at the moment the cue becomes recognisable (the hand's shape is a point,
or the hand is above the shoulder: :data:`RECOGNISED`), plus the documented hold or a reaction
allowance (:data:`REACTION`), not when the motion starts nor when the arm arrives.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import Location, Problems, UserError, did_you_mean
from ..workcell import WORKCELL
from ..yamlsrc import LocDict, LocList, load_yaml

SHOT_KINDS = ("action", "instructor", "object", "truck", "orbit")
FRAMINGS = ("normal", "tight")
ANGLES = ("standard", "high")
HAND_POSES = ("open", "relaxed", "grasp", "pinch", "fist", "point", "flat")
INTENTS = ("tight", "high", "normal", "none")

#: action -> (blocking, {field: (type, default)})  ``None`` default = required
_NUM = (int, float)
ACTIONS: dict[str, tuple[bool, dict[str, tuple[Any, Any]]]] = {
    "idle": (True, {"duration": (_NUM, 2.0), "pose": (str, "relaxed")}),
    "work": (True, {"duration": (_NUM, None), "region": ("target", "table"), "radius": (_NUM, 0.12),
                    "pose": (str, "grasp"), "speed": (_NUM, 0.25), "hands": (str, "both")}),
    "raise_hand": (True, {"hand": (str, "right"), "duration": (_NUM, 3.5), "reach": (_NUM, 1.2), "pose": (str, "open")}),
    "point": (True, {"hand": (str, "right"), "target": ("target", None), "duration": (_NUM, 3.5), "reach": (_NUM, 0.8),
                     "occlude": (_NUM, 0.0)}),
    "sweep": (True, {"hand": (str, "right"), "from": ("target", None), "to": ("target", None),
                     "hold": (_NUM, 1.2), "duration": (_NUM, None), "reach": (_NUM, 0.8)}),
    "present_two_hands": (True, {"target": ("target", None), "duration": (_NUM, 10.0), "reach": (_NUM, 1.0),
                                 "separation": (_NUM, 0.24)}),
    "hide_hand": (True, {"hand": (str, "left"), "duration": (_NUM, 2.2), "reach": (_NUM, 1.0)}),
    "walk_to": (True, {"position": ("target", None), "speed": (_NUM, 0.5)}),
    "say": (False, {"text": (str, None), "intent": (str, "none"), "duration": (_NUM, 0.0), "offset": (_NUM, 0.3)}),
    "turn": (False, {"yaw": (_NUM, None), "duration": (_NUM, 1.0), "offset": (_NUM, 0.0)}),
    "look_at_camera": (False, {"duration": (_NUM, 2.0), "offset": (_NUM, 0.0)}),
}
_COMMON = {"do", "t", "expect", "wait", "note"}

#: how long after a gesture is recognisable (:attr:`Action.recognised`) its cue is expected to take
#: effect (seconds)
REACTION = {"raise_hand": 1.0, "point": 0.3, "sweep": 0.5, "present_two_hands": 0.4,
            "say": 0.6, "hide_hand": 0.5, "look_at_camera": 0.6, "release": 0.4}
SPEAKING_RATE = 2.6  # words per second for ``say`` without a duration

#: the fraction of a gesture's ``reach`` after which its cue is recognisable (issue #14).  The paper
#: classifies pointing from the hand's shape (index out, the other three fingers curled; 85 %
#: confidence, then a low-pass filter), and the simulated hand's shape blends into the point over
#: the reach with minimum jerk: it is a point by the dataset's definition (``HandPose.is_pointing``)
#: from about half way (0.37-0.52 of the reach in the bundled scenarios), while the arm is still
#: on its way to the target.  A raised hand is "a hand above the shoulder for a short period (1 s)":
#: the hold counts from when the hand passes the shoulder, 0.56-0.67 of the reach.
RECOGNISED = {"point": 0.5, "sweep": 0.5, "present_two_hands": 0.5, "raise_hand": 0.6}


@dataclass
class Action:
    """One timeline entry, resolved: absolute start/end and every field with its default."""

    kind: str
    start: float
    end: float
    args: dict[str, Any]
    location: Location
    #: shot kind the paper's behaviour expects while this action runs (None: inherit)
    expect: str | None = None

    def arg(self, name: str) -> Any:
        return self.args[name]

    @property
    def blocking(self) -> bool:
        return ACTIONS[self.kind][0] or bool(self.args.get("wait"))

    @property
    def onset(self) -> float:
        """When the gesture is formed (start + reach), the physical start being ``start``."""
        return self.start + float(self.args.get("reach", 0.0))

    @property
    def recognised(self) -> float:
        """When the gesture's cue is recognisable: ``start + RECOGNISED[kind] * reach`` (the hand
        shape is a point, or the hand is above the shoulder), else :attr:`onset`."""
        if self.kind not in RECOGNISED:
            return self.onset
        return self.start + RECOGNISED[self.kind] * float(self.args.get("reach", 0.0))


@dataclass
class Scenario:
    name: str
    description: str
    actions: list[Action]
    props: dict[str, np.ndarray]
    duration: float
    seed: int = 0
    camera: np.ndarray = field(default_factory=lambda: np.array([0.55, 0.0, 0.45]))
    instructor_home: np.ndarray = field(default_factory=lambda: WORKCELL.instructor_home[:2].copy())
    path: str = "<scenario>"
    #: the props that have a shape (``props: {NAME: {at, shape, size, colour}}``): drawn by the
    #: simulator and met by the pointing ray; point-only props are places, not things
    scene: Any = None
    _intervals: list = field(default_factory=list, repr=False)
    _mod_intervals: list = field(default_factory=list, repr=False)

    # ----------------------------------------------------------------- loading
    @classmethod
    def load(cls, path_or_name: str | Path) -> "Scenario":
        """Load a scenario file, or a bundled scenario by name (``"lego"``)."""
        p = Path(path_or_name)
        if not p.suffix and not p.exists():
            names = bundled_scenarios()
            if str(path_or_name) not in names:
                raise UserError(f"unknown scenario '{path_or_name}'{did_you_mean(str(path_or_name), names)}; "
                                f"bundled: {', '.join(names)}")
            p = _bundled_dir() / f"{path_or_name}.yaml"
        doc = load_yaml(p)
        return cls.from_doc(doc, str(p), default_name=p.stem)

    @classmethod
    def from_doc(cls, doc: Any, path: str, default_name: str = "scenario") -> "Scenario":
        problems = Problems()
        top = Location(path, 1, 1)
        if not isinstance(doc, LocDict):
            raise UserError("a scenario must be a mapping with a 'timeline'", top)
        known = {"name", "description", "seed", "props", "timeline", "camera", "instructor"}
        for k in doc:
            if k not in known:
                problems.add(doc.loc_of(k), f"unknown key '{k}'{did_you_mean(str(k), known)}")
        props: dict[str, np.ndarray] = {"table": WORKCELL.table_center + np.array([0.15, 0.0, 0.03])}
        raw_props = doc.get("props", {})
        if not isinstance(raw_props, (LocDict, dict)):
            problems.add(doc.value_loc("props"), "'props' must map names to [x, y, z] points")
            raw_props = {}
        shaped: list = []
        for name, v in raw_props.items():
            if isinstance(v, (LocDict, dict)):
                prop = _prop(str(name), v, raw_props.value_loc(name), problems)
                if prop is not None:
                    shaped.append(prop)
                    props[str(name)] = prop.center.copy()
                continue
            pt = _point(v, raw_props.value_loc(name), problems, props=None)
            if pt is not None:
                props[str(name)] = pt
        camera = np.array([0.55, 0.0, 0.45])
        if "camera" in doc:
            c = _point(doc["camera"], doc.value_loc("camera"), problems, props=None)
            camera = c if c is not None else camera
        home = WORKCELL.instructor_home[:2].copy()
        if "instructor" in doc:
            ins = doc["instructor"]
            if isinstance(ins, LocDict) and "position" in ins:
                hp = _point(ins["position"], ins.value_loc("position"), problems, props=None, dims=2)
                home = hp if hp is not None else home
            else:
                problems.add(doc.value_loc("instructor"), "'instructor' must be a mapping with 'position: [x, y]'")
        seed = doc.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool):
            problems.add(doc.value_loc("seed"), "'seed' must be an integer")
            seed = 0
        timeline = doc.get("timeline")
        if not isinstance(timeline, LocList) or not timeline:
            problems.add(doc.value_loc("timeline") if "timeline" in doc else top,
                         "'timeline' must be a non-empty list of actions")
            problems.raise_if_any()
        actions: list[Action] = []
        cursor = 0.0
        stand = home.copy()
        for i, entry in enumerate(timeline):
            loc = timeline.loc_at(i)
            a = _action(entry, loc, problems, props, cursor)
            if a is None:
                continue
            if a.kind == "walk_to":
                p = a.args["position"]
                goal = p[:2].copy() if np.isnan(p[2]) else np.array([home[0], p[1]])
                a.args["goal"] = goal
                a.end = a.start + max(1.0, float(np.linalg.norm(goal - stand)) / a.args["speed"] * 1.6)
                stand = goal
            if a.blocking:
                if a.start < cursor - 1e-9:
                    problems.add(entry.value_loc("t"), f"'t: {a.start:g}' starts before the previous action ends ({cursor:g} s)")
                cursor = a.end
            actions.append(a)
        problems.raise_if_any()
        duration = max([cursor] + [a.end for a in actions])
        from ..robot.scene import Scene

        sc = cls(name=str(doc.get("name", default_name)), description=str(doc.get("description", "")),
                 actions=actions, props=props, duration=float(duration), seed=int(seed), camera=camera,
                 instructor_home=home, path=path, scene=Scene.of(shaped))
        sc._label()
        return sc

    # ------------------------------------------------------------- expectation
    def _label(self) -> None:
        """Compute the expected shot and modifier timelines (see module docstring)."""
        events: list[tuple[float, int, str, Any]] = []  # (t, order, what, value)
        for a in self.actions:
            k = a.kind
            if k == "raise_hand":
                events.append((a.recognised + REACTION["raise_hand"], 1, "subject", "instructor"))
            elif k == "point":
                events.append((a.recognised + REACTION["point"], 1, "subject", a.expect or "object"))
                events.append((a.end - a.args["reach"] * 0.5 + REACTION["release"], 0, "release", None))
            elif k == "sweep":
                events.append((a.recognised + REACTION["point"], 1, "subject", "object"))
                events.append((a.onset + a.args["hold"] + REACTION["sweep"], 1, "subject", a.expect or "truck"))
                events.append((a.end - a.args["reach"] * 0.5 + REACTION["release"], 0, "release", None))
            elif k == "present_two_hands":
                events.append((a.recognised + REACTION["present_two_hands"], 1, "subject", a.expect or "orbit"))
                events.append((a.end - a.args["reach"] * 0.5 + REACTION["release"], 0, "release", None))
            elif k == "say":
                intent = a.args["intent"]
                if intent == "tight":
                    events.append((a.end + REACTION["say"], 2, "framing", "tight"))
                elif intent == "high":
                    events.append((a.end + REACTION["say"], 2, "angle", "high"))
                elif intent == "normal":
                    events.append((a.end + REACTION["say"], 2, "framing", "normal"))
                    events.append((a.end + REACTION["say"], 2, "angle", "standard"))
            elif k == "hide_hand":
                t = a.onset + REACTION["hide_hand"]
                events.append((t, 2, "framing", "normal"))
                events.append((t, 2, "angle", "standard"))
            elif k == "look_at_camera":
                events.append((a.start + a.args["duration"] * 0.25 + REACTION["look_at_camera"], 1, "look", True))
                events.append((a.end + REACTION["release"], 0, "look", False))
            elif k == "work" and a.expect:
                events.append((a.start, 1, "subject", a.expect))
        events.sort(key=lambda e: (e[0], e[1]))
        subject, framing, angle, looking = "action", "normal", "standard", False
        t_prev = 0.0
        shots: list[list] = []
        mods: list[list] = []

        def emit(t1: float) -> None:
            t0 = max(0.0, t_prev)
            t1 = min(self.duration, t1)
            if t1 <= t0:
                return
            kind = "instructor" if looking else subject
            for lst, val in ((shots, kind), (mods, (framing, angle))):
                if lst and lst[-1][2] == val and abs(lst[-1][1] - t0) < 1e-9:
                    lst[-1][1] = t1
                else:
                    lst.append([t0, t1, val])

        for t, _, what, val in events:
            emit(t)
            t_prev = max(t_prev, min(t, self.duration))
            if what == "subject":
                subject = val
            elif what == "release":
                if subject in ("object", "truck", "orbit"):
                    subject = "action"
            elif what == "framing":
                framing = val
            elif what == "angle":
                angle = val
            elif what == "look":
                looking = val
        emit(self.duration)
        self._intervals = [tuple(x) for x in shots]
        self._mod_intervals = [tuple(x) for x in mods]

    def expected_intervals(self) -> list[tuple[float, float, str]]:
        """Consecutive ``(t0, t1, kind)`` intervals covering ``[0, duration]``."""
        return list(self._intervals)

    def expected_modifier_intervals(self) -> list[tuple[float, float, tuple[str, str]]]:
        """Consecutive ``(t0, t1, (framing, angle))`` intervals covering ``[0, duration]``."""
        return list(self._mod_intervals)

    def expected_shot(self, t: float) -> str:
        """Shot kind the paper's behaviour expects at session time ``t``."""
        return _lookup(self._intervals, t, "action")

    def expected_modifiers(self, t: float) -> tuple[str, str]:
        """``(framing, angle)`` expected at ``t``."""
        return _lookup(self._mod_intervals, t, ("normal", "standard"))

    def shot_fractions(self) -> dict[str, float]:
        """Fraction of the duration spent in each expected shot kind."""
        out = {k: 0.0 for k in SHOT_KINDS}
        for t0, t1, k in self._intervals:
            out[k] += (t1 - t0) / self.duration
        return out

    def actions_of(self, kind: str) -> list[Action]:
        return [a for a in self.actions if a.kind == kind]

    def utterances(self) -> list[tuple[float, float, str, str]]:
        """``(start, end, text, intent)`` of every ``say``."""
        return [(a.start, a.end, a.args["text"], a.args["intent"]) for a in self.actions if a.kind == "say"]


def _lookup(intervals, t, default):
    for t0, t1, v in intervals:
        if t0 <= t < t1:
            return v
    if intervals and t >= intervals[-1][1]:
        return intervals[-1][2]
    return default


def _point(v, loc, problems, props, dims=3):
    """Parse ``[x, y, z]`` (or a prop name when ``props`` is given)."""
    if isinstance(v, str) and props is not None:
        if v in props:
            return props[v].copy()
        problems.add(loc, f"unknown prop '{v}'{did_you_mean(v, props)}; props: {', '.join(sorted(props))}")
        return None
    if props is not None and isinstance(v, list) and len(v) == 2:
        v = list(v) + [None]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v[:2]) and all(np.isfinite(v[:2])):
            return np.array([v[0], v[1], np.nan])  # z unknown: a ground-plane position
        v = v[:2]
    if (isinstance(v, list) and len(v) == dims and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
            and all(np.isfinite(v))):
        return np.asarray(v, float)
    what = "a prop name or " if props is not None else ""
    problems.add(loc, f"expected {what}a list of {dims} numbers, got {v!r}")
    return None


def _known(value, choices, what: str, loc, problems) -> bool:
    """True when ``value`` is one of ``choices``; else a located 'unknown WHAT' problem."""
    if value in choices:
        return True
    problems.add(loc, f"unknown {what} '{value}'{did_you_mean(str(value), choices)}; {what}s: {', '.join(choices)}")
    return False


#: colour names a prop may use (RGB, 0..1)
COLOURS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.12, 0.1), "green": (0.15, 0.6, 0.2), "blue": (0.15, 0.3, 0.85), "yellow": (0.95, 0.8, 0.1),
    "orange": (0.95, 0.5, 0.1), "white": (0.93, 0.93, 0.93), "black": (0.08, 0.08, 0.08), "grey": (0.5, 0.5, 0.52),
    "brown": (0.5, 0.33, 0.2), "wood": (0.72, 0.55, 0.35), "purple": (0.5, 0.2, 0.65), "pink": (0.95, 0.55, 0.7),
}
_PROP_FIELDS = ("at", "shape", "size", "colour")


def _prop(name: str, v, loc, problems):
    """``{at: [x, y] | [x, y, z], shape: box|cylinder|sphere, size: [...] m, colour: NAME | [r, g, b]}``."""
    from ..robot.scene import SHAPE_SIZES, SHAPES, Prop

    ok = True
    for k in v:
        if k not in _PROP_FIELDS:
            problems.add(v.loc_of(k), f"unknown prop field '{k}'{did_you_mean(str(k), _PROP_FIELDS)}; "
                         f"fields: {', '.join(_PROP_FIELDS)}")
            ok = False
    for k in ("at", "shape", "size"):
        if k not in v:
            problems.add(loc, f"prop '{name}' needs '{k}'")
            ok = False
    if not ok:
        return None
    shape = v["shape"]
    if not _known(shape, SHAPES, "shape", v.value_loc("shape"), problems):
        return None
    at = v["at"]
    dims = 2 if isinstance(at, list) and len(at) == 2 else 3
    xyz = _point(at, v.value_loc("at"), problems, props=None, dims=dims)
    size = v["size"]
    n = SHAPE_SIZES[shape]
    what = {"box": "[x, y, z]", "cylinder": "[diameter, height]", "sphere": "[diameter]"}[shape]
    if not (isinstance(size, list) and len(size) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                               and np.isfinite(x) and x > 0 for x in size)):
        problems.add(v.value_loc("size"), f"a {shape}'s 'size' is {what}: {n} positive numbers (m), got {size!r}")
        return None
    colour = v.get("colour", "grey")
    if isinstance(colour, str):
        if colour not in COLOURS:
            problems.add(v.value_loc("colour"), f"unknown colour {colour!r}{did_you_mean(colour, COLOURS)}; "
                         f"use one of {', '.join(COLOURS)} or [r, g, b] in 0..1")
            return None
        rgb = COLOURS[colour]
    elif (isinstance(colour, list) and len(colour) == 3
          and all(isinstance(x, (int, float)) and not isinstance(x, bool) and 0 <= x <= 1 for x in colour)):
        rgb = tuple(float(x) for x in colour)
    else:
        problems.add(v.value_loc("colour"), f"'colour' must be a colour name or [r, g, b] in 0..1, got {colour!r}")
        return None
    if xyz is None:
        return None
    prop = Prop.on_table(name, shape, tuple(float(x) for x in size), xyz[:2], (*rgb, 1.0))
    if dims == 3:
        prop = Prop(name, shape, prop.size, np.asarray(xyz, float), prop.rgba)
    return prop


def _action(entry, loc, problems, props, cursor) -> Action | None:
    if not isinstance(entry, LocDict) or "do" not in entry:
        problems.add(loc, "each timeline entry must be a mapping with 'do: ACTION'")
        return None
    kind = entry["do"]
    if not _known(kind, ACTIONS, "action", entry.value_loc("do"), problems):
        return None
    blocking, spec = ACTIONS[kind]
    ok = True
    args: dict[str, Any] = {}
    for k in entry:
        if k not in spec and k not in _COMMON:
            problems.add(entry.loc_of(k), f"unknown field '{k}' for '{kind}'{did_you_mean(str(k), list(spec) + list(_COMMON))}")
            ok = False
    for name, (typ, default) in spec.items():
        if name not in entry:
            if default is None:
                problems.add(loc, f"'{kind}' needs '{name}'")
                ok = False
            args[name] = props[default].copy() if typ == "target" and isinstance(default, str) else default
            continue
        v, vloc = entry[name], entry.value_loc(name)
        if typ == "target":
            pt = _point(v, vloc, problems, props)
            ok &= pt is not None
            if pt is not None and np.isnan(pt[2]) and kind != "walk_to":
                pt[2] = WORKCELL.table_z + 0.03
            args[name] = pt
        elif typ is str:
            if not isinstance(v, str):
                problems.add(vloc, f"'{name}' must be text, got {v!r}")
                ok = False
            args[name] = v
        else:
            if isinstance(v, bool) or not isinstance(v, typ) or not np.isfinite(v) or (v < 0 and name != "yaw"):
                problems.add(vloc, f"'{name}' must be a {'' if name == 'yaw' else 'non-negative '}number, got {v!r}")
                ok = False
            elif name in ("duration", "speed") and v == 0 and kind not in ("say",):
                problems.add(vloc, f"'{name}' must be positive")
                ok = False
            args[name] = v
        if name == "hand" and isinstance(v, str) and v not in ("left", "right"):
            problems.add(vloc, f"'hand' must be 'left' or 'right'{did_you_mean(v, ['left', 'right'])}")
            ok = False
        if name == "hands" and isinstance(v, str) and v not in ("both", "left", "right"):
            problems.add(vloc, "'hands' must be 'both', 'left' or 'right'")
            ok = False
        if name == "pose" and isinstance(v, str) and v not in HAND_POSES:
            problems.add(vloc, f"unknown hand pose '{v}'{did_you_mean(v, HAND_POSES)}; poses: {', '.join(HAND_POSES)}")
            ok = False
        if name == "intent" and isinstance(v, str) and v not in INTENTS:
            problems.add(vloc, f"unknown intent '{v}'{did_you_mean(v, INTENTS)}; intents: {', '.join(INTENTS)}")
            ok = False
    if kind == "turn" and ok and abs(args["yaw"]) > 60:
        problems.add(entry.value_loc("yaw"), "'yaw' beyond +-60 degrees turns the instructor away from the bench")
        ok = False
    expect = entry.get("expect")
    if expect is not None and expect not in SHOT_KINDS:
        problems.add(entry.value_loc("expect"), f"unknown shot kind '{expect}'{did_you_mean(str(expect), SHOT_KINDS)}")
        ok = False
    wait = entry.get("wait", False)
    if not isinstance(wait, bool):
        problems.add(entry.value_loc("wait"), "'wait' must be true or false")
        ok = False
    if "t" in entry:
        t = entry["t"]
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not np.isfinite(t) or t < 0:
            problems.add(entry.value_loc("t"), f"'t' must be a non-negative number of seconds, got {t!r}")
            return None
        start = float(t)
    else:
        start = cursor + (float(args.get("offset", 0.0) or 0.0) if not blocking else 0.0)
    if not ok:
        return None
    args["wait"] = wait
    if kind == "say" and not args["duration"]:
        args["duration"] = max(0.8, len(args["text"].split()) / SPEAKING_RATE)
    if kind == "sweep":
        dist = float(np.linalg.norm(args["to"] - args["from"]))
        args["sweep_time"] = float(args["duration"])
        dur = args["reach"] + args["hold"] + args["duration"] + args["reach"] * 0.8
        if dist / max(args["duration"], 1e-6) > 0.6:
            problems.add(entry.value_loc("duration"), f"sweep of {dist:.2f} m in {args['duration']:g} s is faster than a hand moves (0.6 m/s)")
            return None
    elif kind == "walk_to":
        dur = 1.0  # replaced by the caller, which knows where the instructor stands
    else:
        dur = float(args["duration"])
    return Action(kind=kind, start=start, end=start + dur, args=args, location=loc, expect=expect)


def _bundled_dir() -> Path:
    return Path(str(resources.files("stargazer.sim") / "scenarios"))


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``stargazer/sim/scenarios``."""
    d = _bundled_dir()
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []
