"""A calibration rig in PyBullet: a printed board on the table, the arm moved through views,
and a second (sensing) camera at a known pose, so calibration runs end to end without hardware::

    from stargazer.sensing.calibration import Board
    from stargazer.sensing.calibration_sim import SimRig

    with SimRig(Board.parse("9x6", square=0.025)) as rig:
        qs = rig.handeye_poses(12, seed=0)           # joint configurations that see the whole board
        views = rig.capture(qs, "out/views")         # renders + out/views/views.yaml
        img = rig.render_sensing(T_base_camera)      # what a camera at that pose sees
        rig.K                                        # the robot camera's true intrinsics (renders)

The robot camera is the kinematics' camera frame (:class:`~stargazer.robot.kinematics.CameraMount`,
the default mount unless one is given) rendered by :class:`~stargazer.robot.pybullet_backend.PyBulletBackend`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .calibration import Board, Progress, View, save_views

#: where the board lies: on the table's near edge, in front of the robot, long side across (y)
BOARD_CENTER = (0.92, -0.05, 0.0005)


def pinhole(size: tuple[int, int], fov_deg: float) -> np.ndarray:
    """3x3 intrinsics of a PyBullet render (horizontal ``fov_deg``), OpenCV pixel centres."""
    w, h = size
    f = (w / 2) / math.tan(math.radians(fov_deg) / 2)
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


class SimRig:
    """PyBullet with a board on the table; renders from the robot camera or any other pose."""

    def __init__(self, board: Board, mount=None, size: tuple[int, int] = (640, 360), fov_deg: float = 60.0,
                 px_per_square: int = 64):
        from ..robot.kinematics import PandaKinematics, default_kinematics
        from ..robot.pybullet_backend import PyBulletBackend

        self.board = board
        self.kin = PandaKinematics(mount) if mount is not None else default_kinematics()
        self.size, self.fov_deg = (int(size[0]), int(size[1])), float(fov_deg)
        self.K = pinhole(self.size, self.fov_deg)
        self.sim = PyBulletBackend(render_size=self.size, kin=self.kin)
        image = board.image(px_per_square, margin_squares=1.0)
        scale = board.square / px_per_square  # metres per texture pixel
        w, h = image.shape[1] * scale, image.shape[0] * scale
        # the picture's x (columns) along world +y, its y (rows up) along world -x
        self.T_base_picture = np.eye(4)
        self.T_base_picture[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        self.T_base_picture[:3, 3] = BOARD_CENTER
        self.sim.add_picture(image, (w, h), self.T_base_picture)
        self.board_size = (w, h)
        self.sim.start(self.kin_neutral())

    @staticmethod
    def kin_neutral() -> np.ndarray:
        from ..robot.kinematics import NEUTRAL_Q

        return np.array(NEUTRAL_Q)

    def board_corners_base(self) -> np.ndarray:
        """The picture's four corners in the base frame (for visibility checks)."""
        w, h = self.board_size
        c = np.array([[-w / 2, -h / 2, 0, 1], [w / 2, -h / 2, 0, 1], [w / 2, h / 2, 0, 1], [-w / 2, h / 2, 0, 1]])
        return (self.T_base_picture @ c.T).T[:, :3]

    def visible(self, T_base_camera: np.ndarray, K: np.ndarray, size: tuple[int, int], margin: float = 12.0) -> bool:
        """Whether the whole board lies inside the image (with ``margin`` px) of a camera at that pose."""
        pc = (np.linalg.inv(T_base_camera) @ np.c_[self.board_corners_base(), np.ones(4)].T).T[:, :3]
        if np.any(pc[:, 2] < 0.1):
            return False
        uv = (K @ pc.T).T
        uv = uv[:, :2] / uv[:, 2:]
        return bool(np.all((uv >= margin) & (uv <= np.array(size) - 1 - margin)))

    def handeye_poses(self, n: int, seed: int = 0, distance: tuple[float, float] = (0.36, 0.55),
                      tilt_deg: tuple[float, float] = (5.0, 40.0), roll_deg: float = 30.0) -> list[np.ndarray]:
        """``n`` reachable joint configurations whose camera sees the whole board from varied directions."""
        from ..planner.baseline import BaselinePlanner, look_at

        rng = np.random.default_rng(seed)
        ik = BaselinePlanner(self.kin, ik_iterations=80)
        c = np.array(BOARD_CENTER)
        out: list[np.ndarray] = []
        for _ in range(40 * n):
            if len(out) == n:
                break
            d = rng.uniform(*distance)
            tilt = math.radians(rng.uniform(*tilt_deg))
            az = math.radians(rng.uniform(-80, 80))  # around the direction towards the robot (-x)
            eye = c + d * np.array([-math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])
            target = c + rng.uniform(-0.03, 0.03, 3) * [1, 1, 0]
            R = look_at(eye, target, np.array([0.0, -1.0, 0.0]))
            a = math.radians(rng.uniform(-roll_deg, roll_deg))
            Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R @ Rz, eye
            if not self.visible(T, self.K, self.size, margin=16.0):
                continue
            q = ik.ik_step(self.kin_neutral(), T)
            got = self.kin.camera_pose(q)
            if np.linalg.norm(got[:3, 3] - eye) > 1e-3 or np.linalg.norm(got[:3, :3] - T[:3, :3]) > 2e-3:
                continue
            out.append(q)
        if len(out) < n:
            raise RuntimeError(f"found only {len(out)} of {n} reachable views of the board")
        return out

    def render_robot(self, q: np.ndarray) -> np.ndarray:
        """The robot camera's RGB image with the arm at ``q``."""
        self.sim.start(q)
        return self.sim.render(self.fov_deg)

    def render_sensing(self, T_base_camera: np.ndarray, size: tuple[int, int] = (640, 480),
                       fov_deg: float = 70.0) -> np.ndarray:
        """RGB image of a camera at ``T_base_camera`` (OpenCV axes); intrinsics ``pinhole(size, fov_deg)``."""
        return self.sim.render(fov_deg, size[0], size[1], pose=T_base_camera)

    def capture(self, qs: Sequence[np.ndarray], out_dir: str | Path, progress: Progress | None = None) -> list[View]:
        """Render each configuration to ``out_dir/view_NN.png`` and write ``out_dir/views.yaml``."""
        import cv2

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        views = []
        for i, q in enumerate(qs):
            path = out / f"view_{i + 1:02d}.png"
            cv2.imwrite(str(path), self.render_robot(q)[:, :, ::-1])
            views.append(View(path, np.asarray(q, float)))
            if progress:
                progress(f"[{i + 1}/{len(qs)}] rendered {path}")
        save_views(out / "views.yaml", views)
        return views

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> "SimRig":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
