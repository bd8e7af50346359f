"""``stargazer bench calibration``: calibration errors, ours beside the baseline, in one run.

* intrinsics on OpenCV's chessboard photos (Debian ``opencv-doc``: ``left01..14.jpg``): the
  baseline is OpenCV's sample recipe (``findChessboardCorners``, ``cornerSubPix`` 11x11,
  ``calibrateCamera``), ours is ``stargazer calibrate intrinsics``; both against the
  ``left_intrinsics.yml`` OpenCV ships beside the photos;
* hand-eye in PyBullet (renders of a board on the table): every ``cv2.calibrateHandEye``
  method, with the renderer's true intrinsics and with intrinsics calibrated from the renders;
  the baseline is OpenCV's default method (Tsai), ours the command's default (Park);
* the sensing camera's pose (a virtual camera) from 4 robot views.

::

    stargazer bench calibration [--poses 12] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

DATA = Path("/usr/share/doc/opencv-doc/examples/data")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--poses", type=int, default=12, help="arm poses for hand-eye (default 12)")
    parser.add_argument("--seed", type=int, default=0, help="pose sampler seed (default 0)")


def _intrinsics_rows() -> list[dict]:
    import cv2

    from .calibration import Board, calibrate_intrinsics, detect_images

    paths = sorted(DATA.glob("left[0-9][0-9].jpg"))
    if not paths:
        return []
    fs = cv2.FileStorage(str(DATA / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    ref = fs.getNode("camera_matrix").mat()
    fs.release()

    def row(name, K, rms, n, dt):
        return {"intrinsics": name, "images": n, "rms_px": round(rms, 3), "fx": round(K[0, 0], 1), "fy": round(K[1, 1], 1),
                "cx": round(K[0, 2], 1), "cy": round(K[1, 2], 1), "fx_vs_opencv_ref_pct": round(100 * (K[0, 0] / ref[0, 0] - 1), 2),
                "pp_vs_opencv_ref_px": round(float(np.hypot(K[0, 2] - ref[0, 2], K[1, 2] - ref[1, 2])), 2), "s": round(dt, 2)}

    t0 = time.perf_counter()
    obj = np.zeros((54, 3), np.float32)
    obj[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 0.025
    O, I = [], []
    for p in paths:
        g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        ok, c = cv2.findChessboardCorners(g, (9, 6), cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if ok:
            crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
            I.append(cv2.cornerSubPix(g, c, (11, 11), (-1, -1), crit))
            O.append(obj)
    rms, K, *_ = cv2.calibrateCamera(O, I, (640, 480), None, None)
    base = row("baseline: OpenCV sample recipe", K, rms, len(O), time.perf_counter() - t0)
    t0 = time.perf_counter()
    board = Board.parse("9x6", 0.025)
    dets = [d for _, d, _ in detect_images(paths, board) if d is not None]
    intr = calibrate_intrinsics(dets, (640, 480))
    ours = row("ours: calibrate intrinsics", intr.K, intr.rms_px, len(dets), time.perf_counter() - t0)
    ref_row = {"intrinsics": "OpenCV's left_intrinsics.yml", "fx": round(ref[0, 0], 1), "fy": round(ref[1, 1], 1),
               "cx": round(ref[0, 2], 1), "cy": round(ref[1, 2], 1)}
    return [base, ours, ref_row]


def _sim_rows(poses: int, seed: int) -> list[dict]:
    from ..planner.baseline import look_at
    from .calibration import (HANDEYE_METHODS, Board, board_pose, calibrate_intrinsics, pose_error, solve_extrinsics,
                              solve_handeye)
    from .calibration_sim import SimRig, pinhole
    from .cli_calibrate import SIM_SENSING_EYE, SIM_SENSING_TARGET

    board = Board.parse("9x6", 0.025)
    rows = []
    with SimRig(board) as rig:
        t0 = time.perf_counter()
        qs = rig.handeye_poses(poses, seed=seed)
        images = [rig.render_robot(q) for q in qs]
        t_render = time.perf_counter() - t0
        dets = [board.detect(im) for im in images]
        seen = [(q, d) for q, d in zip(qs, dets) if d is not None]
        intr = calibrate_intrinsics([d for _, d in seen], rig.size)
        true = rig.kin.mount.transform().homogeneous
        A = [rig.kin.frame_pose(q, "panda_link8") for q, _ in seen]
        for kname, K, dist in (("renderer's", rig.K, np.zeros(5)), (f"calibrated ({intr.rms_px:.3f} px)", intr.K, intr.dist)):
            B = [board_pose(d, K, dist)[0] for _, d in seen]
            for m in HANDEYE_METHODS:
                he = solve_handeye(A, B, m)
                mm, deg = pose_error(he.T_flange_camera, true)
                tag = "baseline (OpenCV default)" if m == "tsai" else "ours (default)" if m == "park" else ""
                rows.append({"handeye": m, "role": tag, "intrinsics": kname, "views": len(seen), "mount_err_mm": round(mm, 3),
                             "mount_err_deg": round(deg, 4), "board_spread_mm": round(he.spread_mm, 3)})
        T_true = np.eye(4)
        T_true[:3, :3] = look_at(np.array(SIM_SENSING_EYE), np.array(SIM_SENSING_TARGET))
        T_true[:3, 3] = SIM_SENSING_EYE
        rig.sim.start(rig.kin_neutral())
        img = rig.render_sensing(T_true, (640, 480), 70.0)
        T_sense, _ = board_pose(board.detect(img), pinhole((640, 480), 70.0), np.zeros(5))
        sub = seen[:4]
        ext = solve_extrinsics([rig.kin.camera_pose(q) for q, _ in sub],
                               [board_pose(d, rig.K, np.zeros(5))[0] for _, d in sub], [T_sense])
        mm, deg = pose_error(ext.T_base_camera, T_true)
        rows.append({"extrinsics": "virtual sensing camera", "robot_views": len(sub), "pose_err_mm": round(mm, 3),
                     "pose_err_deg": round(deg, 4), "render_ms_per_frame": round(1000 * t_render / max(1, len(qs)), 1)})
    return rows


def run(args) -> int:
    rows = _intrinsics_rows()
    if not rows:
        print(f"intrinsics: skipped ({DATA}/left01.jpg missing: install the Debian package 'opencv-doc')")
    rows += _sim_rows(args.poses, args.seed)
    for r in rows:
        print("  ".join(f"{k}={v}" for k, v in r.items()))
    if getattr(args, "json", None):
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0
