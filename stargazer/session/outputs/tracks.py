"""Time series and segments read back from a session log, for the timeline figure and auto-cut.

A session log (``session.mcap``, JSON channels; topics in ``docs``/APIS: ``/director/shot``,
``/expected``, ``/planner``, ``/robot/state``, ``/camera/frame``, ``/cues`` ...) becomes a
:class:`SessionTracks`::

    tr = SessionTracks.load("out/session.mcap")       # or the output directory, or records
    tr.segments("kind")       # [Segment(t0=0.0, t1=4.1, value="action", info={...}), ...]
    tr.segments("expected")   # what the scenario expected, same form
    tr.agreement()            # fraction of time kind == expected
    tr.cue_events()           # [(t, "point_right"), ...] rising edges of the cue flags

``read_log`` accepts a path to an ``.mcap`` file, a directory holding ``session.mcap``, a
``{topic: [message, ...]}`` dict, or an iterable of ``(topic, message)`` pairs, so tests and
live sessions can pass records directly.  A log cut short (killed session) is read up to its
last complete record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from .overlay import movement_of

#: cue flags shown as events (rising edges) on the timeline and the monitor
EVENT_FLAGS = ("raise_hand", "point_left", "point_right", "two_hand_point", "sweep", "hand_hidden",
               "speech_tight", "speech_high", "speech_normal")

#: shot attributes :meth:`SessionTracks.segments` knows
ATTRIBUTES = ("kind", "shot", "framing", "angle", "movement", "expected")

Records = dict[str, list[dict]]


def _mcap_path(src: Path) -> Path:
    if src.is_dir():
        src = src / "session.mcap"
    if not src.exists():
        raise FileNotFoundError(f"{src}: no such session log")
    return src


def read_log(src: Any, topics: Iterable[str] | None = None) -> Records:
    """Read a session log into ``{topic: [message dict, ...]}``, each list sorted by ``t``."""
    wanted = set(topics) if topics is not None else None
    out: Records = {}
    if isinstance(src, (str, Path)):
        from .log import read_topics  # SESSION-CORE's reader: tolerates a truncated (killed) log

        path = _mcap_path(Path(src))
        out = {tp: [m for m in msgs if isinstance(m, dict)] for tp, msgs in
               read_topics(path, list(wanted) if wanted is not None else None).items()}
    elif isinstance(src, Mapping):
        for topic, msgs in src.items():
            if wanted is None or topic in wanted:
                out[topic] = [dict(m) for m in msgs]
    else:
        for topic, msg in src:
            if wanted is None or topic in wanted:
                out.setdefault(topic, []).append(dict(msg))
    for msgs in out.values():
        msgs.sort(key=lambda m: float(m.get("t", 0.0)))
    return out


@dataclass(frozen=True)
class Segment:
    """``value`` held from ``t0`` to ``t1`` (seconds); ``info`` is the message that started it."""

    t0: float
    t1: float
    value: str
    info: Mapping = field(default_factory=dict, compare=False)

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    @property
    def mid(self) -> float:
        return 0.5 * (self.t0 + self.t1)


def _shot_value(msg: Mapping, attr: str) -> str:
    mods = msg.get("modifiers") or {}
    if attr == "framing":
        return str(mods.get("framing") or msg.get("framing") or "normal")
    if attr == "angle":
        return str(mods.get("angle") or msg.get("angle") or "standard")
    if attr == "movement":
        return movement_of(msg)
    if attr == "kind":
        return str(msg.get("kind") or msg.get("shot") or "none")
    return str(msg.get(attr) or "none")


def runs(times: list[float], values: list[str], t_end: float, infos: list | None = None) -> list[Segment]:
    """Run-length segments of ``values`` sampled at ``times``; the last one ends at ``t_end``."""
    segs: list[Segment] = []
    for i, (t, v) in enumerate(zip(times, values)):
        if segs and segs[-1].value == v:
            continue
        if segs:
            segs[-1] = Segment(segs[-1].t0, t, segs[-1].value, segs[-1].info)
        segs.append(Segment(t, t, v, infos[i] if infos else {}))
    if segs:
        segs[-1] = Segment(segs[-1].t0, max(t_end, segs[-1].t0), segs[-1].value, segs[-1].info)
    return [s for s in segs if s.t1 > s.t0 or s is segs[-1]]


class SessionTracks:
    """The parts of a session log the media tools need, as segments and arrays."""

    def __init__(self, records: Records):
        self.records = records
        ts = [float(m["t"]) for msgs in records.values() for m in msgs if "t" in m]
        self.t_start = min([0.0] + ts)
        self.t_end = max(ts) if ts else 0.0
        self.shot_msgs = records.get("/director/shot", [])
        self.meta = (records.get("/session/meta") or [{}])[0]

    @classmethod
    def load(cls, src: Any) -> "SessionTracks":
        if isinstance(src, SessionTracks):
            return src
        return cls(read_log(src))

    def segments(self, attr: str) -> list[Segment]:
        """Segments of a shot attribute (``kind``, ``shot``, ``framing``, ``angle``,
        ``movement``) or of the scenario's ``expected`` shot kind."""
        if attr not in ATTRIBUTES:
            raise ValueError(f"unknown attribute {attr!r}; one of {ATTRIBUTES}")
        if attr == "expected":
            msgs = self.records.get("/expected", [])
            return runs([float(m["t"]) for m in msgs], [str(m.get("shot") or "none") for m in msgs], self.t_end, msgs)
        msgs = self.shot_msgs
        return runs([float(m["t"]) for m in msgs], [_shot_value(m, attr) for m in msgs], self.t_end, msgs)

    def shot_changes(self) -> list[tuple[float, Mapping | None, Mapping]]:
        """``(t, previous message or None, new message)`` whenever shot, kind, framing or angle change."""
        out = []
        prev = None
        for m in self.shot_msgs:
            key = tuple(_shot_value(m, a) for a in ("shot", "kind", "framing", "angle"))
            pkey = None if prev is None else tuple(_shot_value(prev, a) for a in ("shot", "kind", "framing", "angle"))
            if key != pkey:
                out.append((float(m["t"]), prev, m))
            prev = m
        return out

    def agreement(self) -> float | None:
        """Fraction of the time (where an expectation exists) the shot kind matches it."""
        exp = self.segments("expected")
        act = self.segments("kind")
        if not exp or not act:
            return None
        total = match = 0.0
        for e in exp:
            total += e.duration
            for a in act:
                lo, hi = max(a.t0, e.t0), min(a.t1, e.t1)
                if hi > lo and a.value == e.value:
                    match += hi - lo
        return match / total if total > 0 else None

    def cue_events(self, flags: Iterable[str] = EVENT_FLAGS) -> list[tuple[float, str]]:
        """Rising edges of the event flags on ``/cues``, plus the cues ``/director/shot`` names."""
        flags = tuple(flags)
        events: list[tuple[float, str]] = []
        prev: dict[str, bool] = {}
        for m in self.records.get("/cues", []):
            fl = m.get("flags") or {}
            for name in flags:
                on = bool(fl.get(name))
                if on and not prev.get(name):
                    events.append((float(m["t"]), name))
                prev[name] = on
        if not events:
            for m in self.shot_msgs:
                if m.get("cue"):
                    events.append((float(m["t"]), str(m["cue"])))
        return sorted(events)

    def planner_series(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, framing error)`` of the real camera (``framing_error_actual``, or the plan's
        ``framing_error`` in logs without it); a missing error (subject lost) is NaN."""
        msgs = self.records.get("/planner", [])
        key = "framing_error_actual" if any("framing_error_actual" in m for m in msgs) else "framing_error"
        t = np.array([float(m["t"]) for m in msgs])
        fe = np.array([_num(m.get(key)) for m in msgs])
        return t, fe

    def robot_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, q, dq)`` from ``/robot/state`` (q, dq are Nx7)."""
        msgs = [m for m in self.records.get("/robot/state", []) if m.get("q") is not None]
        if not msgs:
            return np.zeros(0), np.zeros((0, 7)), np.zeros((0, 7))
        t = np.array([float(m["t"]) for m in msgs])
        q = np.array([np.asarray(m["q"], float).reshape(-1)[:7] for m in msgs])
        dq = np.array([np.asarray(m.get("dq") or np.zeros(7), float).reshape(-1)[:7] for m in msgs])
        return t, q, dq

    def frame_times(self) -> dict[int, float]:
        """``{frame index: session time}`` from ``/camera/frame``."""
        return {int(m.get("index", i)): float(m["t"]) for i, m in enumerate(self.records.get("/camera/frame", []))}


def _num(v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x if math.isfinite(x) else math.nan
