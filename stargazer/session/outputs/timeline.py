"""``timeline.png``: a session at a glance, after the paper's timeline figure (fig. 13).

Colour bands over time for the shot type, camera angle, framing and movement; the scenario's
expected shot right above what the director chose (with a strip marking where they
disagree); the instructor's cues as markers; and, when the session's video is given,
keyframes (the middle frame of each shot segment) above the bands, joined to their time::

    render_timeline("out/session.mcap", "out/timeline.png", keyframes_from="out/video.mp4")
    render_timeline(records, "t.png")          # {topic: [msg]} works too (see tracks.read_log)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .tracks import Segment, SessionTracks, runs

KIND_COLORS = {
    "instructor": "#4C72B0",
    "action": "#DD8452",
    "object": "#55A868",
    "orbit": "#8172B3",
    "truck": "#C44E52",
    "none": "#BBBBBB",
}
ANGLE_COLORS = {"standard": "#D9D9D9", "high": "#2A9D8F"}
FRAMING_COLORS = {"normal": "#D9D9D9", "tight": "#E9C46A"}
MOVEMENT_COLORS = {"track": "#E4E4E4", "static": "#F2F2F2", "orbit": "#8172B3", "truck": "#C44E52"}
CUE_STYLE = {  # marker, colour
    "raise_hand": ("^", "#4C72B0"),
    "point_left": ("<", "#55A868"),
    "point_right": (">", "#55A868"),
    "two_hand_point": ("D", "#8172B3"),
    "sweep": ("s", "#C44E52"),
    "hand_hidden": ("x", "#333333"),
    "speech_tight": ("P", "#E9A23B"),
    "speech_high": ("*", "#2A9D8F"),
    "speech_normal": ("o", "#777777"),
}
_EXTRA = ["#937860", "#DA8BC3", "#8C8C8C", "#CCB974", "#64B5CD"]


def _color(table: dict, value: str) -> str:
    if value not in table:
        table[value] = _EXTRA[len([k for k in table if k not in KIND_COLORS]) % len(_EXTRA)]
    return table[value]


def keyframe_times(tracks: SessionTracks, max_keyframes: int = 8) -> list[tuple[float, str]]:
    """``(t, label)`` at the middle of each shot segment (shot kind + framing + angle) that lasts
    at least 0.5 s (or 2 % of the session), keeping the longest ``max_keyframes``."""
    msgs = tracks.shot_msgs
    if not msgs:
        return []
    from .tracks import _shot_value

    vals = [f"{_shot_value(m, 'kind')}|{_shot_value(m, 'framing')}|{_shot_value(m, 'angle')}" for m in msgs]
    segs = runs([float(m["t"]) for m in msgs], vals, tracks.t_end, msgs)
    span = max(tracks.t_end - tracks.t_start, 1e-9)
    long_enough = [s for s in segs if s.duration >= min(0.5, 0.02 * span)]  # skip blips (a 50 ms hold)
    segs = long_enough or [s for s in segs if s.duration > 0]
    if len(segs) > max_keyframes:
        segs = sorted(sorted(segs, key=lambda s: -s.duration)[:max_keyframes], key=lambda s: s.t0)
    out = []
    for s in segs:
        kind, framing, angle = s.value.split("|")
        mods = [x for x in (framing if framing != "normal" else "", angle if angle != "standard" else "") if x]
        out.append((s.mid, kind + (" " + "+".join(mods) if mods else "")))
    return out


def _grab_frames(video, times: list[float], tracks: SessionTracks) -> list[np.ndarray | None]:
    from .video import read_frames, video_info

    info = video_info(video)
    fps = info["fps"] or 30.0
    ft = tracks.frame_times()
    if ft:
        idx_sorted = np.array(sorted(ft))
        t_sorted = np.array([ft[i] for i in idx_sorted])
        idx = [int(idx_sorted[int(np.argmin(np.abs(t_sorted - t)))]) for t in times]
    else:
        idx = [int(round((t - tracks.t_start) * fps)) for t in times]
    idx = [min(max(i, 0), max(info["frames"] - 1, 0)) for i in idx]
    got = dict(read_frames(video, idx))
    return [got.get(i) for i in idx]


def render_timeline(log: Any, out_png, keyframes_from=None, max_keyframes: int = 8, title: str | None = None,
                    video=None, cuts=None, expected_modifiers=None) -> Path:
    """Draw the timeline of the session ``log`` into ``out_png``; returns the path.

    ``keyframes_from`` (alias ``video``) is the session's video; without it the figure has no
    keyframe row.  ``cuts`` (``[(t0, t1), ...]``, see :mod:`stargazer.session.outputs.cut`) adds an
    "Auto-cut" row marking the footage the cut removes.  ``expected_modifiers``
    (``[(t0, t1, (framing, angle))]``; by default the log's scenario's
    ``expected_modifier_intervals()``) adds "Exp. angle" and "Exp. framing" rows above what the
    take did, and to the title the modifier agreement and the false modifier activations.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import ConnectionPatch, Patch
    from matplotlib.lines import Line2D

    tracks = SessionTracks.load(log)
    video = keyframes_from or video
    t0, t1 = tracks.t_start, max(tracks.t_end, tracks.t_start + 1e-3)
    span = t1 - t0

    kf = keyframe_times(tracks, max_keyframes) if video is not None and Path(video).exists() else []
    frames = _grab_frames(video, [t for t, _ in kf], tracks) if kf else []
    kf = [(t, lab, f) for (t, lab), f in zip(kf, frames) if f is not None]

    rows = []  # (label, segments, palette, height)
    expected = tracks.segments("expected")
    kinds = tracks.segments("kind")
    if expected:
        rows.append(("Expected shot", expected, KIND_COLORS, 1.0))
        rows.append(("Agreement", None, None, 0.35))
    from .metrics import modifier_agreement, scenario_expected_modifiers

    if expected_modifiers is None:
        expected_modifiers = scenario_expected_modifiers(tracks.meta.get("scenario"))
    exp_angle, exp_framing, mod_agree = [], [], None
    if expected_modifiers:
        exp_framing = runs([a for a, _, _ in expected_modifiers], [v[0] for _, _, v in expected_modifiers], t1)
        exp_angle = runs([a for a, _, _ in expected_modifiers], [v[1] for _, _, v in expected_modifiers], t1)
        mod_agree = modifier_agreement(tracks.shot_msgs, expected_modifiers, t1) if tracks.shot_msgs else None
    rows.append(("Shot type", kinds, KIND_COLORS, 1.0))
    if exp_angle:
        rows.append(("Exp. angle", exp_angle, ANGLE_COLORS, 0.5))
    rows.append(("Camera angle", tracks.segments("angle"), ANGLE_COLORS, 0.8))
    if exp_framing:
        rows.append(("Exp. framing", exp_framing, FRAMING_COLORS, 0.5))
    rows += [("Framing", tracks.segments("framing"), FRAMING_COLORS, 0.8),
             ("Movement", tracks.segments("movement"), MOVEMENT_COLORS, 0.8)]
    events = tracks.cue_events()
    if events:
        rows.append(("Cues", None, None, 0.8))
    if cuts is not None:
        rows.append(("Auto-cut", None, None, 0.6))

    # layout in inches: title, keyframes, bands, axis label, legend
    W = 14.0
    left, right = 1.25, 0.3
    title_h, axis_h, legend_h = 0.5, 0.55, 1.35
    band_h = sum(h for *_, h in rows) * 0.42
    n_kf = len(kf)
    if kf:
        aspect = kf[0][2].shape[0] / kf[0][2].shape[1]
        thumb_w = min((W - left - right) / n_kf - 0.12, 3.2)
        thumb_h = min(thumb_w * aspect, 2.0)
        thumb_w = thumb_h / aspect
        kf_h = thumb_h + 0.3 + 0.4  # image, caption, connector room
    else:
        kf_h = 0.0
    H = title_h + kf_h + band_h + axis_h + legend_h
    fig = plt.figure(figsize=(W, H), dpi=110)
    ax = fig.add_axes([left / W, (legend_h + axis_h) / H, (W - left - right) / W, band_h / H])
    y = 0.0
    yt, yl = [], []
    used: dict[str, dict[str, str]] = {"Shot type": {}, "Camera angle": dict(ANGLE_COLORS),
                                       "Framing": dict(FRAMING_COLORS), "Movement": {}}
    for label, segs, pal, h in reversed(rows):
        yc = y + h / 2
        if label == "Agreement":
            act = kinds
            for e in expected:
                for a in act:
                    lo, hi = max(a.t0, e.t0), min(a.t1, e.t1)
                    if hi > lo:
                        ax.broken_barh([(lo, hi - lo)], (y + 0.05, h - 0.1),
                                       facecolors="#6ABF69" if a.value == e.value else "#E05A5A", linewidth=0)
        elif label == "Auto-cut":
            spans = [(float(a), float(b) - float(a)) for a, b in cuts if b > a]
            ax.broken_barh([(t0, span)], (y + 0.1, h - 0.2), facecolors="#DDEEDD", linewidth=0)
            ax.broken_barh(spans, (y + 0.1, h - 0.2), facecolors="#555555", hatch="////", edgecolor="white",
                           linewidth=0)
            cut_s = sum(w for _, w in spans)
            label = f"Auto-cut\n({cut_s:.0f} of {span:.0f} s)"
        elif label == "Cues":
            ax.axhline(yc, color="#DDDDDD", lw=0.8, zorder=0)
            for t, name in events:
                m, c = CUE_STYLE.get(name, ("o", "#555555"))
                ax.plot([t], [yc], marker=m, color=c, ms=8, mec="white" if m != "x" else c, mew=0.8 if m != "x" else 2,
                        ls="none", zorder=3)
        else:
            for s in segs:
                c = _color(pal, s.value)
                ax.broken_barh([(s.t0, s.duration)], (y + 0.05, h - 0.1), facecolors=c, edgecolor="white", linewidth=0.6)
                key = "Shot type" if label in ("Expected shot", "Shot type") else {"Exp. angle": "Camera angle", "Exp. framing": "Framing"}.get(label, label)
                used[key][s.value] = c
                if label in ("Expected shot", "Shot type") and s.duration > 0.06 * span:
                    ax.text(s.mid, yc, s.value, ha="center", va="center", fontsize=8, color="white", weight="bold",
                            clip_on=True)
        yt.append(yc)
        yl.append(label)
        y += h
    ax.set_ylim(0, y)
    ax.set_xlim(t0, t1)
    ax.set_yticks(yt, yl, fontsize=10)
    ax.tick_params(axis="y", length=0)
    ax.set_xlabel("session time (s)", fontsize=10)
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    ax.grid(axis="x", color="#EEEEEE", lw=0.8)
    ax.set_axisbelow(True)

    # legend below the axis: one column per group
    order = {k: i for i, k in enumerate(list(KIND_COLORS) + list(MOVEMENT_COLORS))}
    groups = [(g, [Patch(facecolor=c, edgecolor="#999999", lw=0.5, label=v)
                   for v, c in sorted(table.items(), key=lambda vc: order.get(vc[0], len(order)))])
              for g, table in used.items() if table]
    if expected:
        groups.append(("Agreement", [Patch(facecolor="#6ABF69", label="matches expected"),
                                     Patch(facecolor="#E05A5A", label="differs")]))
    if cuts is not None:
        groups.append(("Auto-cut", [Patch(facecolor="#DDEEDD", label="kept"),
                                    Patch(facecolor="#555555", hatch="////", edgecolor="white", label="cut (transition)")]))
    if events:
        names = list(dict.fromkeys(n for _, n in events))
        groups.append(("Cues", [Line2D([], [], marker=CUE_STYLE.get(n, ("o", "#555"))[0],
                                       color=CUE_STYLE.get(n, ("o", "#555"))[1], ls="none", ms=7, label=n)
                                for n in names]))
    rows_per_col = max(len(h) for _, h in groups) + 1
    handles, headers = [], set()
    for g, hs in groups:
        headers.add(len(handles))
        handles.append(Patch(color="none", label=g))
        handles += hs
        handles += [Patch(color="none", label="")] * (rows_per_col - 1 - len(hs))
    leg = fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(left / W, (legend_h - 0.05) / H),
                     ncol=len(groups), frameon=False, fontsize=8.5, handlelength=1.3, handleheight=0.9,
                     columnspacing=2.5, borderaxespad=0)
    for i, txt in enumerate(leg.get_texts()):
        if i in headers:
            txt.set_fontweight("bold")

    # keyframes, evenly spaced above the bands, joined to their time
    if kf:
        slot = (W - left - right) / n_kf
        kb = (legend_h + axis_h + band_h + 0.4) / H
        for i, (t, lab, img) in enumerate(kf):
            x = left + i * slot + (slot - thumb_w) / 2
            kax = fig.add_axes([x / W, kb, thumb_w / W, thumb_h / H])
            kax.imshow(img, aspect="auto")  # the box has the video's aspect ratio
            kax.set_xticks([])
            kax.set_yticks([])
            kind = lab.split()[0]
            for sp in kax.spines.values():
                sp.set_edgecolor(KIND_COLORS.get(kind, "#555555"))
                sp.set_linewidth(3)
            kax.set_title(f"{t:.1f} s \u00b7 {lab}", fontsize=8.5, pad=3)
            con = ConnectionPatch(xyA=(0.5, 0.0), coordsA=kax.transAxes, xyB=(t, y), coordsB=ax.transData,
                                  color="#888888", lw=0.8)
            fig.add_artist(con)
            ax.plot([t], [y], marker="v", color="#888888", ms=5, clip_on=False)

    meta = tracks.meta
    agree = tracks.agreement()
    parts = [title or "Session timeline"]
    if meta.get("scenario"):
        parts.append(f"scenario {Path(str(meta['scenario'])).stem}")
    if meta.get("tree"):
        parts.append(f"tree {Path(str(meta['tree'])).name}")
    parts.append(f"{span:.0f} s")
    if agree is not None:
        parts.append(f"shots {100 * agree:.0f} % as expected")
    if mod_agree is not None:
        parts.append(f"modifiers {100 * mod_agree['combined']:.0f} %, {mod_agree['false_activations']} false")
    fig.text(left / W, 1 - 0.3 / H, "  \u00b7  ".join(parts), ha="left", va="center", fontsize=11, weight="bold")
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
