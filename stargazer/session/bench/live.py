"""``stargazer bench live``: a live UDP take at 30 Hz, with video: does it keep the wall clock?

A sender thread streams the smoke scenario's instructor as JSON states at 30 Hz over loopback
into ``stargazer run --source udp``'s source, on the sender's own clock; the session runs
with video (the render worker) on these cores.  Reported, in one run:

* **stamps against arrival**: each frame's session-clock stamp minus its true arrival time
  (the send time mapped onto the session clock; loopback adds ~0.05 ms), ours (each frame's
  own arrival stamp) beside the baseline of stamping every frame of a poll with the tick's
  time (what the session did before);
* **distinct stamps**: frames that share a stamp look like a slower sensor to the detectors;
* **lag** behind the wall clock at the planner ticks, p50 / p99 / max (``metrics.live``);
* **dropped video frames**: pictures the take skipped to keep the wall clock (the video
  repeats the previous one, so its timestamps stay true).

::

    stargazer bench live                    # 20 s, 640x360 video at 15 fps
    stargazer bench live --duration 60 --no-video --json live.json
"""

from __future__ import annotations

import argparse
import json
import socket
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of the take (default 20)")
    parser.add_argument("--rate", type=float, default=30.0, help="sender rate in Hz (default 30)")
    parser.add_argument("--no-video", action="store_true", help="without video (the take only)")
    parser.add_argument("--fps", type=float, default=15.0)


def _pct(x, p):
    return None if len(x) == 0 else round(float(np.percentile(x, p)), 3)


class _Recording:
    """The session's source, with each poll's tick time kept beside its frames (the baseline stamp)."""

    def __init__(self, inner):
        self.inner = inner
        self.polled: list[tuple[float, float, float]] = []  # (our stamp, tick time, clock offset), in arrival order

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def poll(self, t):
        frames = self.inner.poll(t)
        offset = self.inner._stamps.offset or 0.0  # source clock -> session clock, as this poll mapped them
        self.polled.extend((f.t, t, offset) for f in frames)
        return frames


def live_take(duration: float = 20.0, rate: float = 30.0, video: bool = True, fps: float = 15.0, out=None) -> dict:
    from ...cues.udp import send_state
    from ...sim.instructor import SimulatedInstructor
    from ...sim.scenario import Scenario
    from ..build import build_session, resolve_tree
    from ..config import SessionConfig
    from ..inputs import UdpSource

    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="stargazer-live-")
        out = tmp.name
    src = UdpSource(duration=duration, json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None)
    port = src.udp.ports["json"]
    cfg = SessionConfig(tree=str(resolve_tree("trees/stargazer.yaml")), out=Path(out), video=video, fps=fps,
                        timeline=False, progress=False, realtime=True)
    rec = _Recording(src)
    session = build_session(cfg, source=rec)
    sim = SimulatedInstructor(Scenario.load("smoke"), seed=0)
    stop = threading.Event()
    sent: list[float] = []  # send times on the UDP source's clock, in order

    def sender():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            while session.t_now <= 0.0 and not stop.is_set():
                time.sleep(0.002)
            t0 = time.monotonic()
            k = 0
            while not stop.is_set():
                t = time.monotonic() - t0
                state = sim.truth(t % sim.scenario.duration)  # made before the send time is taken
                sent.append(src.udp.now())
                send_state(sock, ("127.0.0.1", port), state, seq=k)
                k += 1
                time.sleep(max(0.0, t0 + k / rate - time.monotonic()))

    th = threading.Thread(target=sender, daemon=True)
    th.start()
    try:
        result = session.run()
    finally:
        stop.set()
        th.join(5)
    # loopback keeps order and loses nothing at 30 Hz: the k-th frame polled is the k-th sent
    # (frames still queued when the take ended were never polled)
    n = min(len(sent), len(rec.polled))
    ours, base, stamps, ticks = [], [], [], []
    for (stamp, tick, offset), s_t in zip(rec.polled[:n], sent[:n]):
        arrival = s_t + offset
        ours.append((stamp - arrival) * 1000.0)
        base.append((tick - arrival) * 1000.0)
        stamps.append(stamp)
        ticks.append(tick)
    m = result.metrics
    live = m.get("live", {})
    fig = {
        "duration_s": duration, "rate_hz": rate, "video": video, "frames": len(ours), "sent": len(sent),
        "source_stats": {k: v for k, v in src.stats.items() if v},
        "stamp_minus_arrival_ms": {"ours": {"p50": _pct(np.abs(ours), 50), "p99": _pct(np.abs(ours), 99),
                                            "max": None if not ours else round(float(np.max(np.abs(ours))), 3)},
                                   "baseline": {"p50": _pct(np.abs(base), 50), "p99": _pct(np.abs(base), 99),
                                                "max": None if not base else round(float(np.max(np.abs(base))), 3)}},
        "distinct_stamps": {"ours": len(set(stamps)), "baseline": len(set(ticks))},
        "lag_ms": {"p50": live.get("lag_ms_p50"), "p99": live.get("lag_ms_p99"), "max": live.get("lag_ms_max")},
        "clock_skips": live.get("clock_skips"), "skipped_s": live.get("skipped_s"),
        "video_frames": m.get("video_frames"), "video_frames_dropped": m.get("video_frames_dropped"),
        "realtime_factor": m.get("realtime_factor"), "limit_violations": int(sum(m["limits"].values())),
    }
    if tmp is not None:
        tmp.cleanup()
    return fig


def run(args) -> int:
    video = not args.no_video
    print(f"stargazer bench live: {args.duration:g} s live UDP take at {args.rate:g} Hz, "
          f"{'640x360 video at %g fps' % args.fps if video else 'no video'}", flush=True)
    f = live_take(args.duration, args.rate, video=video, fps=args.fps)
    s, d = f["stamp_minus_arrival_ms"], f["distinct_stamps"]
    print(f"\n{'':34s}{'ours':>14s}{'baseline':>14s}")
    print(f"{'|stamp - arrival| p50 / p99 ms':34s}{s['ours']['p50']:>8} /{s['ours']['p99']:>5}"
          f"{s['baseline']['p50']:>8} /{s['baseline']['p99']:>5}")
    print(f"{'|stamp - arrival| max ms':34s}{s['ours']['max']:>14}{s['baseline']['max']:>14}")
    print(f"{'distinct stamps of ' + str(f['frames']) + ' frames':34s}{d['ours']:>14}{d['baseline']:>14}")
    lag = f["lag_ms"]
    print(f"\nlag behind the wall clock: p50 {lag['p50']} ms, p99 {lag['p99']} ms, max {lag['max']} ms; "
          f"{f['clock_skips']} skips forward ({f['skipped_s']} s of backlog dropped)")
    if video:
        print(f"video: {f['video_frames']} frames, {f['video_frames_dropped']} dropped to keep the wall clock")
    print(f"real-time factor {f['realtime_factor']}, limit violations {f['limit_violations']}")
    print("\nTargets")
    print(f"  [{'x' if lag['p99'] is not None and lag['p99'] <= 50 else ' '}] lag p99 <= 50 ms: {lag['p99']} ms")
    ok = s["ours"]["p99"] is not None and s["ours"]["p99"] <= 5
    print(f"  [{'x' if ok else ' '}] stamps within 5 ms of arrival (p99): {s['ours']['p99']} ms")
    if getattr(args, "json", None):
        Path(args.json).write_text(json.dumps(f, indent=2) + "\n")
    return 0
