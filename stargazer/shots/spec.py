"""Parse and check shot files and modifier files, reporting every problem with its place.

Parsing never stops at the first problem: each one is added to a
:class:`~stargazer.errors.Problems` as ``file:line:col: message`` and parsing goes on, so
``stargazer tree check`` can print them all in one pass::

    problems = Problems()
    doc = load_yaml("shots/action.yaml")
    shot = parse_shot(doc, "action", problems)     # None if the file has errors
    problems.lines()  # ['shots/action.yaml:4:3: unknown field 'framming' in shot (did you mean 'framing'?)']

The fields are documented in ``stargazer/shots/SHOTS.md``.
"""

from __future__ import annotations

import math
import re
from typing import Any, Callable

from ..cues.cueset import POINTS, VALUES
from ..errors import Location, Problems, did_you_mean
from ..yamlsrc import LocDict, LocList
from .shot import (
    FREE, IDENTITY, KINDS, MOVEMENTS, ORIENTATION_RULES, WEIGHT_NAMES, Modifier, OrbitParams,
    OrientationSpec, Shot, SizeSpec, SubjectSpec,
)
from .units import UnitError, parse_angle, parse_duration, parse_length, parse_number, parse_zoom, type_name

SHOT_FIELDS = ("name", "kind", "description", "subject", "framing", "pitch", "orientation", "zoom",
               "movement", "weights", "min_dwell", "keepouts", "modifiers")
SUBJECT_FIELDS = ("point", "prop", "offset", "size", "fallback", "predict")
SIZE_FIELDS = ("value", "scale", "default", "min", "max")
FRAMING_FIELDS = ("fraction", "distance", "place")
ORIENTATION_FIELDS = ("rule", "rotate", "direction")
ORBIT_FIELDS = ("radius", "pitch", "arc", "duration", "direction")
MODIFIER_FIELDS = ("axis", "description", "zoom", "pitch", "weights", "weight_scale", "distance_scale")
OVERRIDE_FIELDS = tuple(f for f in MODIFIER_FIELDS if f != "axis")
MODFILE_FIELDS = ("modifiers", "safe")
SAFE_FIELDS = ("distance_scale", "min_distance", "max_distance", "weights")
PLACES = {"center": (0.5, 0.5), "upper_third": (0.5, 1.0 / 3.0), "lower_third": (0.5, 2.0 / 3.0)}
AXES = tuple(IDENTITY)
NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
MAX_ZOOM = 10.0


def suggest(word: str, choices) -> str:
    """`` (did you mean 'x'?)`` for a close choice, else `` (choose a, b, c)``."""
    return did_you_mean(word, choices) or f" (choose {', '.join(choices)})"


class _Bad(Exception):
    """Internal: the problem was already reported; abandon this value."""


class Reader:
    """Reports problems for one file; ``path`` prefixes field names in messages."""

    def __init__(self, problems: Problems):
        self.problems = problems
        self.ok = True

    def error(self, loc: Location, message: str) -> None:
        self.ok = False
        self.problems.add(loc, message)

    # -- structure ----------------------------------------------------------------
    def mapping(self, value: Any, loc: Location, field: str) -> LocDict:
        if not isinstance(value, LocDict):
            self.error(loc, f"{field}: expected a mapping, got {type_name(value)}")
            raise _Bad
        return value

    def fields(self, doc: LocDict, allowed: tuple[str, ...], where: str) -> None:
        for key in doc:
            if key not in allowed:
                self.error(doc.loc_of(key), f"unknown field '{key}' in {where}{did_you_mean(str(key), allowed)}")

    def get(self, doc: LocDict, key: str, parse: Callable[[Any, Location, str], Any], field: str, default: Any = None) -> Any:
        """Parse ``doc[key]`` with ``parse(value, loc, field)``; on a problem return ``default``."""
        if key not in doc:
            return default
        try:
            return parse(doc[key], doc.value_loc(key), field)
        except _Bad:
            return default

    def unit(self, fn: Callable[[Any, str], float], value: Any, loc: Location, field: str) -> float:
        try:
            return fn(value, field)
        except UnitError as err:
            self.error(loc, str(err))
            raise _Bad from None

    def check(self, cond: bool, loc: Location, message: str) -> None:
        if not cond:
            self.error(loc, message)
            raise _Bad

    def text(self, value: Any, loc: Location, field: str) -> str:
        if not isinstance(value, str):
            self.error(loc, f"{field}: expected text, got {type_name(value)}")
            raise _Bad
        return value

    def choice(self, value: Any, loc: Location, field: str, choices, what: str) -> str:
        if not isinstance(value, str):
            self.error(loc, f"{field}: expected one of {', '.join(choices)}, got {type_name(value)}")
            raise _Bad
        if value not in choices:
            self.error(loc, f"{field}: unknown {what} '{value}'{suggest(value, choices)}")
            raise _Bad
        return value

    def vector(self, value: Any, loc: Location, field: str, n: int, fn, what: str) -> tuple:
        if not isinstance(value, LocList):
            self.error(loc, f"{field}: expected {what}, got {type_name(value)}")
            raise _Bad
        if len(value) != n:
            self.error(loc, f"{field}: expected {what}, got {len(value)} value{'s' if len(value) != 1 else ''}")
            raise _Bad
        out, bad = [], False
        for i, item in enumerate(value):
            try:
                out.append(self.unit(fn, item, value.loc_at(i), f"{field}[{i}]"))
            except _Bad:
                bad = True
        if bad:
            raise _Bad
        return tuple(out)

    # -- shared field types -----------------------------------------------------------
    def weights(self, value: Any, loc: Location, field: str) -> dict[str, float]:
        doc = self.mapping(value, loc, field)
        self.fields(doc, WEIGHT_NAMES, field)
        out = {}
        for k in WEIGHT_NAMES:
            w = self.get(doc, k, lambda v, l, f: self.unit(parse_number, v, l, f), f"{field}.{k}")
            if w is None:
                continue
            if w < 0:
                self.error(doc.value_loc(k), f"{field}.{k}: a weight cannot be negative (got {w:g})")
                continue
            out[k] = w
        return out

    def pitch(self, value: Any, loc: Location, field: str) -> Any:
        if value == "free":
            return FREE
        p = self.unit(parse_angle, value, loc, field)
        self.check(-math.pi / 2 - 1e-9 <= p <= math.pi / 2 + 1e-9, loc,
                   f"{field}: must be between -90 deg (looking up) and 90 deg (straight down), got {math.degrees(p):g} deg")
        return p

    def zoom(self, value: Any, loc: Location, field: str) -> float:
        z = self.unit(parse_zoom, value, loc, field)
        self.check(1.0 <= z <= MAX_ZOOM, loc, f"{field}: must be between 1x and {MAX_ZOOM:g}x, got {z:g}x")
        return z

    def positive_length(self, value: Any, loc: Location, field: str) -> float:
        d = self.unit(parse_length, value, loc, field)
        self.check(d > 0, loc, f"{field}: must be greater than 0 m, got {d:g} m")
        return d

    def positive_number(self, value: Any, loc: Location, field: str) -> float:
        x = self.unit(parse_number, value, loc, field)
        self.check(x > 0, loc, f"{field}: must be greater than 0, got {x:g}")
        return x


# ---------------------------------------------------------------------------- shots
def parse_shot(doc: Any, stem: str, problems: Problems, file_loc: Location | None = None) -> Shot | None:
    """Parse one shot document; returns None (with problems added) if anything is wrong."""
    r = Reader(problems)
    loc0 = file_loc or Location("<shot>", 1, 1)
    try:
        doc = r.mapping(doc, getattr(doc, "location", loc0), "shot file")
    except _Bad:
        return None
    r.fields(doc, SHOT_FIELDS, "shot")
    for req in ("kind", "subject"):
        if req not in doc:
            r.error(doc.location, f"missing required field '{req}' (choose {_hint(req)})")

    name = r.get(doc, "name", _name(r, "shot name"), "name", stem)
    kind = r.get(doc, "kind", lambda v, l, f: r.choice(v, l, f, tuple(KINDS), "shot kind"), "kind", "custom")
    description = r.get(doc, "description", r.text, "description", "")
    subject = r.get(doc, "subject", lambda v, l, f: _subject(r, v, l, f), "subject")
    fraction, distance, target = r.get(doc, "framing", lambda v, l, f: _framing(r, v, l, f), "framing",
                                       (0.5, None, (0.5, 0.5)))
    pitch = r.get(doc, "pitch", r.pitch, "pitch", FREE)
    orientation = r.get(doc, "orientation", lambda v, l, f: _orientation(r, v, l, f), "orientation", OrientationSpec())
    zoom = r.get(doc, "zoom", r.zoom, "zoom", 1.0)
    movement, orbit = r.get(doc, "movement", lambda v, l, f: _movement(r, v, l, f), "movement", ("track", None))
    weights = r.get(doc, "weights", r.weights, "weights", {})
    min_dwell = r.get(doc, "min_dwell", lambda v, l, f: _nonneg_duration(r, v, l, f), "min_dwell", 0.0)
    keepouts = r.get(doc, "keepouts", lambda v, l, f: _keepouts(r, v, l, f), "keepouts", dict(DEFAULT_KEEPOUTS))
    overrides = r.get(doc, "modifiers", lambda v, l, f: _overrides(r, v, l, f), "modifiers", {})

    if not r.ok or subject is None:
        return None
    # weights a user left out follow from the rules they did give
    weights = dict(weights)
    weights.setdefault("smooth", DEFAULT_SMOOTH)
    weights.setdefault("pitch", 0.0 if pitch is FREE else 1.0)
    weights.setdefault("orientation", 0.0 if orientation.rule == "free" else 0.5)
    return Shot(
        name=name, kind=kind, subject=subject, description=description,
        fraction=fraction, distance=distance, image_target=target,
        pitch=None if pitch is FREE else float(pitch), orientation=orientation, zoom=zoom,
        movement=movement, orbit=orbit, weights=weights, min_dwell=min_dwell, keepouts=keepouts,
        overrides=overrides, location=doc.location,
        override_locations={k: doc["modifiers"].loc_of(k) for k in overrides},
    )


#: smoothness weight of a shot that gives none (the prototype's w_s; the paper printed 1.0)
DEFAULT_SMOOTH = 2.0
#: keep-out spheres around the instructor unless a shot says otherwise (cue point -> radius, m)
DEFAULT_KEEPOUTS = {"head": 0.25, "torso": 0.3}


def _hint(field: str) -> str:
    if field == "kind":
        return "one of " + ", ".join(KINDS)
    return "a cue point such as 'hands_mid', a fixed point [x, y, z] or {prop: NAME}"


def _name(r: Reader, what: str):
    def parse(value: Any, loc: Location, field: str) -> str:
        s = r.text(value, loc, field)
        r.check(bool(NAME_RE.match(s)), loc,
                f"{field}: '{s}' is not a valid {what} (letters, digits, '_' and '-', starting with a letter)")
        return s
    return parse


def _nonneg_duration(r: Reader, value: Any, loc: Location, field: str) -> float:
    d = r.unit(parse_duration, value, loc, field)
    r.check(d >= 0, loc, f"{field}: cannot be negative, got {d:g} s")
    return d


def _point_name(r: Reader, value: Any, loc: Location, field: str) -> str:
    if not isinstance(value, str):
        r.error(loc, f"{field}: expected a cue point name, got {type_name(value)}")
        raise _Bad
    if value not in POINTS:
        r.error(loc, f"{field}: unknown cue point '{value}'{suggest(value, POINTS)}")
        raise _Bad
    return value


def _xyz(r: Reader, value: Any, loc: Location, field: str) -> tuple:
    return r.vector(value, loc, field, 3, parse_length, "a fixed point [x, y, z]")


def _subject(r: Reader, value: Any, loc: Location, field: str) -> SubjectSpec | None:
    if isinstance(value, str):
        return SubjectSpec(point=_point_name(r, value, loc, field))
    if isinstance(value, LocList):
        return SubjectSpec(point=None, fixed=_xyz(r, value, loc, field))
    if not isinstance(value, LocDict):
        r.error(loc, f"{field}: expected a cue point name, a fixed point [x, y, z] or a mapping, got {type_name(value)}")
        raise _Bad
    doc = value
    r.fields(doc, SUBJECT_FIELDS, field)
    has = [k for k in ("point", "prop") if k in doc]
    if not has:
        r.error(doc.location, f"{field}: give 'point' (a cue point or [x, y, z]) or 'prop'")
        raise _Bad
    if len(has) == 2:
        r.error(doc.loc_of("prop"), f"{field}: give either 'point' or 'prop', not both")
        raise _Bad
    point = fixed = prop = None
    if "point" in doc:
        v = doc["point"]
        if isinstance(v, LocList):
            fixed = r.get(doc, "point", lambda v, l, f: _xyz(r, v, l, f), f"{field}.point")
        else:
            point = r.get(doc, "point", lambda v, l, f: _point_name(r, v, l, f), f"{field}.point")
    else:
        prop = r.get(doc, "prop", lambda v, l, f: _prop(r, v, l, f), f"{field}.prop")
    offset = r.get(doc, "offset", lambda v, l, f: r.vector(v, l, f, 3, parse_length, "an offset [dx, dy, dz]"),
                   f"{field}.offset", (0.0, 0.0, 0.0))
    size = r.get(doc, "size", lambda v, l, f: _size(r, v, l, f), f"{field}.size", SizeSpec())
    fallback = ()
    if "fallback" in doc:
        v, l = doc["fallback"], doc.value_loc("fallback")
        if "point" not in doc or isinstance(doc["point"], LocList):
            r.error(doc.loc_of("fallback"), f"{field}.fallback: only a cue point subject can have fallbacks")
        elif isinstance(v, str):
            fallback = (r.get(doc, "fallback", lambda v, l, f: _point_name(r, v, l, f), f"{field}.fallback"),)
        elif isinstance(v, LocList):
            names = []
            for i, item in enumerate(v):
                try:
                    names.append(_point_name(r, item, v.loc_at(i), f"{field}.fallback[{i}]"))
                except _Bad:
                    pass
            fallback = tuple(names)
        else:
            r.error(l, f"{field}.fallback: expected a cue point name or a list of them, got {type_name(v)}")
    predict = None
    if "predict" in doc:
        v = doc["predict"]
        if isinstance(v, str) and not any(ch.isdigit() for ch in v):  # a word: only 'constant' is one
            if v.strip() != "constant":
                r.error(doc.value_loc("predict"), f"{field}.predict: expected 'constant' or a time constant "
                        f"such as '0.15 s', got '{v}'{suggest(v.strip(), ('constant',))}")
        else:
            predict = r.get(doc, "predict", lambda v, l, f: _nonneg_duration(r, v, l, f), f"{field}.predict")
    if point is None and fixed is None and prop is None:
        raise _Bad
    return SubjectSpec(point=point, fixed=fixed, prop=prop, fallback=tuple(x for x in fallback if x),
                       offset=offset, size=size, predict=predict)


def _prop(r: Reader, value: Any, loc: Location, field: str) -> str:
    from .shot import default_props

    s = r.text(value, loc, field)
    props = default_props()
    r.check(s in props, loc, f"{field}: unknown prop '{s}'{suggest(s, sorted(props))}")
    return s


def _size(r: Reader, value: Any, loc: Location, field: str) -> SizeSpec:
    if not isinstance(value, LocDict):
        return SizeSpec(fixed=r.positive_length(value, loc, field))
    doc = value
    r.fields(doc, SIZE_FIELDS, field)
    if "value" not in doc:
        r.error(doc.location, f"{field}: a computed size needs 'value' (a cue value such as 'hands_spread')")
        raise _Bad
    name = r.get(doc, "value", lambda v, l, f: r.choice(v, l, f, tuple(VALUES), "cue value"), f"{field}.value")
    scale = r.get(doc, "scale", r.positive_number, f"{field}.scale", 1.0)
    default = r.get(doc, "default", r.positive_length, f"{field}.default", 0.15)
    lo = r.get(doc, "min", r.positive_length, f"{field}.min")
    hi = r.get(doc, "max", r.positive_length, f"{field}.max")
    if lo is not None and hi is not None and lo > hi:
        r.error(doc.value_loc("max"), f"{field}.max: must not be smaller than min ({hi:g} m < {lo:g} m)")
    if name is None:
        raise _Bad
    return SizeSpec(fixed=None, value=name, scale=scale, default=default, lo=lo, hi=hi)


def _framing(r: Reader, value: Any, loc: Location, field: str):
    doc = r.mapping(value, loc, field)
    r.fields(doc, FRAMING_FIELDS, field)
    if "fraction" in doc and "distance" in doc:
        r.error(doc.loc_of("distance"), f"{field}: give either 'fraction' or 'distance', not both")
        raise _Bad
    fraction = r.get(doc, "fraction", lambda v, l, f: _fraction(r, v, l, f), f"{field}.fraction", 0.5)
    distance = r.get(doc, "distance", r.positive_length, f"{field}.distance")
    target = r.get(doc, "place", lambda v, l, f: _place(r, v, l, f), f"{field}.place", (0.5, 0.5))
    return (None if distance is not None else fraction), distance, target


def _fraction(r: Reader, value: Any, loc: Location, field: str) -> float:
    x = r.unit(parse_number, value, loc, field)
    r.check(0 < x <= 1, loc, f"{field}: must be in (0, 1] (a fraction of the frame width), got {x:g}")
    return x


def _place(r: Reader, value: Any, loc: Location, field: str) -> tuple[float, float]:
    if isinstance(value, LocList):
        uv = r.vector(value, loc, field, 2, parse_number, "an image point [u, v]")
        for i, x in enumerate(uv):
            if not 0 <= x <= 1:
                r.error(value.loc_at(i), f"{field}[{i}]: must be in [0, 1] (0 = left/top, 1 = right/bottom), got {x:g}")
                raise _Bad
        return uv
    name = r.choice(value, loc, field, tuple(PLACES), "place")
    return PLACES[name]


def _orientation(r: Reader, value: Any, loc: Location, field: str) -> OrientationSpec:
    if isinstance(value, str) or not isinstance(value, LocDict):
        rule = r.choice(value, loc, field, tuple(ORIENTATION_RULES), "orientation rule")
        if rule == "fixed":
            r.error(loc, f"{field}: the 'fixed' rule needs a direction: write {{direction: [x, y]}}")
            raise _Bad
        return OrientationSpec(rule=rule)
    doc = value
    r.fields(doc, ORIENTATION_FIELDS, field)
    if "rule" not in doc and "direction" not in doc:
        r.error(doc.location, f"{field}: give 'rule' ({', '.join(ORIENTATION_RULES)}) or 'direction' [x, y]")
        raise _Bad
    rule = r.get(doc, "rule", lambda v, l, f: r.choice(v, l, f, tuple(ORIENTATION_RULES), "orientation rule"),
                 f"{field}.rule", "fixed")
    rotate = r.get(doc, "rotate", lambda v, l, f: r.unit(parse_angle, v, l, f), f"{field}.rotate", 0.0)
    direction = r.get(doc, "direction", lambda v, l, f: r.vector(v, l, f, 2, parse_number, "a ground-plane direction [x, y]"),
                      f"{field}.direction")
    if direction is not None and rule != "fixed":
        r.error(doc.loc_of("direction"), f"{field}.direction: only the 'fixed' rule takes a direction (rule is '{rule}')")
        raise _Bad
    if rule == "fixed":
        if direction is None:
            if "direction" not in doc:
                r.error(doc.location, f"{field}: the 'fixed' rule needs a direction [x, y]")
            raise _Bad
        if math.hypot(*direction) < 1e-9:
            r.error(doc.value_loc("direction"), f"{field}.direction: must not be [0, 0]")
            raise _Bad
    return OrientationSpec(rule=rule, rotate=rotate, direction=direction)


def _movement(r: Reader, value: Any, loc: Location, field: str):
    if isinstance(value, LocDict):
        r.check(len(value) == 1 and "orbit" in value, value.location,
                f"{field}: write 'track', 'truck', 'orbit' or {{orbit: {{...}}}}")
        return "orbit", _orbit(r, value["orbit"], value.value_loc("orbit"), f"{field}.orbit")
    m = r.choice(value, loc, field, MOVEMENTS, "movement")
    return m, (OrbitParams() if m == "orbit" else None)


def _orbit(r: Reader, value: Any, loc: Location, field: str) -> OrbitParams:
    if value is None:
        return OrbitParams()
    doc = r.mapping(value, loc, field)
    r.fields(doc, ORBIT_FIELDS, field)
    d = OrbitParams()
    radius = r.get(doc, "radius", r.positive_length, f"{field}.radius", d.radius)
    pitch = r.get(doc, "pitch", lambda v, l, f: r.unit(parse_angle, v, l, f), f"{field}.pitch", d.pitch)
    arc = r.get(doc, "arc", lambda v, l, f: r.unit(parse_angle, v, l, f), f"{field}.arc", d.arc)
    duration = r.get(doc, "duration", lambda v, l, f: _positive_duration(r, v, l, f), f"{field}.duration", d.duration)
    direction = r.get(doc, "direction", lambda v, l, f: _spin(r, v, l, f), f"{field}.direction", d.direction)
    if "pitch" in doc and not (0 <= pitch <= math.pi / 2):
        r.error(doc.value_loc("pitch"), f"{field}.pitch: must be between 0 deg and 90 deg, got {math.degrees(pitch):g} deg")
    if "arc" in doc and not (0 < arc <= 2 * math.pi):
        r.error(doc.value_loc("arc"), f"{field}.arc: must be in (0 deg, 360 deg], got {math.degrees(arc):g} deg")
    return OrbitParams(radius=radius, pitch=pitch, arc=arc, duration=duration, direction=direction)


def _positive_duration(r: Reader, value: Any, loc: Location, field: str) -> float:
    d = r.unit(parse_duration, value, loc, field)
    r.check(d > 0, loc, f"{field}: must be longer than 0 s, got {d:g} s")
    return d


def _spin(r: Reader, value: Any, loc: Location, field: str) -> int:
    names = {"ccw": 1, "cw": -1, 1: 1, -1: -1}
    r.check(not isinstance(value, bool) and value in names, loc,
            f"{field}: expected 'ccw' (counter-clockwise seen from above), 'cw', 1 or -1, got {value!r}")
    return names[value]


def _keepouts(r: Reader, value: Any, loc: Location, field: str) -> dict[str, float]:
    if value in ("none", None):
        return {}
    doc = r.mapping(value, loc, field)
    out = {}
    for k in doc:
        try:
            name = _point_name(r, k, doc.loc_of(k), f"{field}")
            out[name] = r.unit(parse_length, doc[k], doc.value_loc(k), f"{field}.{k}")
            r.check(out[name] >= 0, doc.value_loc(k), f"{field}.{k}: a radius cannot be negative, got {out[name]:g} m")
        except _Bad:
            pass
    return out


def _overrides(r: Reader, value: Any, loc: Location, field: str) -> dict:
    doc = r.mapping(value, loc, field)
    out = {}
    for k in doc:
        f, v, l = f"{field}.{k}", doc[k], doc.value_loc(k)
        if k in IDENTITY.values():
            r.error(doc.loc_of(k), f"{f}: '{k}' is the absence of a modifier and cannot be overridden")
            continue
        if v is False or v == "off":
            out[k] = None
            continue
        try:
            out[k] = _modifier_body(r, v, l, f, str(k), library=False)
        except _Bad:
            pass
    return out


# ------------------------------------------------------------------------ modifiers
def _modifier_body(r: Reader, value: Any, loc: Location, field: str, name: str, library: bool) -> Modifier:
    """A modifier in a modifiers file (``library``) or a shot's override of one."""
    if not isinstance(value, LocDict):
        what = "a mapping" if library else "'off' or a mapping of fields to change"
        r.error(loc, f"{field}: expected {what}, got {type_name(value)}")
        raise _Bad
    doc = value
    allowed = MODIFIER_FIELDS if library else OVERRIDE_FIELDS
    r.fields(doc, allowed, f"modifier '{name}'")
    axis = ""
    if library:
        if "axis" not in doc:
            r.error(doc.location, f"{field}: missing required field 'axis' (choose {' or '.join(AXES)})")
        axis = r.get(doc, "axis", lambda v, l, f: r.choice(v, l, f, AXES, "modifier axis"), f"{field}.axis", "")
    pitch = r.get(doc, "pitch", r.pitch, f"{field}.pitch")
    return Modifier(
        name=name, axis=axis or "",
        description=r.get(doc, "description", r.text, f"{field}.description", ""),
        zoom=r.get(doc, "zoom", r.zoom, f"{field}.zoom"),
        pitch=pitch,
        weights=r.get(doc, "weights", r.weights, f"{field}.weights", {}),
        weight_scale=r.get(doc, "weight_scale", r.weights, f"{field}.weight_scale", {}),
        distance_scale=r.get(doc, "distance_scale", r.positive_number, f"{field}.distance_scale",
                             1.0 if library else None),
        location=doc.location,
    )


def parse_modifier_file(doc: Any, problems: Problems, file_loc: Location):
    """Parse a modifiers file: returns ``({name: Modifier}, safe_dict_or_None)``."""
    r = Reader(problems)
    try:
        doc = r.mapping(doc, getattr(doc, "location", file_loc), "modifiers file")
    except _Bad:
        return {}, None
    r.fields(doc, MODFILE_FIELDS, "modifiers file")
    mods: dict[str, Modifier] = {}
    if "modifiers" in doc:
        try:
            body = r.mapping(doc["modifiers"], doc.value_loc("modifiers"), "modifiers")
            for k in body:
                f = f"modifiers.{k}"
                if k in IDENTITY.values():
                    r.error(body.loc_of(k), f"{f}: '{k}' is reserved for 'no modifier'")
                    continue
                if not isinstance(k, str) or not NAME_RE.match(k):
                    r.error(body.loc_of(k), f"{f}: '{k}' is not a valid modifier name")
                    continue
                try:
                    m = _modifier_body(r, body[k], body.value_loc(k), f, k, library=True)
                    if m.axis:
                        mods[k] = m
                except _Bad:
                    pass
        except _Bad:
            pass
    safe = None
    if "safe" in doc:
        try:
            safe = _safe(r, doc["safe"], doc.value_loc("safe"), "safe")
        except _Bad:
            pass
    return mods, safe


def _safe(r: Reader, value: Any, loc: Location, field: str) -> dict:
    doc = r.mapping(value, loc, field)
    r.fields(doc, SAFE_FIELDS, field)
    out = {}
    for k, fn in (("distance_scale", r.positive_number), ("min_distance", r.positive_length),
                  ("max_distance", r.positive_length), ("weights", r.weights)):
        v = r.get(doc, k, fn, f"{field}.{k}")
        if v is not None:
            out[k] = v
    return out
