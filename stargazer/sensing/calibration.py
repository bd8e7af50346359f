"""Camera calibration: intrinsics from board images, hand-eye of the robot camera's mount, and
the sensing camera's pose in the robot base frame (OpenCV underneath).

Each step is a function from detections to a result; the results save as YAML that
:func:`load_camera_model` and :func:`load_mount` read back with ``file:line:col`` errors::

    board = Board.parse("9x6", square=0.025)              # inner corners; or "charuco:7x5" + marker=
    views = detect_images(paths, board)                    # [(path, Detection | None, (w, h))]
    intr = calibrate_intrinsics([d for _, d, _ in views if d], size=(640, 480))
    intr.rms_px, intr.K, intr.dist                         # 0.19 px on opencv-doc's left01..14

    T_cam_board, rms = board_pose(detection, intr.K, intr.dist)  # 4x4 board -> camera, px
    he = solve_handeye(T_base_flange, T_cam_board)          # lists, one per arm pose
    he.mount                                                # CameraMount (panda_link8 -> camera)
    he.spread_mm, he.spread_deg                             # the board's scatter in the base frame

    ext = solve_extrinsics(T_base_robotcam, T_robotcam_board, T_sense_board)
    ext.T_base_camera                                       # sensing camera -> robot base

    save_calibration(path, intr.K, intr.dist, intr.size, ext.T_base_camera)  # or handeye=he
    cam = load_camera_model(path)                           # CameraModel (K, dist, size, T_base_camera)
    mount = load_mount("robot_camera.yaml")                 # CameraMount for PandaKinematics(mount)

All poses are 4x4 ``T_a_b`` mapping frame-``b`` points into frame ``a``; camera frames use
OpenCV axes (x right, y down, z forward).  The board frame has its origin at the board's first
inner corner, x along the first row, z into the board.  A chessboard's corner order is made
canonical (the first corner touches a dark corner square), so the board frame is the same in
every view.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from ..errors import Location, Problems, UserError

Progress = Callable[[str], None]

#: ChArUco dictionaries accepted by ``--dictionary``
DICTIONARIES = ("DICT_4X4_50", "DICT_4X4_100", "DICT_5X5_50", "DICT_5X5_100", "DICT_6X6_50", "DICT_6X6_250")
#: hand-eye methods of ``cv2.calibrateHandEye``
HANDEYE_METHODS = ("tsai", "park", "horaud", "andreff", "daniilidis")


# ------------------------------------------------------------------------------- boards
@dataclass(frozen=True)
class Detection:
    """A board found in one image: matching image (N, 2) and board (N, 3) points."""

    image_points: np.ndarray
    object_points: np.ndarray


@dataclass(frozen=True)
class Board:
    """A calibration target.  Chessboard: ``cols`` x ``rows`` inner corners.  ChArUco: squares."""

    cols: int
    rows: int
    square: float  # side of one square, metres
    kind: str = "chessboard"  # "chessboard" | "charuco"
    marker: float = 0.0  # ChArUco marker side, metres
    dictionary: str = "DICT_4X4_50"

    @classmethod
    def parse(cls, spec: str, square: float, marker: float | None = None, dictionary: str = "DICT_4X4_50") -> "Board":
        """``"9x6"`` (chessboard inner corners) or ``"charuco:7x5"`` (squares); ValueError explains a bad spec."""
        m = re.fullmatch(r"(?:(chessboard|charuco):)?(\d+)x(\d+)", spec.strip())
        if not m:
            raise ValueError(f"board must look like 9x6 (chessboard inner corners) or charuco:7x5 (squares), got '{spec}'")
        kind, cols, rows = m.group(1) or "chessboard", int(m.group(2)), int(m.group(3))
        if not square > 0:
            raise ValueError(f"square size must be > 0 metres, got {square}")
        if kind == "chessboard":
            if min(cols, rows) < 2:
                raise ValueError(f"a chessboard needs at least 2x2 inner corners, got {cols}x{rows}")
            if (cols % 2) == (rows % 2):
                raise ValueError(f"use a chessboard with one odd and one even count of inner corners (such as 9x6), "
                                 f"got {cols}x{rows}: its corner order is ambiguous")
            return cls(cols, rows, float(square))
        if min(cols, rows) < 3:
            raise ValueError(f"a ChArUco board needs at least 3x3 squares, got {cols}x{rows}")
        marker = float(marker) if marker else 0.75 * square
        if not 0 < marker < square:
            raise ValueError(f"marker size must be between 0 and the square size {square}, got {marker}")
        if dictionary not in DICTIONARIES:
            raise ValueError(f"unknown dictionary '{dictionary}' (known: {', '.join(DICTIONARIES)})")
        return cls(cols, rows, float(square), "charuco", marker, dictionary)

    def __str__(self) -> str:
        if self.kind == "chessboard":
            return f"{self.cols}x{self.rows} chessboard, {self.square * 1000:g} mm squares"
        return (f"{self.cols}x{self.rows} ChArUco ({self.dictionary}), {self.square * 1000:g} mm squares, "
                f"{self.marker * 1000:g} mm markers")

    def _charuco(self):
        import cv2

        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square, self.marker, d)

    def object_points(self) -> np.ndarray:
        """All corners (N, 3) in the board frame, in detection order."""
        if self.kind == "charuco":
            return np.asarray(self._charuco().getChessboardCorners(), np.float32).reshape(-1, 3)
        g = np.mgrid[0:self.cols, 0:self.rows].T.reshape(-1, 2)
        return np.hstack([g * self.square, np.zeros((len(g), 1))]).astype(np.float32)

    def image(self, px_per_square: int = 100, margin_squares: float = 1.0) -> np.ndarray:
        """A printable grey image of the board with a white margin (HxW uint8)."""
        margin = int(round(margin_squares * px_per_square))
        if self.kind == "charuco":
            size = (self.cols * px_per_square + 2 * margin, self.rows * px_per_square + 2 * margin)
            return self._charuco().generateImage(size, marginSize=margin)
        nx, ny = self.cols + 1, self.rows + 1  # squares
        img = np.full((ny * px_per_square + 2 * margin, nx * px_per_square + 2 * margin), 255, np.uint8)
        for i in range(nx):
            for j in range(ny):
                if (i + j) % 2 == 0:
                    y0, x0 = margin + j * px_per_square, margin + i * px_per_square
                    img[y0:y0 + px_per_square, x0:x0 + px_per_square] = 0
        return img

    def detect(self, image: np.ndarray) -> Detection | None:
        """The board in a grey or RGB/BGR image, with sub-pixel corners, or ``None``."""
        import cv2

        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if self.kind == "charuco":
            corners, ids, _, _ = cv2.aruco.CharucoDetector(self._charuco()).detectBoard(gray)
            if ids is None or len(ids) < 6:
                return None
            obj, img = self._charuco().matchImagePoints(corners, ids)
            return Detection(np.asarray(img, np.float32).reshape(-1, 2), np.asarray(obj, np.float32).reshape(-1, 3))
        size = (self.cols, self.rows)
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        ok, corners = cv2.findChessboardCorners(gray, size, flags=flags)
        if not ok:
            return None
        # refine in a window smaller than a square, or corners snap to their neighbours
        c = corners.reshape(-1, 2)
        step = float(np.linalg.norm(np.diff(c.reshape(self.rows, self.cols, 2), axis=1), axis=2).min())
        win = int(np.clip(0.4 * step, 2, 11))
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3)
        corners = cv2.cornerSubPix(gray, corners, (win, win), (-1, -1), crit).reshape(-1, 2)
        corners = _canonical_order(gray, corners, self.cols)
        return Detection(corners.astype(np.float32), self.object_points())


def _canonical_order(gray: np.ndarray, c: np.ndarray, cols: int) -> np.ndarray:
    """Reverse the corner list if the first corner's outer square is light: with one odd and one
    even count of inner corners the two ends of the list touch squares of opposite colours."""

    def outer_square(i0: int, i_row: int, i_col: int) -> float:
        p = c[i0] + 0.5 * (c[i0] - c[i_row]) + 0.5 * (c[i0] - c[i_col])
        x, y = int(round(p[0])), int(round(p[1]))
        h, w = gray.shape
        if not (0 <= x < w and 0 <= y < h):
            return float("nan")
        return float(gray[max(0, y - 1):y + 2, max(0, x - 1):x + 2].mean())

    n = len(c)
    first = outer_square(0, 1, cols)
    last = outer_square(n - 1, n - 2, n - 1 - cols)
    if math.isnan(first) or math.isnan(last):
        return c
    return c if first <= last else c[::-1].copy()


def detect_images(paths: Sequence[str | Path], board: Board, progress: Progress | None = None):
    """Read and detect each image: ``[(path, Detection | None, (w, h))]``; unreadable files raise UserError."""
    import cv2

    out = []
    for i, path in enumerate(paths):
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise UserError("cannot read image (missing or not an image file)", Location(str(path)))
        det = board.detect(img)
        size = (img.shape[1], img.shape[0])
        if progress:
            what = f"board found ({len(det.image_points)} corners)" if det else "no board"
            progress(f"[{i + 1}/{len(paths)}] {path}: {size[0]}x{size[1]}, {what}")
        out.append((str(path), det, size))
    return out


# --------------------------------------------------------------------------- intrinsics
@dataclass(frozen=True)
class Intrinsics:
    """``cv2.calibrateCamera``'s answer and its quality."""

    K: np.ndarray
    dist: np.ndarray  # (5,) k1 k2 p1 p2 k3
    size: tuple[int, int]
    rms_px: float
    view_rms_px: tuple[float, ...]

    def sanity_problems(self) -> list[str]:
        """Why the result looks wrong (empty if it looks like a real camera)."""
        w, h = self.size
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        out = []
        if not (fx > 0 and fy > 0) or abs(fx / fy - 1) > 0.05:
            out.append(f"fx {fx:.1f} and fy {fy:.1f} px differ by more than 5 % (square pixels expected)")
        hfov = math.degrees(2 * math.atan(w / (2 * fx))) if fx > 0 else float("nan")
        if not 20 <= hfov <= 130:
            out.append(f"horizontal field of view {hfov:.0f} deg is outside 20..130 deg")
        if abs(cx - w / 2) > 0.1 * w or abs(cy - h / 2) > 0.1 * h:
            out.append(f"principal point ({cx:.0f}, {cy:.0f}) is more than 10 % of the image from its centre "
                       f"({w / 2:.0f}, {h / 2:.0f})")
        return out


def calibrate_intrinsics(detections: Sequence[Detection], size: tuple[int, int], min_views: int = 4) -> Intrinsics:
    """Pinhole + 5-term distortion from boards seen in ``size`` images; too few views raise UserError."""
    import cv2

    if len(detections) < min_views:
        raise UserError(f"only {len(detections)} image(s) show the board; intrinsics need at least {min_views} "
                        "(tilt the board differently in each)")
    obj = [d.object_points.reshape(-1, 1, 3) for d in detections]
    img = [d.image_points.reshape(-1, 1, 2) for d in detections]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, tuple(size), None, None)
    per_view = []
    for o, i, r, t in zip(obj, img, rvecs, tvecs):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj - i) ** 2, axis=2)))))
    return Intrinsics(K, np.asarray(dist, float).reshape(-1)[:5], (int(size[0]), int(size[1])), float(rms), tuple(per_view))


def board_pose(det: Detection, K: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, float]:
    """4x4 board -> camera from one detection (planar PnP, then Levenberg-Marquardt), and the
    reprojection RMS in px (above ~1 px the corners do not fit a flat board: a bad detection)."""
    import cv2

    obj = det.object_points.reshape(-1, 1, 3).astype(np.float64)
    img = det.image_points.reshape(-1, 1, 2).astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise ValueError("solvePnP failed")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    return rt_to_matrix(rvec, tvec), float(np.sqrt(np.mean(np.sum((proj - img) ** 2, axis=2))))


def rt_to_matrix(rvec, tvec) -> np.ndarray:
    import cv2

    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, float).reshape(3))[0]
    T[:3, 3] = np.asarray(tvec, float).reshape(3)
    return T


def pose_error(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """(translation error mm, rotation error deg) between two 4x4 poses."""
    dR = T_est[:3, :3].T @ T_true[:3, :3]
    ang = math.degrees(math.acos(float(np.clip((np.trace(dR) - 1) / 2, -1.0, 1.0))))
    return float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]) * 1000), ang


def _mean_pose(Ts: Sequence[np.ndarray]) -> tuple[np.ndarray, float, float]:
    """Mean of rigid poses and the RMS scatter about it (mm, deg)."""
    from scipy.spatial.transform import Rotation

    Ts = np.asarray(Ts)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_matrix(Ts[:, :3, :3]).mean().as_matrix()
    T[:3, 3] = Ts[:, :3, 3].mean(axis=0)
    errs = np.array([pose_error(Ti, T) for Ti in Ts])
    return T, float(np.sqrt(np.mean(errs[:, 0] ** 2))), float(np.sqrt(np.mean(errs[:, 1] ** 2)))


# ------------------------------------------------------------------------------ hand-eye
@dataclass(frozen=True)
class HandEye:
    """The robot camera's mount from ``cv2.calibrateHandEye``."""

    T_flange_camera: np.ndarray  # camera -> panda_link8
    T_base_board: np.ndarray  # where the fixed board lies (mean over the views)
    spread_mm: float  # RMS scatter of the board's position over the views
    spread_deg: float
    views: int
    method: str

    @property
    def mount(self):
        """The result as a :class:`~stargazer.robot.kinematics.CameraMount`."""
        return mount_from_matrix(self.T_flange_camera)


def solve_handeye(T_base_flange: Sequence[np.ndarray], T_cam_board: Sequence[np.ndarray], method: str = "park",
                  min_views: int = 5) -> HandEye:
    """Eye-in-hand: arm poses (``panda_link8`` in the base) and the board seen from each."""
    import cv2

    if len(T_base_flange) != len(T_cam_board):
        raise ValueError("one board pose per arm pose is needed")
    if len(T_cam_board) < min_views:
        raise UserError(f"only {len(T_cam_board)} view(s) show the board; hand-eye needs at least {min_views} "
                        "(rotate the camera about different axes between views)")
    if method not in HANDEYE_METHODS:
        raise ValueError(f"unknown hand-eye method '{method}' (known: {', '.join(HANDEYE_METHODS)})")
    flag = getattr(cv2, f"CALIB_HAND_EYE_{method.upper()}")
    R, t = cv2.calibrateHandEye([A[:3, :3] for A in T_base_flange], [A[:3, 3] for A in T_base_flange],
                                [B[:3, :3] for B in T_cam_board], [B[:3, 3] for B in T_cam_board], method=flag)
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, np.asarray(t).reshape(3)
    T_board, s_mm, s_deg = _mean_pose([A @ X @ B for A, B in zip(T_base_flange, T_cam_board)])
    return HandEye(X, T_board, s_mm, s_deg, len(T_cam_board), method)


def mount_from_matrix(T_flange_camera: np.ndarray):
    """A :class:`~stargazer.robot.kinematics.CameraMount` (translation, yaw, tilt, roll) for a 4x4."""
    from scipy.spatial.transform import Rotation

    from ..robot.kinematics import CameraMount

    yaw, tilt, roll = Rotation.from_matrix(T_flange_camera[:3, :3]).as_euler("ZYZ")
    return CameraMount(tuple(float(v) for v in T_flange_camera[:3, 3]), float(yaw), float(tilt), float(roll))


# ---------------------------------------------------------------------------- extrinsics
@dataclass(frozen=True)
class Extrinsics:
    """The sensing camera's pose in the robot base frame, through a board both cameras saw."""

    T_base_camera: np.ndarray
    T_base_board: np.ndarray
    spread_mm: float  # RMS scatter of the board over the robot camera's views
    spread_deg: float
    views: int


def solve_extrinsics(T_base_robotcam: Sequence[np.ndarray], T_robotcam_board: Sequence[np.ndarray],
                     T_sense_board: Sequence[np.ndarray]) -> Extrinsics:
    """Board in the base (robot camera from FK + mount) composed with the board in the sensing camera."""
    if not T_base_robotcam or len(T_base_robotcam) != len(T_robotcam_board):
        raise UserError("the robot camera must see the board in at least one view")
    if not T_sense_board:
        raise UserError("the sensing camera must see the board in at least one image")
    T_board, s_mm, s_deg = _mean_pose([A @ B for A, B in zip(T_base_robotcam, T_robotcam_board)])
    T_sense, _, _ = _mean_pose(list(T_sense_board))
    return Extrinsics(T_board @ np.linalg.inv(T_sense), T_board, s_mm, s_deg, len(T_robotcam_board))


# ---------------------------------------------------------------------------------- files
def _rounded(a, digits: int = 8) -> list:
    return np.round(np.asarray(a, float), digits).tolist()


def _dump(path: str | Path, doc: dict, header: str) -> None:
    import yaml

    Path(path).write_text(header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None), encoding="utf-8")


def save_calibration(path: str | Path, K, dist, size, T_base_camera=None, handeye: "HandEye | None" = None,
                     report: Mapping | None = None) -> None:
    """Write a calibration file: ``camera:`` (the CameraModel fields; ``T_base_camera`` only once
    extrinsics are known), with ``handeye`` also ``mount:`` (CameraMount fields) and
    ``T_flange_camera`` (panda_link8 <- camera), and ``calibration:`` (how it was obtained)."""
    cam = {"K": _rounded(K, 6), "dist": _rounded(np.asarray(dist).reshape(-1)[:5]), "size": [int(size[0]), int(size[1])]}
    if T_base_camera is not None:
        cam["T_base_camera"] = _rounded(T_base_camera)
    doc: dict = {"camera": cam}
    report = dict(report or {})
    if handeye is not None:
        m = handeye.mount
        doc["mount"] = {"translation": _rounded(m.translation), "yaw": round(m.yaw, 8), "tilt": round(m.tilt, 8),
                        "roll": round(m.roll, 8)}
        doc["T_flange_camera"] = _rounded(handeye.T_flange_camera)
        report["handeye"] = {"views": handeye.views, "method": handeye.method,
                             "board_spread_mm": round(handeye.spread_mm, 3),
                             "board_spread_deg": round(handeye.spread_deg, 4)}
    if report:
        doc["calibration"] = report
    _dump(path, doc, "# stargazer calibrate (OpenCV camera axes x right, y down, z forward; metres, radians)\n")


def _section(doc, key: str, path: str) -> Mapping:
    if not isinstance(doc, Mapping):
        raise UserError("a calibration file must be a mapping", getattr(doc, "location", Location(path, 1, 1)))
    if key not in doc:
        raise UserError(f"no '{key}:' section (write this file with `stargazer calibrate`)", doc.location)
    sec = doc[key]
    if not isinstance(sec, Mapping):
        raise UserError(f"'{key}' must be a mapping", doc.value_loc(key))
    return sec


def load_camera_model(path: str | Path, need_pose: bool = True):
    """The ``camera:`` section of a calibration file as a CameraModel.

    ``need_pose=False`` accepts an intrinsics-only file (``T_base_camera`` is then the identity);
    otherwise a missing pose is an error that says which command adds it.  Every problem is a
    :class:`~stargazer.errors.UserError` with ``file:line:col``.
    """
    from ..yamlsrc import load_yaml

    path = str(path)
    cam = _section(load_yaml(path), "camera", path)
    if "T_base_camera" not in cam:
        if need_pose:
            raise UserError("the camera has intrinsics but no 'T_base_camera' (its pose in the robot base frame): "
                            "run `stargazer calibrate extrinsics`", cam.location)
        with_pose = type(cam)(cam)
        with_pose.__dict__.update(cam.__dict__)  # keeps the yamlsrc locations
        with_pose["T_base_camera"] = np.eye(4).tolist()
        cam = with_pose
    return _camera_model(cam, path)


def _camera_model(d: Mapping, path: str):
    try:
        from .camera_model import CameraModel
    except ImportError:  # the perception work adds stargazer/sensing/camera_model.py; until then, checked fields
        return _checked_fields(d, path)
    return CameraModel.from_dict(d, path)


def _checked_fields(d: Mapping, path: str) -> dict:
    problems = Problems()
    loc = getattr(d, "value_loc", lambda k: Location(path))
    shapes = {"K": (3, 3), "dist": (5,), "size": (2,), "T_base_camera": (4, 4)}
    out = {}
    for k, shape in shapes.items():
        try:
            a = np.asarray(d.get(k), float)
            ok = a.shape == shape and bool(np.all(np.isfinite(a)))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            problems.add(loc(k), f"'{k}' must be {' x '.join(map(str, shape))} numbers")
        else:
            out[k] = a
    problems.raise_if_any()
    out["size"] = (int(out["size"][0]), int(out["size"][1]))
    return out


def load_mount(path: str | Path):
    """The ``mount:`` section of ``stargazer calibrate handeye``'s file as a CameraMount."""
    from ..robot.kinematics import CameraMount
    from ..yamlsrc import load_yaml

    path = str(path)
    m = _section(load_yaml(path), "mount", path)
    problems = Problems()
    for k in m:
        if k not in ("translation", "yaw", "tilt", "roll"):
            problems.add(m.loc_of(k), f"unknown mount key '{k}' (known: translation, yaw, tilt, roll)")
    t = m.get("translation")
    if not (isinstance(t, list) and len(t) == 3 and all(_is_num(v) and abs(v) < 1.0 for v in t)):
        problems.add(m.value_loc("translation") if "translation" in m else m.location,
                     "'translation' must be [x, y, z] metres (each within 1 m of the flange)")
    for k in ("yaw", "tilt", "roll"):
        if k not in m:
            problems.add(m.location, f"mount is missing '{k}' (radians)")
        elif not _is_num(m[k]):
            problems.add(m.value_loc(k), f"'{k}' must be a number (radians)")
    problems.raise_if_any()
    return CameraMount(tuple(float(v) for v in t), float(m["yaw"]), float(m["tilt"]), float(m["roll"]))


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class View:
    """One robot camera image and the arm's joint angles when it was taken."""

    image: Path
    q: np.ndarray


def load_views(path: str | Path) -> list[View]:
    """``views.yaml``: ``views: [{image: FILE, q: [7 joint angles, rad]}, ...]``; images relative to the file."""
    from ..yamlsrc import load_yaml

    path = str(path)
    views = load_yaml(path)
    if isinstance(views, Mapping) and "views" in views:
        views = views["views"]
    if not isinstance(views, list):
        raise UserError("expected 'views:' with a list of {image: FILE, q: [7 joint angles]}",
                        getattr(views, "location", Location(path, 1, 1)))
    problems = Problems()
    out = []
    base = Path(path).parent
    for i, v in enumerate(views):
        where = views.loc_at(i)
        if not isinstance(v, Mapping) or "image" not in v or "q" not in v:
            problems.add(where, "each view needs 'image' (a file) and 'q' (7 joint angles, rad)")
            continue
        q = v["q"]
        if not (isinstance(q, list) and len(q) == 7 and all(_is_num(x) for x in q)):
            problems.add(v.value_loc("q"), "'q' must be 7 joint angles in radians")
            continue
        if not isinstance(v["image"], str):
            problems.add(v.value_loc("image"), "'image' must be a file name")
            continue
        out.append(View(base / v["image"], np.asarray(q, float)))
    problems.raise_if_any()
    return out


def save_views(path: str | Path, views: Iterable[View]) -> None:
    base = Path(path).parent
    doc = {"views": [{"image": str(Path(v.image).relative_to(base)) if Path(v.image).is_relative_to(base) else str(v.image),
                      "q": _rounded(v.q, 6)} for v in views]}
    _dump(path, doc, "# robot camera views: each image with the arm's joint angles (rad) when it was taken\n")


__all__ = [
    "Board", "Detection", "Intrinsics", "HandEye", "Extrinsics", "View", "detect_images", "calibrate_intrinsics",
    "board_pose", "solve_handeye", "solve_extrinsics", "mount_from_matrix", "pose_error", "save_calibration",
    "load_camera_model", "load_mount", "load_views", "save_views",
]
