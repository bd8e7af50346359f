"""``stargazer cut DIR``: cut the camera's transitions between shots out of a session's video.

Reads ``DIR/session.mcap``, writes ``DIR/cuts.json`` (the cut intervals, the transitions behind
them and the thresholds used), ``DIR/cuts.edl`` (CMX 3600 list of the kept footage) and
``DIR/timeline_cut.png`` (the session timeline with an auto-cut row), and
renders ``DIR/video_cut.mp4`` from ``DIR/video.mp4`` (and ``video_overlay_cut.mp4`` from
``video_overlay.mp4`` when the session recorded the monitor overlay).  Thresholds: see
:mod:`stargazer.session.outputs.cut`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from stargazer.errors import UserError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .cut import CutParams

    d = CutParams()
    parser.add_argument("dir", metavar="DIR", help="a session output directory (holds session.mcap, video.mp4)")
    parser.add_argument("--framing-tol", type=float, default=d.framing_tol, metavar="F",
                        help=f"settled when the framing error is at most F of the frame width (default {d.framing_tol})")
    parser.add_argument("--speed-tol", type=float, default=d.linear_speed_tol, metavar="M/S",
                        help=f"... and the camera moves at most this fast (default {d.linear_speed_tol} m/s)")
    parser.add_argument("--angular-tol", type=float, default=d.angular_speed_tol, metavar="RAD/S",
                        help=f"... and turns at most this fast (default {d.angular_speed_tol} rad/s)")
    parser.add_argument("--hold", type=float, default=d.hold, metavar="S",
                        help=f"for at least S seconds (default {d.hold})")
    parser.add_argument("--max-cut", type=float, default=d.max_cut, metavar="S",
                        help=f"never cut more than S seconds per transition (default {d.max_cut})")
    parser.add_argument("--min-cut", type=float, default=d.min_cut, metavar="S",
                        help=f"drop cuts shorter than S seconds (default {d.min_cut})")
    parser.add_argument("--no-render", action="store_true", help="write the cut list only, no video")
    parser.add_argument("--no-timeline", action="store_true", help="do not draw timeline_cut.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from .cut import CutParams, render_cut, transitions, write_cuts
    from .tracks import SessionTracks

    d = Path(args.dir)
    if d.is_file():  # DIR/session.mcap given
        log, d = d, d.parent
    else:
        log = d / "session.mcap"
    if not log.exists():
        raise UserError(f"no session log here (expected {log}); run `stargazer run --out {d}` first")
    try:
        params = CutParams(framing_tol=args.framing_tol, linear_speed_tol=args.speed_tol,
                           angular_speed_tol=args.angular_tol, hold=args.hold, max_cut=args.max_cut,
                           min_cut=args.min_cut)
    except ValueError as err:
        raise UserError(str(err)) from None
    tracks = SessionTracks.load(log)
    if not tracks.shot_msgs:
        raise UserError(f"{log}: the log has no /director/shot messages, so there is nothing to cut")
    trans = transitions(tracks, params)
    fps = 30.0
    video = d / "video.mp4"
    if video.exists():
        from .video import video_info

        fps = video_info(video)["fps"] or fps
    doc = write_cuts(d / "cuts.json", trans, params, t_start=tracks.t_start, t_end=tracks.t_end, fps=fps,
                     edl_path=d / "cuts.edl", clip="video.mp4")
    unsettled = sum(1 for x in trans if not x.settled)
    print(f"{len(trans)} shot changes -> {len(doc['cuts'])} cuts, {doc['cut_s']:.1f} s of {doc['duration_s']:.1f} s"
          + (f" ({unsettled} never settled within --max-cut)" if unsettled else ""))
    for c in doc["cuts"]:
        print(f"  cut {c['t0']:8.2f} .. {c['t1']:8.2f} s")
    print(f"wrote {d / 'cuts.json'} and {d / 'cuts.edl'}")
    if not args.no_timeline:
        from .timeline import render_timeline

        video = d / "video.mp4"
        render_timeline(tracks, d / "timeline_cut.png", keyframes_from=video if video.exists() else None,
                        cuts=[(c["t0"], c["t1"]) for c in doc["cuts"]])
        print(f"wrote {d / 'timeline_cut.png'} (the timeline with the cuts marked)")
    if args.no_render:
        return 0
    cuts = [(c["t0"], c["t1"]) for c in doc["cuts"]]
    times = tracks.frame_times() or None
    rendered = False
    for src, dst in (("video.mp4", "video_cut.mp4"), ("video_overlay.mp4", "video_overlay_cut.mp4")):
        if not (d / src).exists():
            continue
        from ..progress import Progress

        bar = Progress(total=None, label=f"rendering {dst}", unit="frames", enabled=not args.quiet)

        def progress(i, n, _bar=bar):
            _bar.total = n or None
            _bar.update(i)

        res = render_cut(d / src, cuts, d / dst, frame_times=times, progress=progress)
        bar.close()
        print(f"wrote {d / dst}: {res['frames_out']} of {res['frames_in']} frames kept")
        rendered = True
    if not rendered:
        print(f"no video.mp4 in {d} (session ran with --no-video?): cut list only")
    return 0
