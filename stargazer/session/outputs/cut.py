"""Auto-cut: remove the camera's transitions between shots from a session's video.

The paper's discussion (sec. 7.2) suggests removing "parts of the footage where the robot
transitions from tracking one subject to another ... based on the robots' state history".
A **transition** starts when the director changes the shot (name, kind, framing or angle on
``/director/shot``) and ends when the camera has **settled**: for ``hold`` seconds

* the framing error of the real camera (``/planner`` ``framing_error_actual``, else the
  plan's ``framing_error``; fraction of the frame width) is at most ``framing_tol``
  (0.05, the settle tolerance of the metrics), and
* the camera has calmed down: its speed is at most ``linear_speed_tol`` (0.10 m/s) and its
  turn rate at most ``angular_speed_tol`` (0.25 rad/s), from the camera poses of consecutive
  ``/robot/state`` samples.  A camera following the hands keeps moving slowly; a transition
  moves it at 0.3-0.6 m/s and about 1 rad/s.  Orbit and truck shots move on purpose, so for
  them only the framing counts.

A transition that has not settled after ``max_cut`` seconds (or when the next shot change
comes) is cut up to there.  Cuts shorter than ``min_cut`` are dropped; cuts less than
``merge_gap`` apart are merged so no sliver of video is left between them.

::

    cuts = cut_list("out/session.mcap")            # [(0.0, 1.3), (4.0, 5.2), ...]
    write_cuts("out/cuts.json", transitions("out/session.mcap"), fps=30)   # + cuts.edl
    render_cut("out/video.mp4", cuts, "out/video_cut.mp4", frame_times=...)

``stargazer cut DIR`` does all of it.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .overlay import MOVING_KINDS
from .tracks import SessionTracks, _shot_value


@dataclass(frozen=True)
class CutParams:
    """Thresholds that decide when a transition is over (all documented in the module)."""

    framing_tol: float = 0.05         # framing error, fraction of frame width (= metrics' settle tolerance)
    linear_speed_tol: float = 0.10    # camera speed, m/s (a camera following hands moves slower)
    angular_speed_tol: float = 0.25   # camera angular speed, rad/s (about 14 deg/s)
    hold: float = 0.3                 # the settled condition must hold this long, s
    max_cut: float = 5.0              # longest single cut, s
    min_cut: float = 0.2              # shorter cuts are not worth a jump cut, s
    merge_gap: float = 0.5            # cuts closer than this are merged, s

    def __post_init__(self):
        for k, v in asdict(self).items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"CutParams.{k} must be a finite number >= 0, got {v!r}")


@dataclass(frozen=True)
class Transition:
    """One cut: from the shot change at ``t0`` to ``t1`` (settled, or given up on)."""

    t0: float
    t1: float
    from_shot: str | None
    to_shot: str
    cue: str | None
    settled: bool

    def to_dict(self) -> dict:
        return {"t0": round(self.t0, 4), "t1": round(self.t1, 4), "duration": round(self.t1 - self.t0, 4),
                "from": self.from_shot, "to": self.to_shot, "cue": self.cue, "settled": self.settled}


def camera_speeds(tracks: SessionTracks, max_rate: float = 100.0, kin=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, linear m/s, angular rad/s)`` of the camera between consecutive ``/robot/state``
    samples (camera poses by forward kinematics of the measured ``q``, thinned to ``max_rate``;
    differencing poses is robust to noisy ``dq``).  Without robot states, the ``/planner``
    ``camera_position`` differences (linear only)."""
    t, q, _dq = tracks.robot_series()
    if len(t) >= 2:
        keep = [0]
        for i in range(1, len(t)):
            if t[i] - t[keep[-1]] >= 1.0 / max_rate - 1e-9:
                keep.append(i)
        t, q = t[keep], q[keep]
        if kin is None:
            from stargazer.robot.kinematics import default_kinematics

            kin = default_kinematics()
        T = np.array([kin.camera_pose(qi) for qi in q])
        dt = np.maximum(np.diff(t), 1e-6)
        lin = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1) / dt
        rel = np.einsum("nji,njk->nik", T[:-1, :3, :3], T[1:, :3, :3])  # R_prev^T R_next
        cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
        ang = np.arccos(cos) / dt
        return t, np.concatenate([[0.0], lin]), np.concatenate([[0.0], ang])
    msgs = [m for m in tracks.records.get("/planner", []) if m.get("camera_position") is not None]
    if len(msgs) >= 2:
        t = np.array([float(m["t"]) for m in msgs])
        p = np.array([np.asarray(m["camera_position"], float)[:3] for m in msgs])
        dt = np.maximum(np.diff(t), 1e-6)
        lin = np.concatenate([[0.0], np.linalg.norm(np.diff(p, axis=0), axis=1) / dt])
        return t, lin, np.zeros(len(t))
    return np.zeros(0), np.zeros(0), np.zeros(0)


def _held(ts: np.ndarray, xs: np.ndarray, t: float) -> float:
    """Sample-and-hold value of series ``xs`` at time ``t`` (NaN before the first sample)."""
    i = int(np.searchsorted(ts, t, side="right")) - 1
    return float(xs[i]) if i >= 0 else math.nan


def transitions(log: Any, params: CutParams | None = None, kin=None) -> list[Transition]:
    """Every shot change and when the camera settled after it (before merging)."""
    p = params or CutParams()
    tr = SessionTracks.load(log)
    tp, fe = tr.planner_series()
    ts, lin, ang = camera_speeds(tr, kin=kin)
    changes = tr.shot_changes()
    out: list[Transition] = []
    for k, (tc, prev, msg) in enumerate(changes):
        t_next = changes[k + 1][0] if k + 1 < len(changes) else tr.t_end
        limit = min(tc + p.max_cut, t_next)
        moving_ok = _shot_value(msg, "kind") in MOVING_KINDS or _shot_value(msg, "movement") in MOVING_KINDS
        # evaluate at every planner and robot sample strictly after the change
        grid = np.unique(np.concatenate([tp[(tp > tc) & (tp <= limit)], ts[(ts > tc) & (ts <= limit)]]))
        settle = None
        run_start = None
        for t in grid:
            e = _held(tp, fe, t) if len(tp) else 0.0
            ok = not math.isnan(e) and e <= p.framing_tol
            if ok and len(ts) and not moving_ok:
                ok = _held(ts, lin, t) <= p.linear_speed_tol and _held(ts, ang, t) <= p.angular_speed_tol
            if ok:
                if run_start is None:
                    run_start = t
                if t - run_start >= p.hold - 1e-9:
                    settle = run_start
                    break
            else:
                run_start = None
        if settle is None and run_start is not None and limit >= tr.t_end - 1e-9:
            settle = run_start  # settled as the session ended
        t1 = settle if settle is not None else limit
        out.append(Transition(tc, float(t1), None if prev is None else str(prev.get("shot") or prev.get("kind")),
                              str(msg.get("shot") or msg.get("kind")), msg.get("cue"), settle is not None))
    return out


def merge(intervals: Sequence[tuple[float, float]], params: CutParams | None = None) -> list[tuple[float, float]]:
    """Merge overlapping/near intervals (gap < ``merge_gap``) and drop ones < ``min_cut``."""
    p = params or CutParams()
    merged: list[list[float]] = []
    for t0, t1 in sorted((float(a), float(b)) for a, b in intervals if b > a):
        if merged and t0 - merged[-1][1] < p.merge_gap:
            merged[-1][1] = max(merged[-1][1], t1)
        else:
            merged.append([t0, t1])
    return [(a, b) for a, b in merged if b - a >= p.min_cut]


def cut_list(log: Any, params: CutParams | None = None, kin=None) -> list[tuple[float, float]]:
    """The intervals ``[(t0, t1), ...]`` (session seconds) to cut out of the video."""
    p = params or CutParams()
    return merge([(x.t0, x.t1) for x in transitions(log, p, kin=kin)], p)


def kept(cuts: Sequence[tuple[float, float]], t_start: float, t_end: float) -> list[tuple[float, float]]:
    """The complement of ``cuts`` within ``[t_start, t_end]``."""
    out = []
    t = t_start
    for a, b in sorted(cuts):
        if a > t:
            out.append((t, min(a, t_end)))
        t = max(t, b)
    if t < t_end:
        out.append((t, t_end))
    return [(a, b) for a, b in out if b > a]


def _timecode(seconds: float, fps: float) -> str:
    fr = int(round(max(seconds, 0.0) * fps))
    f = int(round(fps))
    hh, rem = divmod(fr, 3600 * f)
    mm, rem = divmod(rem, 60 * f)
    ss, ff = divmod(rem, f)
    return f"{hh:02d}:{mm:02d}:{ss:02d}:{ff:02d}"


def edl_text(keep: Sequence[tuple[float, float]], fps: float, clip: str = "video.mp4", title: str = "video_cut") -> str:
    """A CMX 3600 edit decision list that assembles the ``keep`` intervals of ``clip``."""
    lines = [f"TITLE: {title}", "FCM: NON-DROP FRAME", ""]
    rec = 0.0
    for i, (a, b) in enumerate(keep, 1):
        lines.append(f"{i:03d}  AX       V     C        {_timecode(a, fps)} {_timecode(b, fps)} "
                     f"{_timecode(rec, fps)} {_timecode(rec + b - a, fps)}")
        lines.append(f"* FROM CLIP NAME: {clip}")
        rec += b - a
    return "\n".join(lines) + "\n"


def write_cuts(path, trans: Sequence[Transition], params: CutParams | None = None, t_start: float = 0.0,
               t_end: float | None = None, fps: float = 30.0, edl_path=None, clip: str = "video.mp4") -> dict:
    """Write ``cuts.json`` (merged cuts, the transitions behind them, thresholds) and, with
    ``edl_path``, an EDL of the kept footage.  Returns the JSON document."""
    p = params or CutParams()
    cuts = merge([(x.t0, x.t1) for x in trans], p)
    if t_end is None:
        t_end = max([b for _, b in cuts] + [x.t1 for x in trans] + [t_start])
    keep = kept(cuts, t_start, t_end)
    doc = {
        "cuts": [{"t0": round(a, 4), "t1": round(b, 4)} for a, b in cuts],
        "transitions": [x.to_dict() for x in trans],
        "kept": [{"t0": round(a, 4), "t1": round(b, 4)} for a, b in keep],
        "duration_s": round(t_end - t_start, 4),
        "cut_s": round(sum(b - a for a, b in cuts), 4),
        "params": asdict(p),
    }
    Path(path).write_text(json.dumps(doc, indent=2) + "\n")
    if edl_path is not None:
        Path(edl_path).write_text(edl_text(keep, fps, clip=clip))
    return doc


def load_cuts(path) -> list[tuple[float, float]]:
    """Read the ``cuts`` of a ``cuts.json`` file."""
    doc = json.loads(Path(path).read_text())
    return [(float(c["t0"]), float(c["t1"])) for c in doc["cuts"]]


def render_cut(video_in, cuts: Sequence[tuple[float, float]], video_out,
               frame_times: Mapping[int, float] | Sequence[float] | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict:
    """Copy ``video_in`` to ``video_out`` without the frames whose time falls in a cut.

    A frame's time is ``frame_times[index]`` (from the log's ``/camera/frame``) or, without
    it, ``index / fps``.  Returns ``{"frames_in", "frames_out", "fps"}``.
    """
    import cv2

    from .video import VideoRecorder

    cap = cv2.VideoCapture(str(video_in))
    if not cap.isOpened():
        raise FileNotFoundError(f"{video_in}: cannot open video")
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    spans = sorted((float(a), float(b)) for a, b in cuts)
    starts = np.array([a for a, _ in spans])

    def time_of(i: int) -> float:
        if frame_times is not None:
            try:
                return float(frame_times[i])
            except (KeyError, IndexError):
                pass
        return i / fps

    def in_cut(t: float) -> bool:
        k = int(np.searchsorted(starts, t, side="right")) - 1
        return k >= 0 and spans[k][0] <= t < spans[k][1]

    rec = VideoRecorder(video_out, fps, size)
    i = 0
    try:
        while True:
            ok, img = cap.read()
            if not ok:
                break
            if not in_cut(time_of(i)):
                rec.write(img, time_of(i), bgr=True)
            i += 1
            if progress and (i % 30 == 0):
                progress(i, total)
    finally:
        cap.release()
        rec.close()
    if progress:
        progress(i, total)
    return {"frames_in": i, "frames_out": rec.frames, "fps": fps}
