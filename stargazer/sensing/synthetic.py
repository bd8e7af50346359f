"""Synthetic instructors with known 3D truth, for measuring the lifters (tests and the bench).

:func:`skeleton` gives MediaPipe's 33 pose landmarks in the robot base frame for an
instructor standing behind the bench (arms posed at random, hands sometimes on the table);
:func:`observe` turns it into what a camera and MediaPipe would report: pixels, visibility and
hip-centred world landmarks carrying MediaPipe-like errors; :func:`depth_image` renders the
joints into a Z16 depth image as a RealSense would see them::

    rng = np.random.default_rng(0)
    P = skeleton(rng)                                     # (33, 3) base frame
    uv, vis, world = observe(P, cam, rng, scale_error=0.08)
    WebcamLifter(cam).lift_world(uv, vis, world)          # ~ JOINT_MATRIX @ P
"""

from __future__ import annotations

import numpy as np

from ..workcell import WORKCELL, Workcell
from .camera_model import CameraModel


def skeleton(rng: np.random.Generator, workcell: Workcell = WORKCELL, height: float = 1.0,
             hands_on_table: bool | None = None, x_offset: float | None = None) -> np.ndarray:
    """(33, 3) MediaPipe pose landmarks of a plausible standing instructor (base frame).

    ``height`` scales the body (1 = MediaPipe's average adult); the spine base stands at
    ``instructor_home`` shifted by ``x_offset`` (default: uniform +-0.15 m) and +-0.3 m in y.
    """
    P = np.zeros((33, 3))
    dx = rng.uniform(-0.15, 0.15) if x_offset is None else x_offset
    hip = workcell.instructor_home + np.array([dx, rng.uniform(-0.3, 0.3), 0.0])
    s = height
    lean = rng.uniform(0.0, 0.15)                 # leaning over the bench (towards -x)
    up = np.array([-lean, 0.0, 1.0])
    up /= np.linalg.norm(up)
    left = np.array([0.0, -1.0, 0.0])             # the instructor faces -x: their left is -y
    neck = hip + 0.52 * s * up
    head = neck + 0.2 * s * up
    P[23], P[24] = hip + 0.1 * s * left, hip - 0.1 * s * left
    P[11], P[12] = neck + 0.18 * s * left, neck - 0.18 * s * left
    face_fwd = np.array([-1.0, 0.0, -0.3])
    face_fwd /= np.linalg.norm(face_fwd)
    P[0] = head + 0.1 * s * face_fwd
    for i, side in ((1, 1), (4, -1)):              # eyes (inner, centre, outer)
        for k in range(3):
            P[i + k] = head + 0.08 * s * face_fwd + side * (0.02 + 0.015 * k) * s * left + 0.03 * s * up
    P[7], P[8] = head + 0.075 * s * left, head - 0.075 * s * left
    P[9], P[10] = P[0] - 0.04 * s * up + 0.02 * s * left, P[0] - 0.04 * s * up - 0.02 * s * left
    table = workcell.table_z + 0.03
    on_table = rng.random(2) < 0.5 if hands_on_table is None else np.array([hands_on_table] * 2)
    for k, (sh, el, wr, pk, ix, th) in enumerate(((11, 13, 15, 17, 19, 21), (12, 14, 16, 18, 20, 22))):
        sign = 1 if k == 0 else -1
        if on_table[k]:
            wrist = np.array([rng.uniform(workcell.table_far_x - 0.35, workcell.table_far_x - 0.1) + dx * 0.3,
                              P[sh][1] + sign * rng.uniform(-0.05, 0.15) * -1, table])
        else:
            wrist = P[sh] + s * np.array([rng.uniform(-0.45, -0.2), sign * rng.uniform(-0.1, 0.3) * -1,
                                          rng.uniform(-0.35, 0.1)])
        # elbow: between, bent outwards and down, forearm ~ upper arm ~ 0.27 m
        mid = (P[sh] + wrist) / 2
        reach = np.linalg.norm(wrist - P[sh])
        bend = np.sqrt(max(0.27 ** 2 * s * s - (reach / 2) ** 2, 0.0))
        P[el] = mid + bend * np.array([0.3, 0.0, -1.0]) / np.linalg.norm([0.3, 0.0, -1.0])
        P[wr] = wrist
        fwd = (wrist - P[el]) / max(np.linalg.norm(wrist - P[el]), 1e-6)
        P[ix] = wrist + 0.09 * s * fwd + 0.02 * s * sign * left
        P[pk] = wrist + 0.08 * s * fwd - 0.02 * s * sign * left
        P[th] = wrist + 0.05 * s * fwd + 0.04 * s * sign * left
    for knee, ankle, heel, toe, hp in ((25, 27, 29, 31, 23), (26, 28, 30, 32, 24)):
        P[knee] = P[hp] - np.array([0, 0, 0.45 * s])
        P[ankle] = P[knee] - np.array([0, 0, 0.42 * s])
        P[heel] = P[ankle] + np.array([0.05, 0, -0.05])
        P[toe] = P[ankle] + np.array([-0.15, 0, -0.06])
    return P


def observe(P: np.ndarray, cam: CameraModel, rng: np.random.Generator, scale_error: float = 0.0,
            world_noise: float = 0.0, pixel_noise: float = 0.0, workcell: Workcell = WORKCELL
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What MediaPipe would report for the base-frame landmarks ``P`` seen by ``cam``.

    Returns pixels (33, 2), visibility (33,) (landmarks below the table top are hidden by the
    bench) and world landmarks (33, 3): hip-centred, camera axes, metres, scaled by
    ``1 + scale_error`` (MediaPipe assumes an average body) with Gaussian ``world_noise``."""
    uv = cam.project(P) + rng.normal(0.0, pixel_noise, (33, 2)) if pixel_noise else cam.project(P)
    vis = np.where(P[:, 2] > workcell.table_z - 0.02, 0.99, 0.05)
    w, h = cam.size
    vis[(uv[:, 0] < 0) | (uv[:, 0] >= w) | (uv[:, 1] < 0) | (uv[:, 1] >= h)] = 0.05
    pc = cam.to_camera(P)
    hip = (pc[23] + pc[24]) / 2
    world = (pc - hip) * (1.0 + scale_error)
    if world_noise:
        world = world + rng.normal(0.0, world_noise, world.shape)
    return uv, vis, world


def depth_image(points_base: np.ndarray, cam: CameraModel, baseline: float = 0.015, radius: int = 7,
                background_mm: int = 0) -> np.ndarray:
    """A Z16 (mm) depth image, in a depth camera ``baseline`` m along the colour camera's +x
    with the same intrinsics, holding a disc of each point's depth (nearest wins)."""
    import cv2

    w, h = cam.size
    img = np.full((h, w), background_mm, np.uint16)
    pc = cam.to_camera(points_base) - np.array([baseline, 0.0, 0.0])
    order = np.argsort(-pc[:, 2])                 # far first, so nearer discs overwrite
    for i in order:
        z = pc[i, 2]
        if z <= 0.05:
            continue
        uv, _ = cv2.projectPoints(pc[i].reshape(1, 1, 3), np.zeros(3), np.zeros(3), cam.K, np.zeros(5))
        u, v = uv.reshape(2)
        cv2.circle(img, (int(round(u)), int(round(v))), radius, int(round(z * 1000)), -1)
    return img


def webcam_error(cam: CameraModel, n: int = 200, seed: int = 0, scale_sigma: float = 0.08,
                 world_noise: float = 0.02, pixel_noise: float = 1.5, lifter=None) -> dict[str, float]:
    """Per-joint 3D error (m) of the webcam lifter over ``n`` random synthetic instructors:
    body size off by N(0, ``scale_sigma``), MediaPipe world-landmark noise ``world_noise`` m,
    pixel noise ``pixel_noise`` px.  Returns p50/p95/max and the low-hand p50."""
    from .detect import JOINT_MATRIX
    from .lift import LOW_HAND_JOINTS, WebcamLifter
    from ..cues.state import JOINTS

    rng = np.random.default_rng(seed)
    lifter = lifter or WebcamLifter(cam)
    errs, low = [], []
    for _ in range(n):
        P = skeleton(rng, height=float(rng.uniform(0.9, 1.1)))
        uv, vis, world = observe(P, cam, rng, scale_error=float(rng.normal(0.0, scale_sigma)),
                                 world_noise=world_noise, pixel_noise=pixel_noise)
        truth = dict(zip(JOINTS, JOINT_MATRIX @ P))
        for j, p in lifter.lift_world(uv, vis, world).items():
            e = float(np.linalg.norm(p - truth[j]))
            errs.append(e)
            if j in LOW_HAND_JOINTS and truth[j][2] < cam.position[2] and truth[j][2] < 0.1:
                low.append(e)
    e = np.array(errs)
    return {"p50": float(np.median(e)), "p95": float(np.percentile(e, 95)), "max": float(e.max()),
            "low_hands_p50": float(np.median(low)) if low else float("nan"), "joints": int(len(e))}
