"""The action shot's hand estimate (#14): skeleton tips fused with the gesture webcam's landmarks."""

import numpy as np
import pytest

from stargazer.cues.detect_hands import HandEstimate
from stargazer.cues.detectors import CueDetector
from stargazer.cues.filters import PointKalman
from stargazer.errors import UserError
from stargazer.sim.hand import Webcam
from stargazer.sim.instructor import SimulatedInstructor
from stargazer.sim.scenario import Scenario
from stargazer.sim.sensor import SensorModel

WORK = ("props: {a: [1.35, -0.12, 0.03], b: [1.3, 0.15, 0.03]}\ntimeline:\n"
        "  - do: work\n    region: a\n    duration: 4\n    pose: grasp\n"
        "  - do: work\n    region: b\n    duration: 4\n    pose: pinch\n")
FUSE = {"hands": {"landmarks": "fuse", "tip_accel": 3.0}}


def test_point_kalman_weighs_each_axis_by_its_noise():
    rng = np.random.default_rng(0)
    k = PointKalman(accel=0.1)
    p, axis = np.array([1.4, 0.1, 0.2]), np.array([0.0, 0.0, 1.0])
    raw, out = [], []
    for i in range(600):
        z = p + rng.normal(0, 1, 3) * np.array([0.0015, 0.0015, 0.006])
        raw.append(z - p)
        out.append(k.update(i / 30, z, sigma=0.006, axis=axis, sigma_across=0.0015) - p)
    raw, out = np.abs(raw[60:]), np.abs(out[60:])
    assert np.median(out[:, 2]) < 0.6 * np.median(raw[:, 2])   # the noisy axis is smoothed
    assert np.median(out[:, 0]) < 0.85 * np.median(raw[:, 0])
    assert np.median(out[:, 0]) < 0.5 * np.median(out[:, 2])   # and the precise axes stay precise
    # a gap longer than reset_s restarts at the measurement, at rest
    k.update(30.0, p + 1.0, sigma=0.006)
    assert np.allclose(k.position, p + 1.0) and np.allclose(k.velocity, 0.0)


def test_point_kalman_follows_a_moving_point():
    k = PointKalman(accel=3.0)
    for i in range(60):
        t = i / 30
        k.update(t, np.array([0.2 * t, 0.0, 0.0]), sigma=0.001)
    assert abs(k.position[0] - 0.2 * 59 / 30) < 0.002 and abs(k.velocity[0] - 0.2) < 0.02


def _tips(tmp_path, params):
    p = tmp_path / "s.yaml"
    p.write_text(WORK)
    sc = Scenario.load(p)
    sim = SimulatedInstructor(sc, sensor=SensorModel(frame_drop=0.0, joint_dropout=0.0, latency_s=0.0), seed=3)
    det = CueDetector(params, scene=sc.scene)
    err, fused = [], []
    for f in sim.sense(sc.duration):
        c = det.update(f)
        tip = c.point("fingertip_right")
        if tip is None or f.t < 0.5:
            continue
        err.append(np.linalg.norm(tip - sim.truth(f.t).joints["hand_tip_right"]))
        fused.append(det.estimate.fused["right"])
    return np.asarray(err), np.asarray(fused)


def test_fusing_the_landmarks_halves_the_skeleton_tip_error(tmp_path):
    raw, _ = _tips(tmp_path, None)                     # the shipped default: the skeleton alone
    fused, used = _tips(tmp_path, {"hands": {"landmarks": "fuse"}})
    filtered, _ = _tips(tmp_path, FUSE)
    assert used.mean() > 0.8              # most frames measured on a webcam ray
    assert np.median(fused) < 0.75 * np.median(raw)
    assert np.median(filtered) < 0.6 * np.median(raw)


def test_a_webcam_turned_from_what_the_parameters_say_is_not_used(tmp_path):
    off, used = _tips(tmp_path, {"hands": {"landmarks": "fuse"}, "landmark_camera": {"down": [-1.0, 0.0, 0.0]}})
    raw, _ = _tips(tmp_path, None)
    assert used.mean() < 0.05            # its rays miss the skeleton's tips: the gate drops them
    assert np.median(off) < 1.1 * np.median(raw)


def test_no_camera_or_no_landmarks_is_the_skeleton_alone():
    from stargazer.cues.state import InstructorState

    est = HandEstimate(None, accel=0.0)
    tip = np.array([1.4, 0.1, 0.1])
    est.update(InstructorState(t=0.0, joints={"hand_tip_left": tip}))
    assert np.allclose(est.tip("left"), tip) and est.tip("right") is None and not est.fused["left"]
    est = HandEstimate(Webcam.default(), accel=0.0)
    bad = np.full((21, 2), np.nan)
    est.update(InstructorState(t=0.0, joints={"hand_tip_left": tip}, landmarks={"left": bad}))
    assert np.allclose(est.tip("left"), tip) and not est.fused["left"]


def test_hand_estimate_parameters_are_checked(tmp_path):
    p = tmp_path / "d.yaml"
    p.write_text("hands:\n  landmarks: fused\nlandmark_camera:\n  position: [1, 2]\n")
    with pytest.raises(UserError) as e:
        CueDetector(params=p)
    msg = str(e.value)
    assert f"{p}:2:14: 'hands.landmarks' must be one of fuse, off (did you mean 'fuse'?)" in msg
    assert f"{p}:4:13: 'landmark_camera.position' must be a list of 3 numbers" in msg
