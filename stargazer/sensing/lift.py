"""From image landmarks to metres in the robot base frame, with or without a depth image.

Two lifters share one interface, ``lift(det, t, depth=None) -> {joint: (3,) base-frame
metres}`` (only joints seen this frame; a rejected joint is absent):

- :class:`DepthLifter` (RGB-D): each joint's pixel is looked up in the depth image aligned to
  colour (median of the valid pixels in a small window; holes and out-of-range values are
  rejected), deprojected through the camera model, and smoothed by a short temporal median.
- :class:`WebcamLifter` (plain webcam): MediaPipe's metric *world* landmarks give the body's
  shape in metres; one translation places it so it reprojects onto the 2D landmarks, with the
  known set-up as a prior (the instructor stands behind the bench, so the spine base is near
  ``WORKCELL.instructor_home``), and low hands are put on the table plane.
  Error model: see ``SENSING.md`` and :data:`WEBCAM_ERROR`.

::

    lifter = WebcamLifter(cam)                       # or DepthLifter(cam)
    joints = lifter.lift(det, t)                     # det: a sensing.detect.Detection
    head_direction(det.face, cam)                    # unit vector, base frame, or None
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..cues.state import JOINTS
from ..workcell import WORKCELL, Workcell
from .camera_model import CameraModel
from .detect import FACE_CHIN, FACE_EYE_L, FACE_EYE_R, FACE_FOREHEAD, JOINT_MATRIX, Detection

#: measured webcam error (metres, per joint) of :class:`WebcamLifter` on synthetic skeletons
#: (``tests/test_sensing_lift.py``): the bound the test holds; see SENSING.md for the model
WEBCAM_ERROR = {"p50": 0.07, "p95": 0.18, "low_hands_p50": 0.03}
LOW_HAND_JOINTS = ("wrist_left", "wrist_right", "hand_tip_left", "hand_tip_right")


class TemporalMedian:
    """Per-joint median over the last ``window`` frames not older than ``max_age`` seconds."""

    def __init__(self, window: int = 3, max_age: float = 0.5):
        self.window, self.max_age = window, max_age
        self._hist: dict[str, deque] = {}

    def __call__(self, joints: dict[str, np.ndarray], t: float) -> dict[str, np.ndarray]:
        out = {}
        for j, p in joints.items():
            h = self._hist.setdefault(j, deque(maxlen=self.window))
            while h and t - h[0][0] > self.max_age:
                h.popleft()
            h.append((t, np.asarray(p, float)))
            out[j] = np.median(np.array([q for _, q in h]), axis=0)
        return out


class DepthLifter:
    """Deprojects each joint's pixel with the aligned depth image (metres, colour-sized)."""

    def __init__(self, camera: CameraModel, radius: int = 3, min_valid: float = 0.3,
                 z_range: tuple[float, float] = (0.2, 6.0), window: int = 3):
        self.camera, self.radius, self.min_valid, self.z_range = camera, radius, min_valid, z_range
        self.median = TemporalMedian(window)
        self.rejected = 0

    def depth_at(self, depth: np.ndarray, uv: np.ndarray) -> float | None:
        """Median valid depth (m) in the window around pixel ``uv``, or None for a hole."""
        h, w = depth.shape
        u, v = int(round(uv[0])), int(round(uv[1]))
        r = self.radius
        if not (0 <= u < w and 0 <= v < h):
            return None
        patch = depth[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1].ravel()
        ok = patch[(patch >= self.z_range[0]) & (patch <= self.z_range[1])]
        if ok.size < self.min_valid * (2 * r + 1) ** 2:
            return None
        return float(np.median(ok))

    def lift_pixels(self, pixels: dict[str, np.ndarray], depth: np.ndarray, t: float) -> dict[str, np.ndarray]:
        """Joint pixels -> base-frame joints (holes rejected, then the temporal median)."""
        names, uvs, zs = [], [], []
        for j, uv in pixels.items():
            z = self.depth_at(depth, uv)
            if z is None:
                self.rejected += 1
                continue
            names.append(j)
            uvs.append(uv)
            zs.append(z)
        if not names:
            return self.median({}, t)
        pb = self.camera.to_base(self.camera.backproject(np.array(uvs), zs))
        return self.median(dict(zip(names, pb)), t)

    def lift(self, det: Detection, t: float, depth: np.ndarray | None = None) -> dict[str, np.ndarray]:
        if depth is None:
            raise ValueError("DepthLifter needs the aligned depth image")
        return self.lift_pixels(det.joints_px, depth, t)


@dataclass
class WebcamLifter:
    """Places MediaPipe's metric world landmarks with the calibrated camera and the set-up."""

    camera: CameraModel
    workcell: Workcell = WORKCELL
    #: how far (m, 1 sigma) the spine base may be from ``instructor_home`` along x
    standing_sigma: float = 0.10
    #: relative error (1 sigma) of MediaPipe's metric scale (it assumes an average body)
    size_sigma: float = 0.08
    #: a wrist/hand tip placed below table_z + this is put on the table plane
    low_hand: float = 0.08
    hand_thickness: float = 0.03
    #: ... when the table point is this close (m) to where the world landmarks put the hand
    snap_radius: float = 0.3

    def placement(self, uv: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, float]:
        """Camera-frame position ``t`` of the world landmarks' origin (the hip centre) and the
        body's scale ``lam``: camera-frame points are ``lam * (world + t)``.

        ``t`` solves ``x_i (W_iz + t_z) = W_ix + t_x`` (and y) in least squares.  A single
        image cannot tell a big body far away from a small one near (``lam * t`` reprojects the
        same), so ``lam`` fuses MediaPipe's average-body scale (1 +- ``size_sigma``) with the
        set-up prior (the spine base stands at ``instructor_home`` x +- ``standing_sigma``)."""
        xy = self.camera.normalized(uv)
        n = len(xy)
        A = np.zeros((2 * n, 3))
        b = np.zeros(2 * n)
        A[0::2, 0] = 1
        A[0::2, 2] = -xy[:, 0]
        b[0::2] = xy[:, 0] * world[:, 2] - world[:, 0]
        A[1::2, 1] = 1
        A[1::2, 2] = -xy[:, 1]
        b[1::2] = xy[:, 1] * world[:, 2] - world[:, 1]
        t, *_ = np.linalg.lstsq(A, b, rcond=None)
        if t[2] <= 0.1:  # degenerate (behind the camera): the set-up alone places the hips
            t = self.camera.to_camera(self.workcell.instructor_home[None])[0]
            return t, 1.0
        # the prior on the hip centre's base-frame x: R[0] . (lam t) + c_x = home_x
        along = float(self.camera.R[0] @ t)
        lam = 1.0
        if abs(along) > 0.2:
            lam_prior = (self.workcell.instructor_home[0] - self.camera.position[0]) / along
            w1, w2 = 1.0 / self.size_sigma ** 2, (along / self.standing_sigma) ** 2
            lam = (w1 * 1.0 + w2 * lam_prior) / (w1 + w2)
        return t, float(np.clip(lam, 0.5, 2.0))

    def lift_world(self, uv: np.ndarray, vis: np.ndarray, world: np.ndarray) -> dict[str, np.ndarray]:
        """33 pose landmarks (pixels, visibility, world metres) -> base-frame joints."""
        seen = vis >= 0.5
        if seen.sum() < 4:
            seen = np.argsort(vis)[-4:]
        t, lam = self.placement(uv[seen], world[seen])
        cam_pts = lam * (JOINT_MATRIX @ (world + t))
        base = self.camera.to_base(cam_pts)
        jvis = {j: float(min(vis[JOINT_MATRIX[i] > 0])) for i, j in enumerate(JOINTS)}
        out = {j: base[i] for i, j in enumerate(JOINTS) if jvis[j] >= 0.5}
        table = self.workcell.table_z + self.hand_thickness
        near, far = self.workcell.table_near_x - 0.1, self.workcell.table_far_x + 0.1
        for j in LOW_HAND_JOINTS:
            if j in out and out[j][2] < self.workcell.table_z + self.low_hand:
                i = JOINTS.index(j)
                ray = self.camera.rays((JOINT_MATRIX[i] @ uv)[None])[0]
                if abs(ray[2]) > 1e-6:
                    s = (table - self.camera.position[2]) / ray[2]
                    p = self.camera.position + s * ray
                    if s > 0 and near <= p[0] <= far and np.linalg.norm(p - out[j]) < self.snap_radius:
                        out[j] = p
        return out

    def lift(self, det: Detection, t: float, depth: np.ndarray | None = None) -> dict[str, np.ndarray]:
        if det.pose_px is None or det.pose_world is None:
            return {}
        return self.lift_world(det.pose_px, det.pose_vis, det.pose_world)


def head_direction(face: np.ndarray | None, camera: CameraModel) -> np.ndarray | None:
    """Where the face points (unit vector, base frame) from the face mesh (468, 3).

    The mesh is nearly orthographic around the face: its normal (eye line x forehead-chin
    line) is turned by the viewing ray's angle, then by the camera's rotation."""
    if face is None:
        return None
    across = face[FACE_EYE_L] - face[FACE_EYE_R]     # the person's right eye -> left eye
    down = face[FACE_CHIN] - face[FACE_FOREHEAD]
    n = np.cross(down, across)
    if np.linalg.norm(n) < 1e-9:
        return None
    n /= np.linalg.norm(n)
    # rotate the camera's -z (a face looking straight back) onto the ray back to the camera
    c = face[[FACE_EYE_L, FACE_EYE_R, FACE_CHIN, FACE_FOREHEAD], :2].mean(axis=0)
    ray = np.append(camera.normalized(c[None])[0], 1.0)
    ray /= np.linalg.norm(ray)
    from scipy.spatial.transform import Rotation

    rot, _ = Rotation.align_vectors([ray], [[0.0, 0.0, 1.0]])
    d = camera.R @ rot.apply(n)
    return d / np.linalg.norm(d)
