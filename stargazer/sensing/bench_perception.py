"""``stargazer bench perception``: ms per frame of pose + both hands + face at 640x480.

Frames of opencv-doc's ``Megamind.avi`` (or ``--video``), resized to 640x480, go through
three pipelines, interleaved frame by frame so a noisy machine hits them alike:

* ``naive`` (the baseline): pose, hands on the full frame and the face mesh, one after
  another, every frame;
* ``ours``: pose in parallel with hands on the wrist crops, face mesh every 3rd frame on a
  head crop (:class:`~stargazer.sensing.detect.Perception`);
* ``ours, 1 thread``: the same work without the second thread (what the parallelism buys).

Target: ``ours`` p50 <= 33 ms (30 fps).  Also printed: CPU ms per frame (both threads), the
CPU ms of each stage with the time an idle 2-core machine would take (one thread: their sum;
two: the longer of pose and hands + face), what each found, and the 3D error of the lifters on synthetic skeletons (webcam: beside the same
lifter without the set-up prior and the table plane; RGB-D: through a pyrealsense2 software
device).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

VIDEO = "/usr/share/doc/opencv-doc/examples/data/Megamind.avi"
TARGET_P50_MS = 33.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--video", default=VIDEO, help="video file (default: opencv-doc's Megamind.avi)")
    parser.add_argument("--frames", type=int, default=120, help="frames per pipeline (default 120)")
    parser.add_argument("--warmup", type=int, default=5, help="frames not counted (default 5)")


def _frames(path: str, n: int) -> list[np.ndarray]:
    import cv2

    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        return []
    out = []
    while len(out) < n:
        ok, f = cap.read()
        if not ok:
            if not out:
                break
            cap.set(cv2.CAP_PROP_POS_FRAMES, 0)  # loop a short file
            continue
        out.append(cv2.cvtColor(cv2.resize(f, (640, 480), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB))
    return out


def _depth_error(n: int = 20) -> float | None:
    try:
        from .realsense import SoftwareRealSense
    except Exception:  # pragma: no cover - no pyrealsense2
        return None
    from ..cues.state import JOINTS
    from .camera_model import CameraModel
    from .detect import JOINT_MATRIX
    from .lift import DepthLifter
    from .synthetic import depth_image, skeleton

    try:
        cam = CameraModel.default()
        dev = SoftwareRealSense(cam.K, cam.size)
    except Exception:
        return None
    rng = np.random.default_rng(0)
    rgb = np.zeros((480, 640, 3), np.uint8)
    dev.push(rgb, np.zeros((480, 640), np.uint16), 0.0)
    errs = []
    for k in range(n):
        truth = JOINT_MATRIX @ skeleton(rng)
        dev.push(rgb, depth_image(truth, cam), (k + 1) / 30)
        _, depth, _ = dev.frames.read(2000)
        got = DepthLifter(cam, window=1).lift_pixels(dict(zip(JOINTS, cam.project(truth))), depth, 0.0)
        errs += [float(np.linalg.norm(got[j] - truth[i])) for i, j in enumerate(JOINTS) if j in got]
    dev.frames.close()
    return float(np.max(errs)) if errs else None


def run(args: argparse.Namespace) -> int:
    from .camera_model import CameraModel
    from .detect import Perception
    from .lift import WebcamLifter
    from .synthetic import webcam_error

    n = args.frames + args.warmup
    frames = _frames(args.video, n)
    if not frames:
        print(f"stargazer bench perception: no frames in {args.video} (the default video comes with the Debian "
              "package opencv-doc)", file=sys.stderr)
        return 2
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"perception: {len(frames)} frames of {Path(args.video).name} at 640x480, {os.cpu_count()} cores, "
          f"load average {load:.1f}", flush=True)
    pipes = {"naive (baseline)": Perception.naive(), "ours": Perception(), "ours, 1 thread": Perception(parallel=False)}
    wall = {k: [] for k in pipes}
    cpu = {k: [] for k in pipes}
    found = {k: [0, 0, 0] for k in pipes}
    stage = {k: {"pose": [], "hands": [], "face": []} for k in pipes}
    for i, f in enumerate(frames):
        for name, p in pipes.items():
            t, c = time.perf_counter(), time.process_time()
            det = p.process(f)
            if i >= args.warmup:
                wall[name].append(time.perf_counter() - t)
                cpu[name].append(time.process_time() - c)
                found[name][0] += det.found
                found[name][1] += len(det.hands)
                found[name][2] += det.face is not None
                for key in stage[name]:
                    stage[name][key].append(det.cpu.get(key, 0.0))
        if (i + 1) % 30 == 0:
            print(f"  {i + 1}/{len(frames)} frames", file=sys.stderr, flush=True)
    for p in pipes.values():
        p.close()
    rows = {}
    print(f"\n{'pipeline':<18} {'p50 ms':>8} {'p99 ms':>8} {'cpu ms':>8} {'fps@p50':>8}  found: body / hands / face")
    for name in pipes:
        w = np.array(wall[name]) * 1000
        r = {"p50_ms": float(np.median(w)), "p99_ms": float(np.percentile(w, 99)),
             "cpu_ms": float(np.median(cpu[name]) * 1000), "bodies": found[name][0], "hands": found[name][1],
             "faces": found[name][2], "frames": len(w)}
        rows[name] = r
        print(f"{name:<18} {r['p50_ms']:8.1f} {r['p99_ms']:8.1f} {r['cpu_ms']:8.1f} {1000 / r['p50_ms']:8.1f}  "
              f"{r['bodies']} / {r['hands']} / {r['faces']} of {r['frames']}")
    # per-stage CPU from the pipelines that run one stage at a time (MediaPipe computes on its
    # own graph threads, so only there is a stage's process CPU time its own)
    print("\nCPU ms per frame by stage (mean; process CPU time, hardly moved by other load):")
    print(f"{'pipeline':<18} {'pose':>7} {'hands':>7} {'face':>7}  on an idle 2-core machine (estimate)")
    for name, one in (("naive (baseline)", "naive (baseline)"), ("ours", "ours, 1 thread"), ("ours, 1 thread", "ours, 1 thread")):
        m = {k: float(np.mean(v)) * 1000 for k, v in stage[one].items()}
        # two threads: pose beside hands + face; one thread: the stages in a row
        crit = max(m["pose"], m["hands"] + m["face"]) if pipes[name].parallel else sum(m.values())
        rows[name]["idle_estimate_ms"] = crit
        rows[name].update({f"cpu_{k}_ms": v for k, v in m.items()})
        print(f"{name:<18} {m['pose']:7.1f} {m['hands']:7.1f} {m['face']:7.1f}  {crit:6.1f} ms"
              + ("  (critical path: pose | hands + face)" if pipes[name].parallel else "  (sum)"))
    ours, base = rows["ours"], rows["naive (baseline)"]
    speed = base["p50_ms"] / ours["p50_ms"]
    ok = ours["p50_ms"] <= TARGET_P50_MS
    print(f"\nours vs naive: {speed:.2f}x faster at p50; target p50 <= {TARGET_P50_MS:.0f} ms: "
          f"{'met' if ok else 'NOT met'} ({ours['p50_ms']:.1f} ms)")

    cam = CameraModel.default()
    web = webcam_error(cam, n=200)
    bare = webcam_error(cam, n=200, lifter=WebcamLifter(cam, standing_sigma=1e3, low_hand=-10))
    dep = _depth_error()
    print("\n3D error on synthetic skeletons (m, per joint)    p50     p95   low hands p50")
    print(f"webcam, world landmarks + set-up (ours)       {web['p50']:7.3f} {web['p95']:7.3f} {web['low_hands_p50']:9.3f}")
    print(f"webcam, world landmarks only (baseline)       {bare['p50']:7.3f} {bare['p95']:7.3f} {bare['low_hands_p50']:9.3f}")
    if dep is not None:
        print(f"RGB-D through a pyrealsense2 software device: max {dep * 1000:.1f} mm")
    if args.json:
        Path(args.json).write_text(json.dumps({"pipelines": rows, "speedup_p50": speed, "target_p50_ms": TARGET_P50_MS,
                                               "target_met": ok, "load_average": load, "webcam_error": web,
                                               "webcam_error_no_setup": bare, "depth_max_error": dep}, indent=2))
        print(f"wrote {args.json}")
    return 0
