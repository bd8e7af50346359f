"""The framing miss at equal footing (#14): metres at the subject, and over the width the shot asks.

A fraction of the frame's width favours a camera standing farther back: the same 10 mm offset is
a smaller fraction of a wider frame.  ``framing_offset`` does not."""

import math

import numpy as np
import pytest

from stargazer.planner.framing import framing_error, framing_offset
from stargazer.planner.request import CameraRequest
from stargazer.session.bench.session import action_ratios
from stargazer.session.outputs.metrics import compute_metrics


def camera_at(x: float) -> np.ndarray:
    """A camera on the x axis at ``x`` looking along +x (z forward, x right, y down)."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    T[:3, 3] = [x, 0.0, 0.0]
    return T


def request(size=0.3, fraction=0.5, image_target=(0.5, 0.5)) -> CameraRequest:
    return CameraRequest(shot="action", subject=np.array([1.0, 0.0, 0.0]), subject_size=size,
                         frame_fraction=fraction, image_target=image_target)


def test_the_same_offset_is_the_same_millimetres_at_any_distance():
    req = request()
    hands = np.array([1.0, 0.01, 0.0])  # 10 mm to the side of the optical axis
    near, far = camera_at(0.6), camera_at(0.3)  # 0.4 m and 0.7 m from the hands
    assert framing_error(far, req, subject=hands) < 0.6 * framing_error(near, req, subject=hands)
    for T in (near, far):
        off = framing_offset(T, req, subject=hands)
        assert off.metres == pytest.approx(0.01)
        # the shot asks for D = 0.3 / (2 * 0.5 * tan 30deg): its frame is 2 * 0.3 = 0.6 m wide there
        assert off.shot_width == pytest.approx(0.01 / 0.6)


def test_it_is_the_framing_error_times_the_width_at_the_subjects_depth():
    req = request(image_target=(0.4, 1 / 3))
    T = camera_at(0.45)
    for p in ([1.0, 0.03, -0.02], [1.2, -0.05, 0.04], [0.9, 0.0, 0.0]):
        p = np.asarray(p)
        depth = p[0] - 0.45
        width = 2.0 * math.tan(req.fov / 2.0) * depth
        assert framing_offset(T, req, subject=p).metres == pytest.approx(framing_error(T, req, subject=p) * width)
    # on the ray through the image target: no offset
    d = np.array([(0.4 - 0.5) * 2 * math.tan(req.fov / 2), (1 / 3 - 0.5) * 2 * math.tan(req.fov / 2) / req.aspect, 1.0])
    on_ray = T[:3, 3] + T[:3, :3] @ (d * 0.5)
    assert framing_offset(T, req, subject=on_ray).metres == pytest.approx(0.0, abs=1e-12)


def test_behind_the_camera_is_a_whole_width():
    off = framing_offset(camera_at(1.5), request(), subject=np.array([1.0, 0.0, 0.0]))
    assert off.shot_width == 1.0 and off.metres == pytest.approx(0.5)


def test_metrics_and_the_bench_carry_it_per_kind():
    shots = [{"t": 0.0, "shot": "action", "kind": "action"}]
    planner = [{"t": 0.1 * k, "framing_error_actual": 0.01, "framing_error_truth": 0.02,
                "framing_offset_truth_m": 0.004 + 0.001 * (k % 3), "framing_error_truth_shot": 0.01} for k in range(30)]
    m = compute_metrics({"/director/shot": shots, "/planner": planner}, duration=3.0)
    a = m["kinds"]["action"]
    assert a["framing_offset_truth_m_p50"] == pytest.approx(0.005)
    assert a["framing_error_truth_shot_p50"] == pytest.approx(0.01)
    base = {"kinds": {"action": {"framing_offset_truth_m_p50": 0.010, "framing_error_truth_shot_p50": 0.04}}}
    r = action_ratios(m, base)
    assert r["offset"] == pytest.approx((0.005, 0.010, 0.5))
    assert r["shot"][2] == pytest.approx(0.25)
    # a take without the truth has no such figure
    bare = compute_metrics({"/director/shot": shots, "/planner": [{"t": 0.0, "framing_error_actual": 0.01}]},
                           duration=1.0)
    assert "framing_offset_truth_m_p50" not in bare["kinds"]["action"]
