"""Camera calibration: intrinsics on OpenCV's real chessboard photos, boards, calibration files
and their errors, and hand-eye + sensing-camera extrinsics end to end in PyBullet."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import require_data
from stargazer.cli import main
from stargazer.errors import UserError
from stargazer.sensing.calibration import (Board, board_pose, calibrate_intrinsics, detect_images, load_camera_model,
                                           load_mount, load_views, pose_error, save_calibration)

DATA = Path("/usr/share/doc/opencv-doc/examples/data")


def _left_images() -> list[Path]:
    require_data(DATA / "left01.jpg", "opencv-doc")
    return sorted(DATA.glob("left[0-9][0-9].jpg"))


def _get(cam, key):
    return cam[key] if isinstance(cam, dict) else getattr(cam, key)


def test_intrinsics_on_opencv_chessboard_photos():
    paths = _left_images()
    board = Board.parse("9x6", square=0.025)
    found = [d for _, d, _ in detect_images(paths, board)]
    assert len(paths) == 13 and sum(d is not None for d in found) == 13
    intr = calibrate_intrinsics([d for d in found if d is not None], (640, 480))
    assert intr.rms_px < 0.5
    assert intr.sanity_problems() == []
    # OpenCV's own calibration of these photos ships beside them (left_intrinsics.yml)
    import cv2

    fs = cv2.FileStorage(str(DATA / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    ref = fs.getNode("camera_matrix").mat()
    fs.release()
    K = intr.K
    assert abs(K[0, 0] / ref[0, 0] - 1) < 0.015 and abs(K[1, 1] / ref[1, 1] - 1) < 0.015
    assert np.hypot(K[0, 2] - ref[0, 2], K[1, 2] - ref[1, 2]) < 5.0
    assert abs(K[0, 2] - 320) < 0.1 * 640 and abs(K[1, 2] - 240) < 0.1 * 480


def test_cli_intrinsics_file_round_trip(tmp_path, capsys):
    paths = [str(p) for p in _left_images()]
    out = tmp_path / "cam.yaml"
    assert main(["calibrate", "intrinsics", *paths, "--board", "9x6", "--square", "0.025", "--out", str(out)]) == 0
    printed = capsys.readouterr()
    rms = float(re.search(r"reprojection RMS ([0-9.]+) px", printed.out).group(1))
    assert rms < 0.5 and "[13/13]" in printed.err
    cam = load_camera_model(out, need_pose=False)
    assert _get(cam, "size") == (640, 480) and 450 < _get(cam, "K")[0, 0] < 650
    with pytest.raises(UserError, match=r"cam.yaml:3:3: .*calibrate extrinsics"):
        load_camera_model(out)  # intrinsics only: no pose in the base frame yet


def test_cli_too_few_boards_and_wrong_board(tmp_path, capsys):
    paths = [str(p) for p in _left_images()]
    assert main(["calibrate", "intrinsics", *paths[:2], "--out", str(tmp_path / "c.yaml")]) == 2
    assert "only 2 image(s) show the board; intrinsics need at least 4" in capsys.readouterr().err
    assert main(["calibrate", "intrinsics", *paths[:3], "--board", "8x6", "--out", str(tmp_path / "c.yaml")]) == 2
    assert "one odd and one even" in capsys.readouterr().err
    assert main(["calibrate", "intrinsics", *paths[:3], "--board", "7x4", "--out", str(tmp_path / "c.yaml")]) == 2
    assert "no image shows the 7x4 chessboard" in capsys.readouterr().err
    assert not (tmp_path / "c.yaml").exists()


def test_chessboard_corner_order_is_canonical():
    import cv2

    board = Board.parse("9x6", square=0.03)
    img = cv2.copyMakeBorder(board.image(40), 30, 30, 30, 30, cv2.BORDER_CONSTANT, value=255)
    a = board.detect(img)
    b = board.detect(img[::-1, ::-1].copy())  # the board turned by 180 deg
    h, w = img.shape
    turned = np.array([w - 1, h - 1]) - b.image_points
    assert np.abs(turned - a.image_points).max() < 0.5  # the same physical corner comes first


def test_charuco_board_detects_and_gives_its_pose():
    import cv2

    board = Board.parse("charuco:7x5", square=0.04, marker=0.03)
    img = board.image(60, margin_squares=0.5)
    h, w = img.shape
    # a perspective view of the printed board
    src = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
    dst = np.float32([[60, 40], [560, 80], [600, 420], [30, 380]])
    view = cv2.warpPerspective(img, cv2.getPerspectiveTransform(src, dst), (640, 480), borderValue=255)
    det = board.detect(view)
    assert det is not None and len(det.image_points) == 24  # all (7-1) x (5-1) inner corners
    K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    T, rms = board_pose(det, K, np.zeros(5))
    assert T[2, 3] > 0 and np.isfinite(rms)


def test_board_spec_errors():
    with pytest.raises(ValueError, match="look like 9x6"):
        Board.parse("nine", 0.025)
    with pytest.raises(ValueError, match="square size must be > 0"):
        Board.parse("9x6", 0.0)
    with pytest.raises(ValueError, match="marker size"):
        Board.parse("charuco:7x5", 0.04, marker=0.05)


@pytest.mark.parametrize("text, where, what", [
    ("camera:\n  K: [[1, 0, 0], [0, 1, 0]\n", ":3:1:", "YAML syntax error"),
    ("camera:\n  K: [[500, 0, 320], [0, 500, 240], [0, 0, 1]]\n  size: [640, 480]\n  T_base_camera: [[1, 0]]\n",
     ":4:18:", "T_base_camera"),
    ("mount: {}\n", ":1:1:", "no 'camera:' section"),
])
def test_malformed_camera_file_is_located(tmp_path, capsys, text, where, what):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(UserError) as err:
        load_camera_model(bad)
    assert f"bad.yaml{where}" in str(err.value) and what in str(err.value)
    # through the command line: the message, exit code 2, no traceback
    assert main(["calibrate", "extrinsics", "x.png", "--camera", str(bad), "--views", "v.yaml",
                 "--robot-camera", str(bad)]) == 2
    msg = capsys.readouterr().err
    assert f"bad.yaml{where}" in msg and "Traceback" not in msg


def test_malformed_mount_and_views_are_located(tmp_path):
    f = tmp_path / "robot.yaml"
    f.write_text("mount:\n  translation: [0, 0]\n  yaw: -0.78\n  tilt: x\n  rol: 1.57\n")
    with pytest.raises(UserError) as err:
        load_mount(f)
    text = str(err.value)
    assert "robot.yaml:2:16: 'translation'" in text and "robot.yaml:4:9: 'tilt'" in text
    assert "robot.yaml:5:3: unknown mount key 'rol'" in text
    v = tmp_path / "views.yaml"
    v.write_text("views:\n  - image: a.png\n    q: [0, 0, 0]\n")
    with pytest.raises(UserError, match=r"views.yaml:3:8: 'q' must be 7 joint angles"):
        load_views(v)


def test_calibration_file_round_trip(tmp_path):
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.5, 0.6]
    K = np.array([[600.0, 0, 320], [0, 601.0, 240], [0, 0, 1]])
    save_calibration(tmp_path / "c.yaml", K, [0.1, -0.05, 0.001, 0.0, 0.02], (640, 480), T,
                     report={"intrinsics": {"rms_px": 0.3}})
    cam = load_camera_model(tmp_path / "c.yaml")
    assert np.allclose(_get(cam, "K"), K) and np.allclose(_get(cam, "T_base_camera"), T)
    assert np.allclose(_get(cam, "dist"), [0.1, -0.05, 0.001, 0.0, 0.02])


@pytest.mark.slow
def test_handeye_and_extrinsics_in_pybullet(tmp_path, capsys):
    """Renders of a board on the table from 12 arm poses: the default mount comes back within
    3 mm and 0.5 deg (intrinsics calibrated from the same renders), through --sim and through
    the recorded views; then a virtual sensing camera's pose from the board both cameras see."""
    from stargazer.robot.kinematics import CameraMount
    from stargazer.sensing.cli_calibrate import SIM_SENSING_EYE, SIM_SENSING_TARGET
    from stargazer.planner.baseline import look_at

    true_mount = CameraMount().transform().homogeneous
    sim = tmp_path / "sim"
    assert main(["calibrate", "handeye", "--sim", "--poses", "12", "--out", str(sim)]) == 0
    out = capsys.readouterr().out
    mm, deg = (float(x) for x in re.search(r"error against the true mount: ([0-9.]+) mm, ([0-9.]+) deg", out).groups())
    assert mm < 3.0 and deg < 0.5
    mount = load_mount(sim / "robot_camera.yaml")
    assert pose_error(mount.transform().homogeneous, true_mount) == pytest.approx((mm, deg), abs=0.02)

    # the same recorded views through the file-based command, with the intrinsics it wrote
    again = tmp_path / "robot.yaml"
    assert main(["calibrate", "handeye", "--views", str(sim / "views" / "views.yaml"),
                 "--camera", str(sim / "robot_camera.yaml"), "--method", "tsai", "--out", str(again)]) == 0
    mm2, deg2 = pose_error(load_mount(again).transform().homogeneous, true_mount)
    assert mm2 < 3.0 and deg2 < 0.5

    # the sensing camera: a virtual camera at a known pose sees the board too
    assert main(["calibrate", "extrinsics", "--sim", "--out", str(sim)]) == 0
    capsys.readouterr()
    T_true = np.eye(4)
    T_true[:3, :3] = look_at(np.array(SIM_SENSING_EYE), np.array(SIM_SENSING_TARGET))
    T_true[:3, 3] = SIM_SENSING_EYE
    got = _get(load_camera_model(sim / "sensing_camera.yaml"), "T_base_camera")
    e_mm, e_deg = pose_error(got, T_true)
    assert e_mm < 3.0 and e_deg < 0.5

    # and through the file-based command, with the calibrated mount instead of the true one
    from stargazer.sensing.calibration_sim import pinhole

    intr = tmp_path / "sensing.yaml"
    save_calibration(intr, pinhole((640, 480), 70.0), np.zeros(5), (640, 480))
    assert main(["calibrate", "extrinsics", str(sim / "sensing.png"), "--camera", str(intr),
                 "--views", str(sim / "views" / "views.yaml"), "--robot-camera", str(again)]) == 0
    e_mm, e_deg = pose_error(_get(load_camera_model(intr), "T_base_camera"), T_true)
    assert e_mm < 5.0 and e_deg < 0.5
    assert "warning" not in capsys.readouterr().out

    # a robot camera file without 'mount:' means the default mount (the true one here)
    robot = tmp_path / "robot_intrinsics.yaml"
    save_calibration(robot, pinhole((640, 360), 60.0), np.zeros(5), (640, 360))
    assert main(["calibrate", "extrinsics", str(sim / "sensing.png"), "--camera", str(intr), "--out", str(intr),
                 "--views", str(sim / "extrinsics_views" / "views.yaml"), "--robot-camera", str(robot)]) == 0
    assert "the default CameraMount" in capsys.readouterr().err
    e_mm, e_deg = pose_error(_get(load_camera_model(intr), "T_base_camera"), T_true)
    assert e_mm < 3.0 and e_deg < 0.5


def _random_pose(rng, scale=0.3):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.6, 3)).as_matrix()
    T[:3, 3] = rng.normal(0, scale, 3)
    return T


def test_handeye_and_extrinsics_conventions_on_exact_poses():
    """A_i X B_i is the fixed board: the solvers give back X and the sensing camera exactly."""
    from stargazer.robot.kinematics import CameraMount
    from stargazer.sensing.calibration import solve_extrinsics, solve_handeye

    rng = np.random.default_rng(3)
    X = CameraMount().transform().homogeneous
    board = _random_pose(rng)
    A = [_random_pose(rng) for _ in range(8)]
    B = [np.linalg.inv(a @ X) @ board for a in A]
    he = solve_handeye(A, B)
    assert pose_error(he.T_flange_camera, X)[0] < 1e-3 and pose_error(he.T_flange_camera, X)[1] < 1e-4
    assert pose_error(he.mount.transform().homogeneous, X)[0] < 1e-3 and he.spread_mm < 1e-3
    sensing = _random_pose(rng)
    ext = solve_extrinsics([a @ X for a in A[:3]], B[:3], [np.linalg.inv(sensing) @ board])
    assert pose_error(ext.T_base_camera, sensing)[0] < 1e-3
    with pytest.raises(UserError, match="only 3 view"):
        solve_handeye(A[:3], B[:3])


def test_cli_handeye_needs_views(capsys):
    assert main(["calibrate", "handeye"]) == 2
    assert "give --views views.yaml (or --sim)" in capsys.readouterr().err
    assert main(["calibrate", "extrinsics"]) == 2
    assert "missing IMAGE, --camera, --views, --robot-camera" in capsys.readouterr().err


@pytest.mark.slow
def test_capture_records_frames_and_joint_angles_from_franky_sim(tmp_path, monkeypatch, capsys):
    """`calibrate capture` against franky-sim, a video file as the camera, Enter twice then q."""
    import io

    import cv2

    from stargazer.robot.franky_backend import FrankyBackend, FrankySim

    video = tmp_path / "cam.avi"
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (320, 240))
    for k in range(12):
        out.write(np.full((240, 320, 3), 20 * k, np.uint8))
    out.release()
    with FrankySim() as sim:
        monkeypatch.setattr("sys.stdin", io.StringIO("\n\nq\n"))
        assert main(["calibrate", "capture", "--robot-host", sim.host, "--camera", str(video), "--out",
                     str(tmp_path / "views"), "--ignore-realtime-kernel", "--flush", "2"]) == 0
        arm = FrankyBackend(sim.host, allow_no_realtime=True, yes=True)
        q_now = arm.state().q
        arm.close()
    assert "2 view(s)" in capsys.readouterr().out
    views = load_views(tmp_path / "views" / "views.yaml")
    assert len(views) == 2 and all(v.image.exists() for v in views)
    np.testing.assert_allclose(views[0].q, q_now, atol=1e-3)  # the arm stood still
    second = cv2.imread(str(views[1].image))
    assert second.shape == (240, 320, 3) and abs(float(second.mean()) - 60) < 6  # the 4th frame: 2 dropped per view
