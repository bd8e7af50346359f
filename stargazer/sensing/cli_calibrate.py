"""``stargazer calibrate``: the cameras' intrinsics, the robot camera's mount, and the sensing
camera's pose in the robot base frame (step by step: ``stargazer/sensing/CALIBRATION.md``)::

    stargazer calibrate board --out board.png                    # a 9x6 chessboard to print
    stargazer calibrate intrinsics shots/*.jpg --board 9x6 --square 0.025 --out cam.yaml
    stargazer calibrate handeye --views robot/views.yaml --out robot.yaml   # + --camera robot_intrinsics.yaml
    stargazer calibrate extrinsics table.jpg --camera cam.yaml --views robot/views.yaml \\
        --robot-camera robot.yaml --out cam.yaml                 # adds T_base_camera
    stargazer calibrate capture --robot-host 172.16.0.2 --camera 0 --out robot/   # views.yaml, Enter per view
    stargazer calibrate handeye --sim                            # the whole hand-eye loop in PyBullet
    stargazer calibrate extrinsics --sim                         # a virtual sensing camera in PyBullet

Each image is reported as it is read (progress on stderr); the errors are printed at the end:
the reprojection RMS in pixels, the board's scatter in the base frame over the arm's views
(mm, deg), and in simulation the error against the true mount or camera pose.  A problem in a
file is ``file:line:col: message`` with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _board_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("board")
    g.add_argument("--board", default="9x6", help="chessboard inner corners such as 9x6 (default), or charuco:COLSxROWS squares")
    g.add_argument("--square", type=float, default=0.025, help="side of one square in metres, as printed (default 0.025)")
    g.add_argument("--marker", type=float, default=None, help="ChArUco marker side in metres (default 0.75 x square)")
    g.add_argument("--dictionary", default="DICT_4X4_50", help="ChArUco ArUco dictionary (default DICT_4X4_50)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="step", metavar="STEP", required=True)

    b = sub.add_parser("board", help="write a printable board image")
    _board_args(b)
    b.add_argument("--out", default="board.png", help="PNG to write (default board.png)")
    b.add_argument("--dpi", type=int, default=300, help="printer resolution the square size is drawn for (default 300)")

    i = sub.add_parser("intrinsics", help="focal length, principal point and distortion from board images")
    i.add_argument("images", nargs="+", metavar="IMAGE", help="photos of the board, tilted differently in each")
    _board_args(i)
    i.add_argument("--out", required=True, help="calibration YAML to write")
    i.add_argument("--min-views", type=int, default=4, help="fewest images that must show the board (default 4)")

    c = sub.add_parser("capture", help="record the robot camera's views: an image and the joint angles per Enter")
    c.add_argument("--robot-host", required=True, help="Franka controller address (the arm is only read, never moved)")
    c.add_argument("--camera", required=True, metavar="SRC", help="the robot camera: device index, stream URL or video file")
    c.add_argument("--out", required=True, help="directory for view_NN.png and views.yaml")
    c.add_argument("--flush", type=int, default=4, help="frames read and dropped before each view, so it is current (default 4)")
    c.add_argument("--ignore-realtime-kernel", action="store_true", help="connect without a real-time kernel (franky)")

    h = sub.add_parser("handeye", help="the robot camera's mount on the flange (cv2.calibrateHandEye)")
    h.add_argument("--views", help="views.yaml: robot camera images with the joint angles of each")
    h.add_argument("--camera", help="the robot camera's intrinsics YAML (default: calibrated from the views' images)")
    from .calibration import HANDEYE_METHODS

    h.add_argument("--method", default="park", choices=HANDEYE_METHODS,
                   help="cv2.calibrateHandEye method (default park)")
    h.add_argument("--sim", action="store_true", help="render the views in PyBullet and recover the default mount")
    h.add_argument("--poses", type=int, default=12, help="--sim: number of arm poses (default 12)")
    h.add_argument("--seed", type=int, default=0, help="--sim: seed of the pose sampler (default 0)")
    _board_args(h)
    h.add_argument("--out", help="YAML to write (default robot_camera.yaml; --sim: a directory, default calibration-sim/)")

    e = sub.add_parser("extrinsics", help="the sensing camera's pose in the robot base frame, via a board on the table")
    e.add_argument("images", nargs="*", metavar="IMAGE", help="the sensing camera's image(s) of the board on the table")
    e.add_argument("--camera", help="the sensing camera's calibration YAML (from `calibrate intrinsics`)")
    e.add_argument("--views", help="views.yaml: the robot camera's images of the same board, with joint angles")
    e.add_argument("--robot-camera", help="the robot camera's YAML (from `calibrate handeye`: intrinsics and mount)")
    e.add_argument("--sim", action="store_true", help="a virtual sensing camera in PyBullet at a known pose")
    _board_args(e)
    e.add_argument("--out", help="YAML to write (default: update --camera; --sim: a directory, default calibration-sim/)")
    for p in (h, e):
        p.add_argument("--max-rms", type=float, default=1.0, help="skip views whose board fits worse than this, px (default 1)")


#: board scatter above which the result is flagged (mm, deg)
SCATTER_WARN = (5.0, 1.0)


def _summary(head: str, detail: str, mm: float, deg: float) -> None:
    """The result's two lines, and a warning when the board's poses disagree."""
    print(f"{head}: board scatter in the base frame {mm:.2f} mm, {deg:.3f} deg RMS")
    print(f"  {detail}")
    if mm > SCATTER_WARN[0] or deg > SCATTER_WARN[1]:
        print(f"  warning: the views disagree on where the board lies ({mm:.1f} mm, {deg:.2f} deg): check --square, "
              "the robot camera's intrinsics and that the board did not move")


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _board(args):
    from ..errors import UserError
    from .calibration import Board

    try:
        return Board.parse(args.board, args.square, args.marker, args.dictionary)
    except ValueError as err:
        raise UserError(f"stargazer calibrate: {err}") from None


def run(args) -> int:
    return {"board": _run_board, "intrinsics": _run_intrinsics, "capture": _run_capture, "handeye": _run_handeye,
            "extrinsics": _run_extrinsics}[args.step](args)


# ------------------------------------------------------------------------------- board
def _run_board(args) -> int:
    import cv2

    board = _board(args)
    px = max(8, int(round(args.square / 0.0254 * args.dpi)))
    img = board.image(px)
    if not cv2.imwrite(args.out, img):
        raise OSError(2, "cannot write the image", args.out)
    w, h = img.shape[1] / args.dpi * 25.4, img.shape[0] / args.dpi * 25.4
    print(f"{args.out}: {board}; print at {args.dpi} dpi without scaling ({w:.0f} x {h:.0f} mm), "
          "then measure a square and pass that as --square")
    return 0


# -------------------------------------------------------------------------- intrinsics
def _intrinsics(paths, board, min_views: int = 4):
    """Detect the board in each image and calibrate: (Intrinsics, [used paths])."""
    from collections import Counter

    from .calibration import calibrate_intrinsics, detect_images

    found = [(p, d, s) for p, d, s in detect_images(paths, board, _say) if d is not None]
    if not found:
        from ..errors import UserError

        raise UserError(f"stargazer calibrate: no image shows the {board} (check --board: inner corners, not squares)")
    size = Counter(s for _, _, s in found).most_common(1)[0][0]
    for p, _, s in found:
        if s != size:
            _say(f"skipped {p}: {s[0]}x{s[1]}, not the {size[0]}x{size[1]} of the other images")
    used = [(p, d) for p, d, s in found if s == size]
    intr = calibrate_intrinsics([d for _, d in used], size, min_views)
    return intr, [p for p, _ in used]


def _print_intrinsics(intr, used: int, total: int) -> None:
    K = intr.K
    print(f"intrinsics: {used} of {total} images used, reprojection RMS {intr.rms_px:.3f} px "
          f"(worst image {max(intr.view_rms_px):.3f} px)")
    print(f"  fx {K[0, 0]:.1f}  fy {K[1, 1]:.1f}  cx {K[0, 2]:.1f}  cy {K[1, 2]:.1f} px   "
          f"dist {' '.join(f'{v:+.4f}' for v in intr.dist)}   {intr.size[0]}x{intr.size[1]}")
    for problem in intr.sanity_problems():
        print(f"  warning: {problem}")


def _intr_report(intr, board, images: int) -> dict:
    return {"board": str(board), "images": images, "rms_px": round(intr.rms_px, 4),
            "worst_image_rms_px": round(max(intr.view_rms_px), 4)}


def _run_intrinsics(args) -> int:
    from .calibration import save_calibration

    board = _board(args)
    intr, used = _intrinsics(args.images, board, args.min_views)
    save_calibration(args.out, intr.K, intr.dist, intr.size, report={"intrinsics": _intr_report(intr, board, len(used))})
    _print_intrinsics(intr, len(used), len(args.images))
    print(f"wrote {args.out}")
    return 0


# ----------------------------------------------------------------------------- capture
def _run_capture(args) -> int:
    """Each Enter saves the robot camera's current frame and the arm's joint angles; ``q`` or
    end of input finishes.  ``views.yaml`` is rewritten after every view, so nothing is lost."""
    import cv2

    from ..errors import UserError
    from ..robot.camera_capture import CameraCapture
    from ..robot.franky_backend import FrankyBackend
    from .calibration import View, save_views

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        cam = CameraCapture(args.camera, size=None)
    except OSError as err:
        raise UserError(f"stargazer calibrate capture: {err}") from None
    arm = FrankyBackend(args.robot_host, allow_no_realtime=args.ignore_realtime_kernel, yes=True)
    views: list = []
    try:
        _say("move the arm (guiding mode) until the camera sees the whole board, let go, press Enter; "
             "q + Enter to finish")
        for line in sys.stdin:
            if line.strip().lower() in ("q", "quit", "exit"):
                break
            frame = None
            for _ in range(max(1, args.flush)):
                frame = cam.read() or frame
            if frame is None:
                raise UserError(f"stargazer calibrate capture: the camera {args.camera!r} gives no more frames")
            st = arm.state()
            if np.abs(st.dq).max() > 0.01:
                _say(f"the arm is moving ({np.abs(st.dq).max():.3f} rad/s): hold it still and press Enter again")
                continue
            path = out / f"view_{len(views) + 1:02d}.png"
            cv2.imwrite(str(path), frame.image[:, :, ::-1])
            views.append(View(path, st.q))
            save_views(out / "views.yaml", views)
            _say(f"view {len(views)}: {path}, q = [{', '.join(f'{v:+.3f}' for v in st.q)}]")
    finally:
        cam.close()
        arm.close()
    print(f"{len(views)} view(s) in {out / 'views.yaml'}; next: stargazer calibrate handeye --views {out / 'views.yaml'}")
    return 0


# ---------------------------------------------------------------------------- hand-eye
def _robot_views(views, board, K, dist, max_rms: float, kin):
    """[(view, T_base_flange, T_cam_board)] of the views whose board was found and fits."""
    from .calibration import board_pose

    out = []
    for i, v in enumerate(views):
        det = board.detect(_read(v.image))
        if det is None:
            _say(f"[{i + 1}/{len(views)}] {v.image}: no board, skipped")
            continue
        T, rms = board_pose(det, K, dist)
        if rms > max_rms:
            _say(f"[{i + 1}/{len(views)}] {v.image}: board fits at {rms:.2f} px (> --max-rms {max_rms}), skipped")
            continue
        _say(f"[{i + 1}/{len(views)}] {v.image}: board at {np.linalg.norm(T[:3, 3]):.2f} m, fit {rms:.2f} px")
        out.append((v, kin.frame_pose(v.q, "panda_link8"), T))
    return out


def _robot_intrinsics(args, views, board):
    """The robot camera's (K, dist, size, report) from --camera or from the views' own images."""
    from .calibration import load_camera_model

    if args.camera:
        cam = load_camera_model(args.camera, need_pose=False)
        get = (lambda k: cam[k]) if isinstance(cam, dict) else (lambda k: getattr(cam, k))
        return get("K"), get("dist"), get("size"), {"from": str(args.camera)}
    _say("robot camera intrinsics from the views' images (give --camera FILE to use a separate calibration)")
    intr, used = _intrinsics([v.image for v in views], board)
    _print_intrinsics(intr, len(used), len(views))
    return intr.K, intr.dist, intr.size, _intr_report(intr, board, len(used))


def _handeye(args, views, board, out_path: Path, kin=None):
    from ..robot.kinematics import default_kinematics
    from .calibration import save_calibration, solve_handeye

    kin = kin or default_kinematics()
    K, dist, size, intr_report = _robot_intrinsics(args, views, board)
    seen = _robot_views(views, board, K, dist, args.max_rms, kin)
    he = solve_handeye([a for _, a, _ in seen], [b for _, _, b in seen], args.method)
    save_calibration(out_path, K, dist, size, handeye=he, report={"intrinsics": intr_report})
    m = he.mount
    _summary(f"hand-eye ({args.method}, {he.views} of {len(views)} views)",
             f"mount: translation ({', '.join(f'{v * 1000:.1f}' for v in m.translation)}) mm, "
             f"yaw {np.degrees(m.yaw):.2f}  tilt {np.degrees(m.tilt):.2f}  roll {np.degrees(m.roll):.2f} deg",
             he.spread_mm, he.spread_deg)
    return he


def _run_handeye(args) -> int:
    from ..errors import UserError
    from .calibration import load_views, pose_error

    board = _board(args)
    if args.sim:
        out = Path(args.out or "calibration-sim")
        rig, views = _sim_views(args, board, out)
        with rig:
            he = _handeye(args, views, board, out / "robot_camera.yaml", rig.kin)
            true = rig.kin.mount.transform().homogeneous
        mm, deg = pose_error(he.T_flange_camera, true)
        print(f"  error against the true mount: {mm:.2f} mm, {deg:.3f} deg")
        print(f"wrote {out / 'robot_camera.yaml'} (views in {out / 'views'})")
        return 0
    if not args.views:
        raise UserError("stargazer calibrate handeye: give --views views.yaml (or --sim)")
    views = load_views(args.views)
    out = Path(args.out or "robot_camera.yaml")
    _handeye(args, views, board, out)
    print(f"wrote {out}; use it with `--mount {out}`")
    return 0


def _sim_views(args, board, out: Path, name: str = "views"):
    from .calibration_sim import SimRig

    _say(f"PyBullet: {board} on the table, {args.poses} arm poses (seed {args.seed})")
    rig = SimRig(board)
    try:
        qs = rig.handeye_poses(args.poses, seed=args.seed)
        views = rig.capture(qs, out / name, _say)
    except RuntimeError as err:  # the sampler found too few reachable views
        rig.close()
        from ..errors import UserError

        raise UserError(f"stargazer calibrate: {err} (try fewer --poses or a smaller --square)") from None
    except BaseException:
        rig.close()
        raise
    return rig, views


# -------------------------------------------------------------------------- extrinsics
def _run_extrinsics(args) -> int:
    from ..errors import UserError
    from .calibration import load_camera_model, load_mount, load_views

    board = _board(args)
    if args.sim:
        return _extrinsics_sim(args, board)
    missing = [f for f, v in (("IMAGE", args.images), ("--camera", args.camera), ("--views", args.views),
                              ("--robot-camera", args.robot_camera)) if not v]
    if missing:
        raise UserError(f"stargazer calibrate extrinsics: missing {', '.join(missing)} (or use --sim)")
    sense = load_camera_model(args.camera, need_pose=False)
    robot = load_camera_model(args.robot_camera, need_pose=False)
    from ..robot.kinematics import PandaKinematics

    if "mount" in _doc(args.robot_camera):
        kin = PandaKinematics(load_mount(args.robot_camera))
    else:
        _say(f"{args.robot_camera} has no 'mount:' (no `calibrate handeye` yet): the default CameraMount")
        kin = PandaKinematics()
    views = load_views(args.views)
    sense_imgs = [_read(p) for p in args.images]
    out = Path(args.out or args.camera)
    _extrinsics(args, board, sense, sense_imgs, robot, views, kin, out, earlier=_report_of(args.camera))
    print(f"wrote {out}; use it with `--calibration {out}`")
    return 0


def _doc(path) -> dict:
    from ..yamlsrc import load_yaml

    doc = load_yaml(path)
    return doc if isinstance(doc, dict) else {}


def _report_of(path) -> dict:
    """The ``calibration:`` report of an existing file, as plain data (kept when the file is updated)."""
    import json

    rep = _doc(path).get("calibration")
    return json.loads(json.dumps(rep)) if isinstance(rep, dict) else {}


def _read(path):
    import cv2

    from ..errors import Location, UserError

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise UserError("cannot read image (missing or not an image file)", Location(str(path)))
    return img


def _field(cam, k):
    return cam[k] if isinstance(cam, dict) else getattr(cam, k)


def _extrinsics(args, board, sense, sense_imgs, robot, views, kin, out: Path, names=None, earlier=None):
    from ..errors import UserError
    from .calibration import board_pose, save_calibration, solve_extrinsics

    seen = _robot_views(views, board, _field(robot, "K"), _field(robot, "dist"), args.max_rms, kin)
    T_sense = []
    for i, img in enumerate(sense_imgs):
        name = (names or args.images)[i]
        det = board.detect(img)
        if det is None:
            _say(f"sensing camera {name}: no board")
            continue
        T, rms = board_pose(det, _field(sense, "K"), _field(sense, "dist"))
        if rms > args.max_rms:
            _say(f"sensing camera {name}: board fits at {rms:.2f} px (> --max-rms {args.max_rms}), skipped")
            continue
        _say(f"sensing camera {name}: board at {np.linalg.norm(T[:3, 3]):.2f} m, fit {rms:.2f} px")
        T_sense.append(T)
    if not seen:
        raise UserError("stargazer calibrate extrinsics: no robot camera view shows the board")
    ext = solve_extrinsics([kin.camera_pose(v.q) for v, _, _ in seen], [b for _, _, b in seen], T_sense)
    save_calibration(out, _field(sense, "K"), _field(sense, "dist"), _field(sense, "size"), ext.T_base_camera,
                report={**(earlier or {}), "extrinsics": {"board": str(board), "robot_views": ext.views, "sensing_images": len(T_sense),
                                       "board_spread_mm": round(ext.spread_mm, 3),
                                       "board_spread_deg": round(ext.spread_deg, 4)}})
    p = ext.T_base_camera[:3, 3]
    _summary(f"extrinsics ({ext.views} robot view(s), {len(T_sense)} sensing image(s))",
             f"sensing camera at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m in the robot base frame, "
             f"looking along ({', '.join(f'{v:+.2f}' for v in ext.T_base_camera[:3, 2])})", ext.spread_mm, ext.spread_deg)
    return ext


#: the virtual sensing camera of ``extrinsics --sim``: beside the robot, seeing the board and the instructor
SIM_SENSING_EYE, SIM_SENSING_TARGET = (0.45, 0.6, 0.6), (1.1, -0.1, 0.05)


def _extrinsics_sim(args, board) -> int:
    from ..planner.baseline import look_at
    from .calibration import pose_error
    from .calibration_sim import pinhole

    out = Path(args.out or "calibration-sim")
    args.poses, args.seed = 4, 0
    rig, views = _sim_views(args, board, out, "extrinsics_views")
    with rig:
        T_true = np.eye(4)
        T_true[:3, :3] = look_at(np.array(SIM_SENSING_EYE), np.array(SIM_SENSING_TARGET))
        T_true[:3, 3] = SIM_SENSING_EYE
        rig.sim.start(rig.kin_neutral())
        size = (640, 480)
        img = rig.render_sensing(T_true, size, 70.0)
        import cv2

        cv2.imwrite(str(out / "sensing.png"), img[:, :, ::-1])
        sense = {"K": pinhole(size, 70.0), "dist": np.zeros(5), "size": size}
        robot = {"K": rig.K, "dist": np.zeros(5), "size": rig.size}
        _say("the virtual cameras' intrinsics are the renderer's and the robot camera has its true (default) mount; "
             "with real cameras they come from `calibrate intrinsics` and `calibrate handeye`")
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        ext = _extrinsics(args, board, sense, [gray], robot, views, rig.kin, out / "sensing_camera.yaml",
                          names=[str(out / "sensing.png")])
    mm, deg = pose_error(ext.T_base_camera, T_true)
    print(f"  error against the true camera pose: {mm:.2f} mm, {deg:.3f} deg")
    print(f"wrote {out / 'sensing_camera.yaml'}")
    return 0
