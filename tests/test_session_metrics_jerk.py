"""Camera jerk of a take's command stream (``camera_jerk``, printed per kind by ``bench session``)."""

import math

import numpy as np
import pytest

from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.session.bench.session import action_ratios
from stargazer.session.outputs.metrics import camera_jerk

DT = 0.001


def batches(q: np.ndarray, t0: float = DT) -> list[dict]:
    """``/robot/command`` messages of 100 samples each (as the session stamps them: the first at ``DT``)."""
    return [{"t": t0 + i * DT, "dt": DT, "q": q[i:i + 100].tolist()} for i in range(0, len(q), 100)]


def base_turn(omega: float, seconds: float) -> np.ndarray:
    """The base joint turning at a constant rate: the camera runs on a circle."""
    n = int(round(seconds / DT))
    q = np.tile(NEUTRAL_Q, (n, 1))
    q[:, 0] = NEUTRAL_Q[0] + omega * DT * np.arange(n)
    return q


def test_circle_has_the_jerk_of_uniform_circular_motion(kin):
    omega = 0.5
    q = base_turn(omega, 1.0)
    x = kin.camera_pose(NEUTRAL_Q)[:3, 3]
    r = math.hypot(x[0], x[1])  # distance from the base joint's axis (z through the origin)
    shots = [{"t": 0.0, "kind": "action", "shot": "action"}]
    j = camera_jerk(batches(q), shots, 1.0)
    assert j["rms"] == pytest.approx(r * omega**3, rel=0.02)
    assert j["kinds"]["action"] == pytest.approx(j["rms"])


def test_at_rest_is_zero_and_kinds_are_split(kin):
    q = np.vstack([np.tile(NEUTRAL_Q, (500, 1)), base_turn(1.0, 0.5) + (NEUTRAL_Q - NEUTRAL_Q)])
    q[500:, 0] += q[499, 0] - q[500, 0]  # start turning from where the rest ended
    shots = [{"t": 0.0, "kind": "instructor", "shot": "instructor"}, {"t": 0.5, "kind": "action", "shot": "action"}]
    j = camera_jerk(batches(q), shots, 1.0)
    assert j["kinds"]["instructor"] == pytest.approx(0.0, abs=2.0)  # rounding-free input: exactly at rest
    assert j["kinds"]["action"] > 0.05


def test_brake_after_the_take_and_gaps_are_left_out(kin):
    q = base_turn(0.5, 1.0)
    cmds = batches(q)
    j0 = camera_jerk(cmds, [{"t": 0.0, "kind": "action"}], 1.0)["rms"]
    # a jump after the end (the brake to rest) does not count
    tail = np.tile(q[-1] + 0.2, (100, 1))
    j1 = camera_jerk(cmds + batches(tail, 1.0 + DT), [{"t": 0.0, "kind": "action"}], 1.0)["rms"]
    assert j1 == pytest.approx(j0, rel=1e-6)
    # a stop in the stream (no samples for 50 ms) does not make a jerk spike
    gap = cmds[:5] + [dict(b, t=b["t"] + 0.05) for b in cmds[5:]]
    j2 = camera_jerk(gap, [{"t": 0.0, "kind": "action"}], 1.1)["rms"]
    assert j2 == pytest.approx(j0, rel=0.05)
    assert camera_jerk([], [], 1.0) == {"rms": None, "kinds": {}}


def test_action_ratios_compare_ours_with_the_baseline():
    ours = {"kinds": {"action": {"framing_error_truth_p50": 0.01, "framing_error_p50": 0.02}},
            "camera_jerk": {"kinds": {"action": 50.0}}}
    base = {"kinds": {"action": {"framing_error_truth_p50": 0.04, "framing_error_p50": 0.02}},
            "camera_jerk": {"kinds": {"action": 200.0}}}
    r = action_ratios(ours, base)
    assert r["truth"] == (0.01, 0.04, 0.25)
    assert r["sensed"][2] == pytest.approx(1.0)
    assert r["jerk"][2] == pytest.approx(0.25)
    assert action_ratios(ours, {"error": "exit 1"})["truth"] == (0.01, None, None)


def test_action_distance_is_the_cameras_from_the_sensed_hands(tmp_path):
    from stargazer.session.bench.session import action_distance
    from stargazer.session.outputs.log import SessionLog

    log = SessionLog(tmp_path / "session.mcap")
    log.write("/director/shot", {"t": 0.0, "shot": "instructor", "kind": "instructor"})
    log.write("/director/shot", {"t": 1.0, "shot": "action", "kind": "action"})
    for k in range(20):
        t = 0.1 * k
        log.write("/instructor", {"t": t, "joints": {"hand_tip_left": [1.2, 0.1, 0.1], "hand_tip_right": [1.2, -0.1, 0.1]}})
        # 0.5 m from the hands during the action shot, 2 m before it (not counted)
        x = 0.7 if t >= 1.0 else -0.8
        log.write("/planner", {"t": t, "camera_position": [x, 0.0, 0.1]})
    log.close()
    assert action_distance(tmp_path / "session.mcap", 2.0) == pytest.approx(0.5)
    assert action_distance(tmp_path / "missing.mcap", 2.0) is None
