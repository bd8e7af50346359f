"""3D from 2D: synthetic skeletons projected through a known camera come back to 3D.

With depth the joints travel through a real pyrealsense2 software device (colour + Z16 depth,
aligned to colour by rs.align) and come back within 1 cm; without depth the webcam lifter holds
the bound documented in SENSING.md (WEBCAM_ERROR)."""

import numpy as np
import pytest

from stargazer.cues.state import JOINTS
from stargazer.sensing import CameraModel
from stargazer.sensing.detect import JOINT_MATRIX
from stargazer.sensing.lift import WEBCAM_ERROR, DepthLifter, TemporalMedian, WebcamLifter, head_direction
from stargazer.sensing.synthetic import depth_image, skeleton, webcam_error

CAM = CameraModel.default()


@pytest.fixture(scope="module")
def realsense():
    pytest.importorskip("pyrealsense2", reason="pyrealsense2 needs libusb-1.0-0")
    from stargazer.sensing.realsense import SoftwareRealSense

    dev = SoftwareRealSense(CAM.K, CAM.size)
    dev.push(np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), np.uint16), 0.0)  # the syncer's unmatched first
    return dev


def _push_read(dev, joints_base, background_mm=0):
    depth = depth_image(joints_base, CAM, baseline=0.015, background_mm=background_mm)
    rgb = np.full((CAM.size[1], CAM.size[0], 3), 90, np.uint8)
    dev.push(rgb, depth, dev.pushed / 30)   # camera timestamps at 30 fps
    return dev.frames.read(2000)


def test_depth_skeletons_come_back_within_1cm(realsense):
    rng = np.random.default_rng(3)
    worst = 0.0
    for k in range(4):
        P = skeleton(rng)
        truth = JOINT_MATRIX @ P
        _, depth, _ = _push_read(realsense, truth)
        assert depth.shape == (480, 640) and depth.dtype == np.float32
        lifter = DepthLifter(CAM, window=1)
        px = dict(zip(JOINTS, CAM.project(truth)))
        got = lifter.lift_pixels(px, depth, 0.1 * k)
        assert set(got) == set(JOINTS)
        worst = max(worst, max(np.linalg.norm(got[j] - truth[i]) for i, j in enumerate(JOINTS)))
    assert worst < 0.01, worst


def test_depth_holes_are_rejected_and_the_median_drops_a_spike(realsense):
    rng = np.random.default_rng(4)
    truth = JOINT_MATRIX @ skeleton(rng, hands_on_table=False)
    _, depth, _ = _push_read(realsense, truth)
    px = dict(zip(JOINTS, CAM.project(truth)))
    u, v = np.round(px["wrist_left"]).astype(int)
    depth[v - 8:v + 9, u - 8:u + 9] = 0.0            # a hole where the left wrist is
    lifter = DepthLifter(CAM)
    got = lifter.lift_pixels(px, depth, 0.0)
    assert "wrist_left" not in got and "wrist_right" in got and lifter.rejected == 1
    # temporal median of 3: one frame's spike on the head does not get through
    med = TemporalMedian(window=3)
    head = truth[0]
    outs = [med({"head": head + (np.array([0.0, 0.0, 0.5]) if i == 2 else 0)}, 0.033 * i)["head"] for i in range(4)]
    assert np.linalg.norm(outs[2] - head) < 1e-9 and np.linalg.norm(outs[3] - head) < 1e-9


def test_webcam_lifter_within_documented_bound():
    err = webcam_error(CAM, n=60, seed=0)
    assert err["p50"] <= WEBCAM_ERROR["p50"] and err["p95"] <= WEBCAM_ERROR["p95"], err
    assert err["low_hands_p50"] <= WEBCAM_ERROR["low_hands_p50"], err
    # without the set-up (prior and table plane) the same data is clearly worse: the prior is used
    bare = webcam_error(CAM, n=60, seed=0, lifter=WebcamLifter(CAM, standing_sigma=1e3, low_hand=-10))
    assert bare["p95"] > 1.3 * err["p95"] and bare["low_hands_p50"] > 2 * err["low_hands_p50"]


def test_webcam_lifter_exact_when_body_size_and_position_are_as_assumed():
    from stargazer.sensing.synthetic import observe

    rng = np.random.default_rng(7)
    P = skeleton(rng, x_offset=0.0, hands_on_table=False)  # spine base exactly at instructor_home x
    uv, vis, world = observe(P, CAM, rng)
    got = WebcamLifter(CAM).lift_world(uv, vis, world)
    truth = dict(zip(JOINTS, JOINT_MATRIX @ P))
    assert "spine_base" not in got  # the hips are behind the bench: not visible, so not reported
    assert max(np.linalg.norm(got[j] - truth[j]) for j in got) < 0.01


def test_head_direction_from_a_synthetic_face_mesh():
    # a flat face facing straight back along the optical axis -> minus the camera's z in base
    face = np.zeros((468, 3))
    centre = np.array([320.0, 240.0, 0.0])
    face[33], face[263] = centre + [-30, 0, 0], centre + [30, 0, 0]     # right eye, left eye
    face[10], face[152] = centre + [0, -50, 0], centre + [0, 50, 0]     # forehead, chin
    d = head_direction(face, CAM)
    assert np.allclose(d, -CAM.R[:, 2], atol=0.02)
    # turned towards image right (the person's left): the normal gains +x camera
    face[263, 2], face[33, 2] = 20, -20
    d2 = CAM.R.T @ head_direction(face, CAM)
    assert d2[0] > 0.3
