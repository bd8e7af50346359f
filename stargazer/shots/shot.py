"""A shot: data from ``shots/*.yaml`` that turns a :class:`~stargazer.cues.cueset.Cues`
snapshot into the :class:`~stargazer.planner.request.CameraRequest` the planner solves.

A :class:`Shot` never plans; it only fills numbers.  Each tick the director calls::

    shot = library.get("action")
    req = shot.request(cues, Modifiers(framing="tight"), ShotContext(t=cues.t, started_at=t0, memory=mem))
    if req is None:          # the subject is not available this tick (e.g. hands not tracked)
        ...

``memory`` is a dict the caller keeps between ticks (one per session or per shot
activation); the shot stores the subject's recent positions there to estimate its
velocity, and the last finger-trace direction for trucks.

Framing follows the prototype's rule ``D = size / (2 * fraction * tan(fov / 2))``: with the
default ``fraction`` 0.5 and a 60 deg lens this is ``D = size / tan(30 deg)``.  A modifier's
zoom magnifies the image without moving the camera (the prototype's digital 2x zoom), so
``tight`` keeps ``D`` and doubles what the subject spans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from ..cues.cueset import Cues
from ..errors import Location, did_you_mean
from ..planner.request import CameraRequest, OrbitSpec, Sphere, Weights, fov_at

#: shot kinds the monitor, timeline and scenarios know (icons, expected shots)
KINDS: dict[str, str] = {
    "instructor": "frames the instructor addressing the audience",
    "action": "frames the hands at work",
    "object": "frames what the instructor points at",
    "orbit": "moves along an arc around a centre",
    "truck": "moves sideways, looking across the finger's trace",
    "custom": "anything else",
}
#: movement labels a request may carry
MOVEMENTS = ("track", "truck", "orbit")
#: orientation rules (ground-plane look direction)
ORIENTATION_RULES: dict[str, str] = {
    "shoulders": "look along torso_normal: perpendicular to the shoulder line, facing the instructor",
    "finger_trace": "look perpendicular to sweep_direction (the finger's trace), away from the robot base",
    "fixed": "look along a fixed ground-plane direction [x, y]",
    "free": "no orientation target (the orientation term is off)",
}
#: the modifier value that means "no modifier" on each axis
IDENTITY = {"framing": "normal", "angle": "standard"}
WEIGHT_NAMES = tuple(Weights.__dataclass_fields__)

#: velocity estimate: time constant of the exponential smoothing, gap after which it restarts,
#: and a ceiling (a sensor glitch must not fling the prediction)
VELOCITY_TAU = 0.25
VELOCITY_RESET_GAP = 1.0
VELOCITY_MAX = 2.0


@dataclass(frozen=True)
class Modifiers:
    """The director's current framing and angle (the paper's speech-controlled state)."""

    framing: str = "normal"
    angle: str = "standard"

    def to_dict(self) -> dict:
        return {"framing": self.framing, "angle": self.angle}

    @property
    def is_default(self) -> bool:
        return self.framing == IDENTITY["framing"] and self.angle == IDENTITY["angle"]


@dataclass
class ShotContext:
    """What a shot knows besides the cues: the time, when it became active, and memory.

    ``props`` maps prop names to positions; ``None`` uses the props of
    :mod:`stargazer.robot.scene` (the simulated workcell).
    """

    t: float
    started_at: float = 0.0
    memory: dict = field(default_factory=dict)
    props: Mapping[str, Any] | None = None


@dataclass(frozen=True)
class Modifier:
    """A named change to every shot's request on one axis (``framing`` or ``angle``).

    ``zoom`` multiplies the shot's zoom; ``pitch`` sets the pitch target (``FREE`` removes
    it); ``weights`` set weights; ``weight_scale`` multiplies them; ``distance_scale``
    multiplies the desired distance.
    """

    name: str
    axis: str
    description: str = ""
    zoom: float | None = None
    pitch: Any = None  # None = unchanged, FREE = no target, float = radians
    weights: Mapping[str, float] = field(default_factory=dict)
    weight_scale: Mapping[str, float] = field(default_factory=dict)
    distance_scale: float | None = 1.0  # None (in a shot's override only) = unchanged
    location: Location | None = None

    def merged(self, override: "Modifier") -> "Modifier":
        """This modifier with a shot's override fields replacing its own."""
        return replace(
            self,
            description=override.description or self.description,
            zoom=override.zoom if override.zoom is not None else self.zoom,
            pitch=override.pitch if override.pitch is not None else self.pitch,
            weights={**self.weights, **override.weights},
            weight_scale={**self.weight_scale, **override.weight_scale},
            distance_scale=override.distance_scale if override.distance_scale is not None else self.distance_scale,
        )


class _Free:
    def __repr__(self) -> str:
        return "FREE"


#: marker for "no target" (pitch: free)
FREE = _Free()


@dataclass(frozen=True)
class SizeSpec:
    """Diameter of what must fit in the frame: fixed, or a cue value times ``scale``."""

    fixed: float | None = 0.3
    value: str | None = None
    scale: float = 1.0
    default: float = 0.15
    lo: float | None = None
    hi: float | None = None

    def resolve(self, cues: Cues) -> float:
        if self.value is None:
            return float(self.fixed)
        v = cues.value(self.value)
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = float("nan")
        if not math.isfinite(x):
            x = self.default
        if self.lo is not None:
            x = max(x, self.lo)
        if self.hi is not None:
            x = min(x, self.hi)
        return x * self.scale


@dataclass(frozen=True)
class SubjectSpec:
    """Where the subject is: a cue point (with fallbacks), a fixed point or a named prop."""

    point: str | None = None
    fixed: tuple[float, float, float] | None = None
    prop: str | None = None
    fallback: tuple[str, ...] = ()
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: SizeSpec = field(default_factory=SizeSpec)
    #: time constant (s) of the planner's velocity prediction; None = constant velocity
    predict: float | None = None

    @property
    def key(self) -> str:
        if self.point:
            return f"point:{self.point}"
        if self.prop:
            return f"prop:{self.prop}"
        return "fixed"

    def locate(self, cues: Cues, props: Mapping[str, Any] | None) -> np.ndarray | None:
        """The subject's position this tick (offset applied), or None."""
        return self.locate_with_source(cues, props)[0]

    def locate_with_source(self, cues: Cues, props: Mapping[str, Any] | None) -> tuple[np.ndarray | None, str]:
        """``(position or None, what it came from)``; the source names the fallback used."""
        p, source = None, self.key
        if self.point is not None:
            for name in (self.point, *self.fallback):
                p = cues.point(name)
                if p is not None:
                    source = f"point:{name}"
                    break
        elif self.prop is not None:
            p = (default_props() if props is None else props).get(self.prop)
        elif self.fixed is not None:
            p = self.fixed
        if p is None:
            return None, source
        p = np.asarray(p, float).reshape(3)
        if not np.all(np.isfinite(p)):
            return None, source
        return p + np.asarray(self.offset, float), source


@dataclass(frozen=True)
class OrientationSpec:
    rule: str = "free"
    rotate: float = 0.0
    direction: tuple[float, float] | None = None


@dataclass(frozen=True)
class OrbitParams:
    radius: float = 0.6
    pitch: float = math.pi / 6
    arc: float = math.pi / 4
    duration: float = 10.0
    direction: int = 1


def default_props() -> dict[str, np.ndarray]:
    """Prop name -> centre, from the simulated workcell (:mod:`stargazer.robot.scene`)."""
    from ..robot.scene import PROPS

    return {name: prop.center.copy() for name, prop in PROPS.items()}


def _unit2(v: Any) -> np.ndarray | None:
    if v is None:
        return None
    a = np.asarray(v, float).reshape(-1)[:2]
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        return None
    n = float(np.hypot(a[0], a[1]))
    return a / n if n > 1e-9 else None


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def distance_for(size: float, fraction: float, zoom: float = 1.0) -> float:
    """Camera distance at which ``size`` spans ``fraction`` of the frame width at ``zoom``."""
    return size / (2.0 * fraction * math.tan(fov_at(zoom) / 2.0))


def estimate_velocity(memory: dict, key: str, t: float, p: np.ndarray) -> np.ndarray:
    """Smoothed finite-difference velocity of a point, remembered in ``memory[key]``.

    Calling twice at the same ``t`` returns the same estimate; a gap longer than
    :data:`VELOCITY_RESET_GAP` (or time going backwards) restarts at zero.
    """
    st = memory.get(key)
    if st is None or t < st["t"] or t - st["t"] > VELOCITY_RESET_GAP:
        v = np.zeros(3)
    elif t == st["t"]:
        return st["v"].copy()
    else:
        dt = t - st["t"]
        raw = (p - st["p"]) / dt
        alpha = 1.0 - math.exp(-dt / VELOCITY_TAU)
        v = st["v"] + alpha * (raw - st["v"])
        n = float(np.linalg.norm(v))
        if n > VELOCITY_MAX:
            v = v * (VELOCITY_MAX / n)
    memory[key] = {"t": t, "p": p.copy(), "v": v.copy()}
    return v


def _cue_velocity(cues: Cues, source: str) -> np.ndarray | None:
    """The velocity the cues give for the point ``source`` names (``<point>_velocity``), or None.

    ``pointing_aim`` has one while a sweep is on: the line the sweep's points are fitted to, which
    knows the sweep's speed from before the truck began (a finite difference of the point restarts
    at zero when the shot starts)."""
    if not source.startswith("point:"):
        return None
    v = cues.value(f"{source[len('point:'):]}_velocity")
    if v is None:
        return None
    a = np.asarray(v, float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        return None
    n = float(np.linalg.norm(a))
    return a * (VELOCITY_MAX / n) if n > VELOCITY_MAX else a.copy()


@dataclass(frozen=True)
class Shot:
    """One shot loaded from YAML; see ``stargazer/shots/SHOTS.md`` for every field."""

    name: str
    kind: str
    subject: SubjectSpec
    description: str = ""
    fraction: float | None = 0.5
    distance: float | None = None
    image_target: tuple[float, float] = (0.5, 0.5)
    pitch: float | None = None
    orientation: OrientationSpec = field(default_factory=OrientationSpec)
    zoom: float = 1.0
    movement: str = "track"
    orbit: OrbitParams | None = None
    weights: Mapping[str, float] = field(default_factory=dict)
    min_dwell: float = 0.0
    keepouts: Mapping[str, float] = field(default_factory=dict)
    #: modifier name -> per-shot override (None = this shot ignores that modifier)
    overrides: Mapping[str, Modifier | None] = field(default_factory=dict)
    location: Location | None = None
    #: where each override in the shot's ``modifiers`` section is written (for messages)
    override_locations: Mapping[str, Location] = field(default_factory=dict, repr=False, compare=False)
    #: the library's modifiers, filled in when the library is built
    library_modifiers: Mapping[str, Modifier] = field(default_factory=dict, repr=False, compare=False)

    # ------------------------------------------------------------------ public
    def modifier_for(self, name: str) -> Modifier | None:
        """The modifier ``name`` as this shot applies it (None: ignored, or the identity)."""
        if name in IDENTITY.values():
            return None
        if name not in self.library_modifiers:
            raise KeyError(f"unknown modifier '{name}'{did_you_mean(name, self.library_modifiers)}")
        base = self.library_modifiers[name]
        if name in self.overrides:
            over = self.overrides[name]
            return None if over is None else base.merged(over)
        return base

    def request(self, cues: Cues, modifiers: Modifiers | None = None, ctx: ShotContext | None = None) -> CameraRequest | None:
        """The camera problem for this tick, or None when the subject is not available."""
        modifiers = modifiers or Modifiers()
        ctx = ctx or ShotContext(t=cues.t)
        subject, source = self.subject.locate_with_source(cues, ctx.props)
        if subject is None:
            return None
        # one history per source: switching to a fallback point must not look like motion
        velocity = estimate_velocity(ctx.memory, f"shot:{self.name}:{source}:velocity", ctx.t, subject)
        measured = _cue_velocity(cues, source)  # a cue point that comes with its own (pointing_aim's)
        if measured is not None:
            velocity = measured
        size = self.subject.size.resolve(cues)

        weights = {n: float(getattr(Weights(), n)) for n in WEIGHT_NAMES}
        weights.update(self.weights)
        zoom, pitch, dscale = self.zoom, self.pitch, 1.0
        for axis in ("framing", "angle"):
            name = getattr(modifiers, axis)
            mod = self.modifier_for(name)
            if mod is None:
                continue
            if mod.zoom is not None:
                zoom *= mod.zoom
            if mod.pitch is FREE:
                pitch = None
            elif mod.pitch is not None:
                pitch = float(mod.pitch)
            weights.update(mod.weights)
            for k, s in mod.weight_scale.items():
                weights[k] *= s
            dscale *= mod.distance_scale if mod.distance_scale is not None else 1.0

        if self.distance is not None:
            distance = self.distance * dscale
        else:
            distance = distance_for(size, self.fraction, self.zoom) * dscale
        fraction = size / (2.0 * distance * math.tan(fov_at(zoom) / 2.0))

        look_dir = self._look_dir(cues, subject, ctx.memory)
        if look_dir is None:
            weights["orientation"] = 0.0
        if pitch is None:
            weights["pitch"] = 0.0

        orbit = None
        if self.movement == "orbit":
            o = self.orbit or OrbitParams()
            orbit = OrbitSpec(center=subject.copy(), radius=o.radius, pitch=o.pitch, arc=o.arc,
                              duration=o.duration, t0=float(ctx.started_at), direction=o.direction)

        keepouts = []
        for point, radius in self.keepouts.items():
            c = cues.point(point)
            if c is not None and radius > 0:
                keepouts.append(Sphere(center=np.asarray(c, float).copy(), radius=float(radius)))

        return CameraRequest(
            shot=self.name,
            subject=subject,
            subject_velocity=velocity,
            prediction_tau=self.subject.predict,
            subject_source=source,
            subject_size=float(size),
            frame_fraction=float(fraction),
            distance=float(distance),
            zoom=float(zoom),
            image_target=tuple(self.image_target),
            pitch=pitch,
            look_dir=look_dir,
            weights=Weights(**weights),
            movement=self.movement,
            orbit=orbit,
            keepouts=tuple(keepouts),
        )

    def to_dict(self) -> dict:
        """A summary for logs and displays."""
        return {
            "name": self.name, "kind": self.kind, "description": self.description,
            "subject": self.subject.point or self.subject.prop or list(self.subject.fixed or ()),
            "movement": self.movement, "min_dwell": self.min_dwell, "zoom": self.zoom,
            "orientation": self.orientation.rule,
            "pitch": None if self.pitch is None else math.degrees(self.pitch),
        }

    # ----------------------------------------------------------------- private
    def _look_dir(self, cues: Cues, subject: np.ndarray, memory: dict) -> np.ndarray | None:
        o = self.orientation
        if o.rule == "free":
            return None
        if o.rule == "fixed":
            d = _unit2(o.direction)
        elif o.rule == "shoulders":
            d = _unit2(cues.value("torso_normal"))
        elif o.rule == "finger_trace":
            key = f"shot:{self.name}:trace"
            trace = _unit2(cues.value("sweep_direction"))
            if trace is None:
                trace = memory.get(key)
            else:
                memory[key] = trace
            if trace is None:
                return None
            d = np.array([-trace[1], trace[0]])
            away = _unit2(subject[:2])  # from the robot base towards the subject
            if away is not None and float(d @ away) < 0.0:
                d = -d
        else:  # pragma: no cover - rejected by the parser
            return None
        if d is None:
            return None
        if o.rotate:
            d = _rotate(d, o.rotate)
        return d
