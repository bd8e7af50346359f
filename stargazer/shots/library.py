"""The shot library: every shot and modifier defined in ``shots/*.yaml``.

::

    from stargazer.shots.library import ShotLibrary, Modifiers, ShotContext

    lib = ShotLibrary.load()                  # the repo's shots/ folder
    lib.names                                 # ['action', 'instructor', 'object', 'orbit', ...]
    shot = lib.get("object")
    req = shot.request(cues, Modifiers(angle="high"), ShotContext(t=cues.t, started_at=2.0, memory={}))
    safe = lib.safe_request(req)              # when the planner reports the request infeasible

A folder holds one shot per file (the file name is the shot's name unless ``name:`` says
otherwise) and modifier files named ``modifiers.yaml`` or ``*.modifiers.yaml``.  Loading
several folders merges them; a later folder's shot or modifier replaces an earlier one of the
same name, so ``ShotLibrary.load(DEFAULT_DIR, "my_shots")`` customises the shipped set.

``load`` raises :class:`~stargazer.errors.UserError` listing every problem; with
``strict=False`` it keeps the valid shots and reports problems through :meth:`validate`.
:func:`check_shot_files` checks files for ``stargazer tree check``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np


from ..errors import Location, Problems, UserError, did_you_mean
from ..planner.request import BASE_FOV_DEG, CameraRequest, Weights
from ..resources import bundled_dir
from ..yamlsrc import load_yaml
from .shot import IDENTITY, Modifier, Modifiers, Shot, ShotContext
from .spec import parse_modifier_file, parse_shot

__all__ = ["ShotLibrary", "Modifiers", "ShotContext", "SafePolicy", "check_shot_files", "DEFAULT_DIR",
           "is_modifier_file"]

#: the shipped shots: ``<repo>/shots``
DEFAULT_DIR = bundled_dir("shots")


def is_modifier_file(path: str | Path) -> bool:
    """``modifiers.yaml`` and ``*.modifiers.yaml`` hold modifiers; other YAML files hold one shot."""
    name = Path(path).name
    return name in ("modifiers.yaml", "modifiers.yml") or name.endswith((".modifiers.yaml", ".modifiers.yml"))


@dataclass(frozen=True)
class SafePolicy:
    """How :meth:`ShotLibrary.safe_request` widens a request the planner could not satisfy.

    The desired distance is scaled by ``distance_scale`` and clipped to
    [``min_distance``, ``max_distance``]; zoom returns to 1x; pitch and orientation targets
    are dropped; ``weights`` replace the request's (smoothness kept at least as high).
    Override in a modifiers file's ``safe:`` section.
    """

    distance_scale: float = 1.25
    min_distance: float = 0.35
    max_distance: float = 0.7
    weights: Weights = field(default_factory=lambda: Weights(smooth=4.0, distance=0.05, pitch=0.0,
                                                             orientation=0.0, framing=1.0))


def _yaml_files(paths: Iterable[str | Path]) -> list[tuple[Path, int]]:
    """(file, folder index) for every YAML file named or inside a named folder."""
    out = []
    for i, p in enumerate(paths):
        p = Path(p)
        if p.is_dir():
            out += [(f, i) for f in sorted([*p.glob("*.yaml"), *p.glob("*.yml")])]
        else:
            out.append((p, i))
    return out


class ShotLibrary:
    """Shots and modifiers by name. Build with :meth:`load`."""

    def __init__(self, shots: dict[str, Shot], modifiers: dict[str, Modifier], safe: SafePolicy | None = None,
                 problems: Problems | None = None, paths: Iterable[Path] = (), dirs: Iterable[Path] = ()):
        self.modifiers: dict[str, Modifier] = dict(modifiers)
        self._shots = {n: replace(s, library_modifiers=self.modifiers) for n, s in shots.items()}
        self.safe = safe or SafePolicy()
        self.problems = problems or Problems()
        #: every file the library was read from (watch these for hot reload)
        self.paths: list[Path] = list(paths)
        #: what :meth:`load` was given, so ``ShotLibrary.load(*lib.dirs)`` reloads it
        self.dirs: list[Path] = list(dirs)

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, *dirs: str | Path, strict: bool = True, base_modifiers: dict[str, Modifier] | None = None) -> "ShotLibrary":
        """Load shot folders (or files); no argument loads :data:`DEFAULT_DIR`."""
        dirs = tuple(Path(d) for d in dirs) or (DEFAULT_DIR,)
        problems = Problems()
        for d in dirs:
            if not d.exists():
                problems.add(Location(str(d)), "no such shot folder or file")
        shots: dict[str, Shot] = {}
        origin: dict[str, tuple[int, Location]] = {}
        modifiers: dict[str, Modifier] = dict(base_modifiers or {})
        safe_fields: dict = {}
        files = _yaml_files(d for d in dirs if d.exists())
        shot_docs = []
        for path, index in files:
            try:
                doc = load_yaml(path)
            except UserError as err:
                problems.add(err.location or Location(str(path)), err.message)
                continue
            if is_modifier_file(path):
                mods, safe = parse_modifier_file(doc, problems, Location(str(path), 1, 1))
                modifiers.update(mods)
                if safe:
                    safe_fields.update(safe)
                continue
            shot_docs.append(doc)
            shot = parse_shot(doc, path.stem, problems, Location(str(path), 1, 1))
            if shot is None:
                continue
            if shot.name in origin and origin[shot.name][0] == index:
                where = doc.value_loc("name") if "name" in doc else doc.location
                problems.add(where, f"duplicate shot name '{shot.name}' (also defined at {origin[shot.name][1]})")
                continue
            shots[shot.name] = shot
            origin[shot.name] = (index, shot.location)
        # a shot's overrides must name a modifier (checked for invalid shots too: one pass)
        for doc in shot_docs:
            section = doc.get("modifiers") if isinstance(doc, dict) else None
            if isinstance(section, dict):
                for name in section:
                    if name not in modifiers and name not in IDENTITY.values():
                        problems.add(section.loc_of(name),
                                     f"modifiers.{name}: unknown modifier '{name}'{did_you_mean(str(name), modifiers)}")
        problems.items.sort(key=lambda item: item[0])
        if strict:
            problems.raise_if_any()
        return cls(shots, modifiers, _safe_policy(safe_fields), problems, [p for p, _ in files], dirs)

    # ------------------------------------------------------------------ lookup
    @property
    def names(self) -> list[str]:
        """Shot names, sorted."""
        return sorted(self._shots)

    def get(self, name: str) -> Shot:
        """The shot called ``name``; KeyError with a did-you-mean otherwise."""
        try:
            return self._shots[name]
        except KeyError:
            raise KeyError(f"unknown shot '{name}'{did_you_mean(name, self._shots)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._shots

    def __iter__(self) -> Iterator[Shot]:
        return iter(self._shots[n] for n in self.names)

    def __len__(self) -> int:
        return len(self._shots)

    def modifier(self, name: str) -> Modifier:
        """The modifier called ``name`` (``tight``, ``high`` ...); KeyError with a did-you-mean otherwise."""
        try:
            return self.modifiers[name]
        except KeyError:
            raise KeyError(f"unknown modifier '{name}'{did_you_mean(name, self.modifiers)}") from None

    @property
    def modifier_names(self) -> list[str]:
        return sorted(self.modifiers)

    def modifier_values(self, axis: str) -> list[str]:
        """Values a tree may give ``axis`` (``framing`` or ``angle``), the identity first."""
        if axis not in IDENTITY:
            raise KeyError(f"unknown modifier axis '{axis}'{did_you_mean(axis, IDENTITY)}")
        return [IDENTITY[axis]] + sorted(n for n, m in self.modifiers.items() if m.axis == axis)

    def validate(self, problems: Problems | None = None) -> Problems:
        """Add this library's problems (from a ``strict=False`` load) to ``problems`` and return it."""
        problems = problems if problems is not None else Problems()
        problems.extend(self.problems)
        return problems

    # ------------------------------------------------------------------ recovery
    def safe_request(self, request: CameraRequest) -> CameraRequest:
        """The nearest framing that is always feasible: same subject, further away, 1x zoom,
        level look-at without pitch or orientation targets, track movement, calm weights.
        Keep-outs are kept: safety is never relaxed."""
        p = self.safe
        d = min(max(request.desired_distance() * p.distance_scale, p.min_distance), p.max_distance)
        w = replace(p.weights, smooth=max(p.weights.smooth, request.weights.smooth))
        half = math.radians(BASE_FOV_DEG) / 2.0
        return replace(
            request, distance=float(d), zoom=1.0,
            frame_fraction=float(request.subject_size / (2.0 * d * math.tan(half))),
            pitch=None, look_dir=None, image_target=(0.5, 0.5), weights=w,
            movement="track", orbit=None,
        )

    @staticmethod
    def hold_request(request: CameraRequest) -> CameraRequest:
        """``request`` frozen in place: no predicted subject motion (for holding on a lost subject)."""
        return replace(request, subject_velocity=np.zeros(3))

    def __repr__(self) -> str:
        return f"ShotLibrary(shots={self.names}, modifiers={self.modifier_names})"


def _safe_policy(fields: dict) -> SafePolicy:
    base = SafePolicy()
    if "weights" in fields:
        fields = {**fields, "weights": replace(base.weights, **fields["weights"])}
    return replace(base, **fields)


def check_shot_files(paths: Iterable[str | Path]) -> Problems:
    """Check shot and modifier files (or folders); every problem as ``file:line:col: message``.

    Shots may use the shipped modifiers (``tight``, ``high``) even when ``modifiers.yaml``
    is not among ``paths``.
    """
    paths = list(paths)
    base: dict[str, Modifier] = {}
    if not any(is_modifier_file(f) for f, _ in _yaml_files(p for p in map(Path, paths) if p.exists())):
        try:
            base = ShotLibrary.load(DEFAULT_DIR, strict=False).modifiers
        except UserError:  # pragma: no cover - the shipped files are tested
            base = {}
    return ShotLibrary.load(*paths, strict=False, base_modifiers=base).problems
