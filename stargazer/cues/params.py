"""Detector parameters: ``detectors.yaml`` defaults, overridable by a user file.

::

    p = DetectorParams.load()                    # the shipped defaults
    p = DetectorParams.load("my_detectors.yaml") # defaults updated by the file's keys
    p = DetectorParams.load({"pointing": {"on_frames": 2}})
    p.pointing.on_frames                         # 2

A user file may set any subset; unknown sections or keys, wrong types and out-of-range values
raise :class:`~stargazer.errors.UserError` listing every problem as ``file:line:col``.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any, Mapping

from ..errors import Location, Problems, UserError, did_you_mean
from ..yamlsrc import LocDict, load_yaml

DEFAULTS_PATH = Path(__file__).resolve().parent / "detectors.yaml"

#: keys whose values are integers >= 1
_INTS = {("pointing", "on_frames"), ("pointing", "off_frames"), ("raise_hand", "min_frames")}
#: keys whose values are fractions in [0, 1]
_FRACTIONS = {("pointing", "threshold"), ("pointing", "release_threshold"), ("sweep", "min_straightness"),
              ("sweep", "confirm_fraction")}
#: keys that are [x, y, z]
_POINTS = {("facing", "camera"), ("landmark_camera", "position"), ("landmark_camera", "look_at"),
           ("landmark_camera", "down")}
#: keys whose values are one of a few words
_CHOICES = {("pointing", "focus"): ("ray", "paper"), ("hands", "landmarks"): ("fuse", "off")}
#: keys that may be negative
_SIGNED = {("raise_hand", "margin"), ("raise_hand", "release_margin")}


class DetectorParams(SimpleNamespace):
    """Sections as attributes, each a namespace of values (``p.sweep.min_speed``)."""

    @classmethod
    def load(cls, override: str | Path | Mapping | None = None) -> "DetectorParams":
        base = load_yaml(DEFAULTS_PATH)
        data = {sec: dict(vals) for sec, vals in base.items()}
        if override is not None:
            if isinstance(override, (str, Path)):
                doc = load_yaml(override)
                where = str(override)
            else:
                doc, where = override, "<params>"
            _merge(data, doc, where)
        return cls(**{sec: SimpleNamespace(**vals) for sec, vals in data.items()})

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {sec: dict(vars(ns)) for sec, ns in vars(self).items()}


def _merge(data: dict, doc: Any, where: str) -> None:
    problems = Problems()
    top = getattr(doc, "location", Location(where))
    if not isinstance(doc, Mapping):
        raise UserError("detector parameters must be a mapping of sections", top)
    for sec, vals in doc.items():
        sloc = doc.loc_of(sec) if isinstance(doc, LocDict) else top
        if sec not in data:
            problems.add(sloc, f"unknown section '{sec}'{did_you_mean(str(sec), data)}; sections: {', '.join(data)}")
            continue
        if not isinstance(vals, Mapping):
            problems.add(sloc, f"section '{sec}' must be a mapping of parameters")
            continue
        for key, v in vals.items():
            kloc = vals.loc_of(key) if isinstance(vals, LocDict) else sloc
            vloc = vals.value_loc(key) if isinstance(vals, LocDict) else sloc
            if key not in data[sec]:
                problems.add(kloc, f"unknown parameter '{sec}.{key}'{did_you_mean(str(key), data[sec])}")
                continue
            msg = _check(sec, key, v)
            if msg:
                problems.add(vloc, f"'{sec}.{key}' {msg}, got {v!r}")
                continue
            data[sec][key] = list(map(float, v)) if (sec, key) in _POINTS else v
    for sec in data:  # cross-field sanity
        p = data[sec]
        if sec == "hands" and p["spread_min"] > p["spread_max"]:
            problems.add(top, "'hands.spread_min' must not exceed 'hands.spread_max'")
        if sec == "pointing" and p["release_threshold"] > p["threshold"]:
            problems.add(top, "'pointing.release_threshold' must not exceed 'pointing.threshold'")
    problems.raise_if_any()


def _check(sec: str, key: str, v: Any) -> str | None:
    import math

    if (sec, key) in _CHOICES:
        words = _CHOICES[(sec, key)]
        return None if v in words else f"must be one of {', '.join(words)}{did_you_mean(str(v), words)}"
    if (sec, key) in _POINTS:
        ok = isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                          and math.isfinite(x) for x in v)
        return None if ok else "must be a list of 3 numbers"
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return "must be a number"
    if (sec, key) in _INTS:
        return None if isinstance(v, int) and v >= 1 else "must be a whole number >= 1"
    if (sec, key) in _FRACTIONS:
        return None if 0.0 <= v <= 1.0 else "must be between 0 and 1"
    if (sec, key) not in _SIGNED and v < 0:
        return "must not be negative"
    return None
