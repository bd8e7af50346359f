"""A calibrated camera: intrinsics, distortion, image size and its pose in the robot base frame.

This is the one thing the perception stage needs to know about a camera, and what
``stargazer calibrate`` produces.  Axes follow OpenCV: the camera frame has ``x`` right,
``y`` down and ``z`` forward (the optical axis); ``T_base_camera`` maps camera-frame points to
the robot base frame (``p_base = T_base_camera @ [p_cam, 1]``)::

    cam = CameraModel.looking_at(eye=[0.3, 0.0, 0.45], target=[1.75, 0.0, 0.3], size=(640, 480), hfov_deg=70)
    uv = cam.project([[1.75, 0.0, 0.55]])           # (1, 2) pixels
    cam.to_base(cam.backproject(uv, depth=[1.45]))  # back to the base frame
    CameraModel.from_dict(cam.to_dict()) == cam      # plain lists/floats, YAML-ready

:meth:`from_dict` validates; given a mapping loaded by :func:`stargazer.yamlsrc.load_yaml`
its errors carry ``file:line:col`` (a :class:`~stargazer.errors.UserError`, exit code 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import Location, Problems, UserError

FIELDS = ("K", "dist", "size", "T_base_camera")


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)


@dataclass(frozen=True, eq=False)
class CameraModel:
    #: 3x3 pinhole intrinsics (fx, fy, cx, cy in pixels)
    K: np.ndarray
    #: OpenCV distortion (k1, k2, p1, p2, k3)
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    #: image (width, height) in pixels the intrinsics belong to
    size: tuple[int, int] = (640, 480)
    #: camera -> robot base, 4x4, OpenCV camera axes (x right, y down, z forward)
    T_base_camera: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, float).reshape(3, 3))
        object.__setattr__(self, "dist", np.asarray(self.dist, float).reshape(5))
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))
        object.__setattr__(self, "T_base_camera", np.asarray(self.T_base_camera, float).reshape(4, 4))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CameraModel):
            return NotImplemented
        return (self.size == other.size and np.allclose(self.K, other.K) and np.allclose(self.dist, other.dist)
                and np.allclose(self.T_base_camera, other.T_base_camera))

    # ------------------------------------------------------------------ geometry
    @property
    def R(self) -> np.ndarray:
        """Rotation camera -> base (3x3)."""
        return self.T_base_camera[:3, :3]

    @property
    def position(self) -> np.ndarray:
        """The optical centre in the base frame."""
        return self.T_base_camera[:3, 3].copy()

    def to_base(self, p_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) -> base frame (N, 3)."""
        p = np.atleast_2d(np.asarray(p_cam, float))
        return p @ self.R.T + self.T_base_camera[:3, 3]

    def to_camera(self, p_base: np.ndarray) -> np.ndarray:
        """Base-frame points (N, 3) -> camera frame (N, 3)."""
        p = np.atleast_2d(np.asarray(p_base, float))
        return (p - self.T_base_camera[:3, 3]) @ self.R

    def project(self, p_base: np.ndarray) -> np.ndarray:
        """Base-frame points (N, 3) -> distorted pixels (N, 2)."""
        import cv2

        pc = self.to_camera(p_base)
        uv, _ = cv2.projectPoints(pc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K, self.dist)
        return uv.reshape(-1, 2)

    def normalized(self, uv: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) -> undistorted normalised image points (N, 2), z = 1."""
        uv = np.atleast_2d(np.asarray(uv, float))
        if not self.dist.any():
            return (uv - self.K[:2, 2]) / np.diag(self.K)[:2]
        import cv2

        return cv2.undistortPoints(uv.reshape(-1, 1, 2), self.K, self.dist).reshape(-1, 2)

    def backproject(self, uv: np.ndarray, depth: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pixels (N, 2) and their depths along the optical axis (z, metres) -> camera frame (N, 3)."""
        xy = self.normalized(uv)
        z = np.asarray(depth, float).reshape(-1, 1)
        return np.hstack([xy * z, z])

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit viewing rays (N, 3) through pixels, in the base frame."""
        xy = self.normalized(uv)
        d = np.hstack([xy, np.ones((len(xy), 1))]) @ self.R.T
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def scaled(self, size: tuple[int, int]) -> "CameraModel":
        """The same camera at another resolution (same field of view)."""
        sx, sy = size[0] / self.size[0], size[1] / self.size[1]
        K = self.K.copy()
        K[0] *= sx
        K[1] *= sy
        return CameraModel(K, self.dist, size, self.T_base_camera)

    # ------------------------------------------------------------------ construction
    @classmethod
    def looking_at(cls, eye: Sequence[float], target: Sequence[float], size: tuple[int, int] = (640, 480),
                   hfov_deg: float = 70.0, up: Sequence[float] = (0.0, 0.0, 1.0)) -> "CameraModel":
        """An undistorted camera at ``eye`` (base frame) whose optical axis passes through ``target``."""
        eye, target = np.asarray(eye, float), np.asarray(target, float)
        z = target - eye
        z /= np.linalg.norm(z)
        x = np.cross(z, np.asarray(up, float))
        if np.linalg.norm(x) < 1e-9:
            raise ValueError("looking_at: the view direction is parallel to 'up'")
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, y, z])
        T[:3, 3] = eye
        w, h = size
        f = (w / 2) / np.tan(np.radians(hfov_deg) / 2)
        K = np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]])
        return cls(K, np.zeros(5), (w, h), T)

    @classmethod
    def default(cls, size: tuple[int, int] = (640, 480)) -> "CameraModel":
        """An uncalibrated guess: a 70 deg webcam beside the robot base, 0.45 m above the table,
        looking at the instructor's chest (see :data:`stargazer.workcell.WORKCELL`)."""
        from ..workcell import WORKCELL

        target = WORKCELL.instructor_home + np.array([0.0, 0.0, 0.45])
        return cls.looking_at([0.1, 0.0, 0.45], target, size, 70.0)

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        """Plain lists and numbers (YAML/JSON-ready)."""
        return {
            "K": np.asarray(self.K, float).round(6).tolist(),
            "dist": np.asarray(self.dist, float).round(8).tolist(),
            "size": [int(self.size[0]), int(self.size[1])],
            "T_base_camera": np.asarray(self.T_base_camera, float).round(8).tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "<camera model>") -> "CameraModel":
        """Validate and build; every problem is reported at once (``UserError``)."""
        problems = Problems()
        top = getattr(d, "location", Location(where))
        if not isinstance(d, Mapping):
            raise UserError(f"a camera model must be a mapping with {', '.join(FIELDS)}", top)
        loc = (lambda k: d.value_loc(k)) if hasattr(d, "value_loc") else (lambda k: top)
        for k in d:
            if k not in FIELDS:
                from ..errors import did_you_mean

                kl = d.loc_of(k) if hasattr(d, "loc_of") else top
                problems.add(kl, f"unknown camera model key '{k}'{did_you_mean(str(k), FIELDS)}")
        for k in ("K", "size", "T_base_camera"):
            if k not in d:
                problems.add(top, f"camera model is missing '{k}'")
        problems.raise_if_any()

        def matrix(k: str, shape: tuple[int, ...]) -> np.ndarray | None:
            v = d[k]
            try:
                a = np.array(v, dtype=object)
                ok = a.shape == shape and all(_is_num(x) for x in a.ravel())
            except (ValueError, TypeError):
                ok = False
            if not ok:
                problems.add(loc(k), f"'{k}' must be {' x '.join(map(str, shape))} numbers")
                return None
            return np.asarray(v, float)

        K = matrix("K", (3, 3))
        if K is not None and not (K[0, 0] > 0 and K[1, 1] > 0 and np.allclose(K[2], [0, 0, 1])):
            problems.add(loc("K"), "'K' must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
        dist = np.zeros(5)
        if "dist" in d:
            dv = d["dist"]
            if isinstance(dv, (list, tuple)) and len(dv) in (4, 5, 8, 12, 14) and all(_is_num(x) for x in dv):
                dist = np.zeros(5)
                n = min(5, len(dv))
                dist[:n] = dv[:n]
                if len(dv) > 5 and any(dv[5:]):
                    problems.add(loc("dist"), "'dist': only the 5-term model (k1, k2, p1, p2, k3) is supported")
            else:
                problems.add(loc("dist"), "'dist' must be 5 numbers (k1, k2, p1, p2, k3)")
        sz = d["size"]
        if not (isinstance(sz, (list, tuple)) and len(sz) == 2 and all(isinstance(x, int) and not isinstance(x, bool)
                                                                      and 16 <= x <= 16384 for x in sz)):
            problems.add(loc("size"), "'size' must be [width, height] pixels (integers)")
            sz = (640, 480)
        T = matrix("T_base_camera", (4, 4))
        if T is not None:
            R = T[:3, :3]
            if not (np.allclose(R @ R.T, np.eye(3), atol=1e-3) and np.linalg.det(R) > 0 and np.allclose(T[3], [0, 0, 0, 1])):
                problems.add(loc("T_base_camera"), "'T_base_camera' must be a rigid transform (orthonormal rotation, "
                                                   "det +1, last row 0 0 0 1)")
        problems.raise_if_any()
        return cls(K, dist, (int(sz[0]), int(sz[1])), T)

    @classmethod
    def load(cls, path: str | Path, key: str | None = None) -> "CameraModel":
        """Read a YAML file holding the fields at the top level, or under ``key``
        (e.g. a calibration file's ``sensing_camera``)."""
        from ..yamlsrc import load_yaml

        doc = load_yaml(path)
        if key is not None:
            if not isinstance(doc, Mapping) or key not in doc:
                raise UserError(f"no '{key}' camera model in this file", getattr(doc, "location", Location(str(path))))
            doc = doc[key]
        return cls.from_dict(doc, str(path))

    def save(self, path: str | Path) -> None:
        import yaml

        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None))
