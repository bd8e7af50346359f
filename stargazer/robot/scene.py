"""What stands in the simulated workcell: the workbench, props on it, and the instructor avatar.

Pure geometry (no PyBullet import), so shots and tests can frame "a named prop", and the
pointing cue can find what a finger points at::

    from stargazer.robot.scene import PROPS, prop_position, DEFAULT_POSE, Scene, Prop
    prop_position("mug")          # array([x, y, z]): the prop's centre, robot base frame
    PROPS["box"].top              # centre of its top face
    DEFAULT_POSE["head"]          # where the avatar's head is before any InstructorState

    scene = Scene.of([Prop.on_table("bricks", "box", (0.08, 0.06, 0.04), (1.2, 0.3), (0.8, 0.1, 0.1, 1))])
    hit = scene.raycast(origin=[1.5, 0.3, 0.25], direction=[-0.6, 0.0, -0.45])
    hit.point, hit.prop           # the prop's centre and 'bricks' (or a table point and None)

:data:`DEFAULT_SCENE` is the fixed set the simulator drew before scenarios declared their own
props (``lego_base``, ``lego_brick``, ``box``, ``mug``, ``screwdriver``); a scenario's scene is
``Scenario.scene`` (``stargazer/sim/SCENARIOS.md``).  The table top (``TABLE``) belongs to every
scene.

The avatar is drawn from the skeleton joints of :mod:`stargazer.cues.state` (segments between
joints, a head sphere, palms and an index finger from the palm to ``hand_tip_*``).  The
instructor faces ``-x``, so their left hand is on the ``-y`` side.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stargazer.workcell import WORKCELL


#: a prop at most this wide (m) is framed whole (its centre) when pointed at; a larger one where the
#: ray meets it.  The object shot frames 0.12 m at half the image width: 0.24 m across
FIT = 0.25


@dataclass(frozen=True)
class Prop:
    name: str
    shape: str  # "box" | "cylinder" | "sphere"
    #: box: half extents (x, y, z); cylinder: (radius, half height); sphere: (radius,)
    size: tuple[float, ...]
    center: np.ndarray
    rgba: tuple[float, float, float, float]

    @classmethod
    def on_table(cls, name: str, shape: str, extent: tuple[float, ...], xy, rgba) -> "Prop":
        """A prop standing on the table top at ``xy``; ``extent`` in full sizes (m): box (x, y, z),
        cylinder (diameter, height), sphere (diameter,)."""
        size = _half_size(shape, extent)
        p = cls(name, shape, size, np.zeros(3), tuple(rgba))
        return cls(name, shape, size, _on_table(float(xy[0]), float(xy[1]), p.half_height), tuple(rgba))

    @property
    def extent(self) -> float:
        """The prop's largest full size (m): a box's longest side, a cylinder's diameter or height."""
        return 2.0 * float(max(self.size))

    def focus(self, point) -> np.ndarray:
        """What to frame when a ray meets the prop at ``point``: its centre when the prop is at most
        :data:`FIT` across (it fits an object shot), else ``point`` (a finger on one end of a
        skateboard deck points at that end, not at the middle of the deck)."""
        return self.center.copy() if self.extent <= FIT + 1e-9 else np.asarray(point, float).copy()

    @property
    def half_height(self) -> float:
        return float({"box": lambda: self.size[2], "cylinder": lambda: self.size[1],
                      "sphere": lambda: self.size[0]}[self.shape]())

    def hit(self, origin: np.ndarray, direction: np.ndarray, margin: float = 0.0, touch: bool = True) -> float | None:
        """Ray parameter ``s > 0`` where ``origin + s * direction`` (unit) first meets the prop
        grown by ``margin`` on every side; None when it misses.

        A ray that starts within ``margin`` of the prop's surface (a fingertip touching it, a few
        mm in or out with sensor noise) hits when it goes into the prop across the face it touches,
        at least :data:`TOUCH_INCIDENCE` steep; one that starts deeper inside, or runs along the
        face (a finger resting on a base and pointing past it), misses.  ``touch=False`` (a hand
        still on its way, not resting against the prop) misses whenever the ray starts within the
        margin."""
        s = self._entry(origin, direction, margin)
        if s is None:
            return None
        if s > 1e-9:
            return s
        if margin <= 0 or not touch:
            return None
        d = np.asarray(direction, float)
        back = np.asarray(origin, float) - margin * d  # where the finger came from
        s0 = self._entry(back, d, 0.0)
        if s0 is None or s0 <= 1e-9:
            return None  # deeper in the prop than the margin: it points past it
        if abs(float(d @ self._normal(back + s0 * d))) < TOUCH_INCIDENCE:
            return None  # along the face, not into it
        return max(s0 - margin, 1e-6)

    def _normal(self, point) -> np.ndarray:
        """The outward unit normal of the prop's surface at ``point`` (on it)."""
        o = np.asarray(point, float) - self.center
        if self.shape == "sphere":
            return o / max(float(np.linalg.norm(o)), 1e-12)
        if self.shape == "box":
            k = int(np.argmax(np.abs(o) / np.asarray(self.size, float)))
            n = np.zeros(3)
            n[k] = np.sign(o[k]) or 1.0
            return n
        r, hh = self.size[0], self.size[1]  # cylinder: the top or bottom, else the side
        if abs(o[2]) / hh >= float(np.hypot(o[0], o[1])) / r:
            return np.array([0.0, 0.0, np.sign(o[2]) or 1.0])
        return np.array([o[0], o[1], 0.0]) / max(float(np.hypot(o[0], o[1])), 1e-12)

    def _entry(self, origin, direction, margin: float) -> float | None:
        o = np.asarray(origin, float) - self.center
        d = np.asarray(direction, float)
        if self.shape == "sphere":
            return _sphere_hit(o, d, self.size[0] + margin)
        if self.shape == "box":
            return _slab_hit(o, d, np.asarray(self.size, float) + margin)
        r, hh = self.size[0] + margin, self.size[1] + margin
        s_z = _slab_hit(o[2:], d[2:], np.array([hh]), interval=True)
        s_r = _disc_interval(o[:2], d[:2], r)
        if s_z is None or s_r is None:
            return None
        lo, hi = max(s_z[0], s_r[0], 0.0), min(s_z[1], s_r[1])
        return lo if lo <= hi else None

    @property
    def top(self) -> np.ndarray:
        return self.center + np.array([0.0, 0.0, self.half_height])


#: the least |cos| between a touching finger's ray and the touched face's normal for the finger to
#: point into the prop (sin 20 deg): shallower, it points along the face, past the prop
TOUCH_INCIDENCE = 0.34


def _on_table(x: float, y: float, half_height: float) -> np.ndarray:
    return np.array([x, y, WORKCELL.table_z + half_height])


SHAPES = ("box", "cylinder", "sphere")
#: how many full sizes each shape takes (``Prop.on_table``, a scenario's ``size``)
SHAPE_SIZES = {"box": 3, "cylinder": 2, "sphere": 1}


def _half_size(shape: str, extent) -> tuple[float, ...]:
    e = tuple(float(x) for x in extent)
    if shape not in SHAPE_SIZES or len(e) != SHAPE_SIZES[shape]:
        raise ValueError(f"a {shape} takes {SHAPE_SIZES.get(shape, '?')} sizes, got {len(e)}")
    return tuple(x / 2 for x in e)


def _slab_hit(o, d, half, interval: bool = False):
    """Ray vs axis-aligned box centred at 0 (half extents ``half``): entry ``s`` (or the interval)."""
    lo, hi = -np.inf, np.inf
    for oi, di, h in zip(o, d, half):
        if abs(di) < 1e-12:
            if abs(oi) > h:
                return None
            continue
        a, b = (-h - oi) / di, (h - oi) / di
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    if interval:
        return (lo, hi) if lo <= hi else None
    if hi < max(lo, 0.0):
        return None
    return max(lo, 0.0)


def _disc_interval(o2, d2, r):
    """Ray (2-D part) vs the infinite vertical cylinder of radius ``r``: parameter interval."""
    a = float(d2 @ d2)
    c = float(o2 @ o2) - r * r
    if a < 1e-12:
        return (-np.inf, np.inf) if c <= 0 else None
    b = float(o2 @ d2)
    disc = b * b - a * c
    if disc < 0:
        return None
    q = np.sqrt(disc)
    return (-b - q) / a, (-b + q) / a


def _sphere_hit(o, d, r):
    b = float(o @ d)
    c = float(o @ o) - r * r
    disc = b * b - c
    if disc < 0:
        return None
    q = np.sqrt(disc)
    s0, s1 = -b - q, -b + q
    if s1 < 0:
        return None
    return max(s0, 0.0)


PROPS: dict[str, Prop] = {
    p.name: p
    for p in (
        Prop("lego_base", "box", (0.128, 0.128, 0.0055), _on_table(1.15, 0.0, 0.0055), (0.15, 0.55, 0.2, 1)),
        Prop("lego_brick", "box", (0.032, 0.016, 0.0115), _on_table(1.12, 0.06, 0.011 + 0.0115), (0.85, 0.1, 0.1, 1)),
        Prop("box", "box", (0.07, 0.10, 0.06), _on_table(1.05, 0.45, 0.06), (0.72, 0.55, 0.35, 1)),
        Prop("mug", "cylinder", (0.04, 0.05), _on_table(1.10, -0.42, 0.05), (0.2, 0.35, 0.8, 1)),
        Prop("screwdriver", "box", (0.09, 0.012, 0.012), _on_table(1.30, -0.20, 0.012), (0.95, 0.75, 0.1, 1)),
    )
}


def prop_position(name: str) -> np.ndarray:
    """Centre of a named prop (robot base frame).  Unknown names raise ``KeyError`` listing the known ones."""
    try:
        return PROPS[name].center.copy()
    except KeyError:
        raise KeyError(f"unknown prop '{name}' (known: {', '.join(sorted(PROPS))})") from None


@dataclass(frozen=True)
class TableGeometry:
    center: np.ndarray = field(default_factory=lambda: WORKCELL.table_center.copy())
    size: tuple[float, float] = WORKCELL.table_size
    thickness: float = 0.04
    leg_height: float = 0.75


TABLE = TableGeometry()


@dataclass(frozen=True)
class RayHit:
    """What a ray met: ``point`` to frame (a prop's centre, where it meets a prop wider than
    :data:`FIT`, or where it meets the table top),
    ``prop`` the prop's name (None for the table) and ``distance`` along the ray (m)."""

    point: np.ndarray
    prop: str | None
    distance: float


@dataclass(frozen=True)
class Scene:
    """The table top and the props standing on it; what a pointing finger can point at."""

    props: dict[str, Prop] = field(default_factory=dict)
    table: TableGeometry = TABLE

    @classmethod
    def of(cls, props) -> "Scene":
        return cls({p.name: p for p in props})

    def raycast(self, origin, direction, max_range: float = 2.0, margin: float = 0.0,
                touch: bool = True) -> RayHit | None:
        """The nearest prop (grown by ``margin``) or table-top point along the ray within
        ``max_range``; None when the ray meets neither (it points into the air or off the bench).
        ``touch``: see :meth:`Prop.hit`."""
        o = np.asarray(origin, float)
        d = np.asarray(direction, float)
        n = float(np.linalg.norm(d))
        if n < 1e-9 or not np.all(np.isfinite(o)) or not np.isfinite(n):
            return None
        d = d / n
        best: RayHit | None = None
        for p in self.props.values():
            s = p.hit(o, d, margin, touch)
            if s is not None and s <= max_range and (best is None or s < best.distance):
                best = RayHit(p.focus(o + s * d), p.name, float(s))
        top = float(self.table.center[2])
        if d[2] < -1e-6 and o[2] > top:
            s = (top - o[2]) / d[2]
            q = o + s * d
            hx, hy = self.table.size[0] / 2, self.table.size[1] / 2
            inside = abs(q[0] - self.table.center[0]) <= hx and abs(q[1] - self.table.center[1]) <= hy
            if inside and s <= max_range and (best is None or s < best.distance):
                best = RayHit(q, None, float(s))
        return best


#: the props the simulator drew before scenarios declared theirs (shots' ``prop:`` default)
DEFAULT_SCENE = Scene(PROPS)
#: a bench with nothing on it: the pointing ray meets only the table top
EMPTY_SCENE = Scene()


def _home(dx: float, dy: float, dz: float) -> np.ndarray:
    return WORKCELL.instructor_home + np.array([dx, dy, dz])


#: a relaxed standing pose behind the far table edge (hands resting near the table)
DEFAULT_POSE: dict[str, np.ndarray] = {
    "spine_base": _home(0.0, 0.0, 0.0),
    "spine_mid": _home(0.0, 0.0, 0.28),
    "neck": _home(0.0, 0.0, 0.53),
    "head": np.array([WORKCELL.instructor_home[0] - 0.02, 0.0, WORKCELL.table_z + WORKCELL.eye_height + 0.02]),
    "shoulder_left": _home(0.0, -0.19, 0.48),
    "shoulder_right": _home(0.0, 0.19, 0.48),
    "elbow_left": _home(-0.05, -0.24, 0.20),
    "elbow_right": _home(-0.05, 0.24, 0.20),
    "wrist_left": _home(-0.28, -0.20, 0.13),
    "wrist_right": _home(-0.28, 0.20, 0.13),
    "hand_tip_left": _home(-0.42, -0.19, 0.11),
    "hand_tip_right": _home(-0.42, 0.19, 0.11),
}

#: avatar segments: (name, from joint, to joint, radius m)
SEGMENTS: tuple[tuple[str, str, str, float], ...] = (
    ("torso_low", "spine_base", "spine_mid", 0.13),
    ("torso_high", "spine_mid", "neck", 0.14),
    ("neck", "neck", "head", 0.045),
    ("upper_arm_left", "shoulder_left", "elbow_left", 0.045),
    ("upper_arm_right", "shoulder_right", "elbow_right", 0.045),
    ("lower_arm_left", "elbow_left", "wrist_left", 0.035),
    ("lower_arm_right", "elbow_right", "wrist_right", 0.035),
)
HEAD_RADIUS = 0.10
PALM_HALF = (0.045, 0.04, 0.015)  # along the hand, across, thickness
FINGER_RADIUS = 0.009
SKIN = (0.93, 0.76, 0.62, 1.0)
SHIRT = (0.25, 0.3, 0.38, 1.0)
