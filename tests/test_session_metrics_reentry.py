"""metrics.json: re-entry latency, framing error after the shot settles, settle times (#14)."""

import numpy as np
import pytest

from stargazer.session.outputs.metrics import SETTLE_TARGET_S, compute_metrics


def _records():
    shot = lambda t, s, cue=None: {"t": t, "shot": s, "kind": s, "modifiers": {}, "cue": cue}  # noqa: E731
    # point rises at 2.0 and stays on to 8.0; the object shot drops to action for 0.3 s at 5.0
    shots = [shot(0.0, "action"), shot(2.3, "object", "point debounce 0.3s"), shot(5.0, "action"),
             shot(5.3, "object", "point debounce 0.3s"), shot(8.3, "action")]
    planner = []
    for k in range(100):
        t = k * 0.1
        err = 0.5 if 2.3 <= t < 2.8 else (0.4 if 5.3 <= t < 8.3 else 0.01)  # the second entry never settles
        planner.append({"t": t, "status": "ok", "framing_error_actual": err, "framing_error_truth": err})
    cues = [{"t": k / 30, "flags": {"point": 2.0 <= k / 30 < 8.0}} for k in range(300)]
    return {"/director/shot": shots, "/planner": planner, "/cues": cues}


def test_a_reentry_is_timed_from_when_the_shot_was_left_not_from_the_old_edge():
    tr = compute_metrics(_records(), duration=10.0)["transitions"]
    first, back = tr[0], tr[2]
    assert first["to"] == back["to"] == "object"
    assert first["latency_s"] == pytest.approx(0.3, abs=1 / 30) and "reentry" not in first
    assert back["reentry"] is True
    assert back["latency_s"] == pytest.approx(0.3, abs=1e-6)  # 5.0 -> 5.3, not 3.3 s from the edge at 2.0


def test_settled_framing_error_leaves_out_the_move_in():
    m = compute_metrics(_records(), duration=10.0)
    obj = m["kinds"]["object"]
    assert obj["framing_error_p95"] == pytest.approx(0.5)      # everything, the move in included
    # after settling: the first entry from 0.5 s on (all 1 %), the second (never within 5 %) from
    # SETTLE_TARGET_S on, so its 0.4 errors still count
    assert SETTLE_TARGET_S == pytest.approx(0.8)
    assert obj["framing_error_settled_p95"] == pytest.approx(0.4)
    assert obj["framing_error_truth_settled_p95"] == pytest.approx(0.4)
    assert 0.01 < obj["framing_error_settled_p50"] < obj["framing_error_p50"] or obj["framing_error_p50"] == 0.4
    # settle times: 0.5 s, and the whole 3 s interval for the entry that never settled
    assert obj["settle_s_p50"] == pytest.approx((0.5 + 3.0) / 2)
    one = compute_metrics({**_records(), "/director/shot": _records()["/director/shot"][:2]}, duration=5.0)
    assert one["kinds"]["object"]["framing_error_settled_p95"] == pytest.approx(0.01)  # settled at 0.5 s


def test_high_angle_reports_the_camera_pitch_of_each_interval():
    from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics

    kin = default_kinematics()
    q = np.array(NEUTRAL_Q)
    z = kin.camera_pose(q)[:3, 2]
    want = np.degrees(np.arcsin(-z[2]))
    shot = lambda t, angle: {"t": t, "shot": "action", "kind": "action", "modifiers": {"angle": angle}, "cue": None}  # noqa: E731
    recs = {"/director/shot": [shot(0.0, "standard"), shot(2.0, "high"), shot(5.0, "standard")],
            "/planner": [{"t": k * 0.1, "status": "ok", "q": q.tolist(),
                          "framing_error_actual": 0.5 if 20 <= k < 30 else 0.01} for k in range(80)]}
    m = compute_metrics(recs, duration=8.0)
    (h,) = m["high_angle"]
    assert (h["t0"], h["t1"]) == (2.0, 5.0)
    assert h["pitch_deg_p50"] == pytest.approx(want) and h["pitch_deg_max"] == pytest.approx(want)
    # framed or not once the camera had a second to climb (the first second's 0.5 does not count)
    assert h["framing_error_p50"] == pytest.approx(0.01) and h["framing_error_p95"] == pytest.approx(0.01)
    assert "framing_error_truth_p50" not in h  # no truth in this take
    assert m["high_angle_otherwise_pitch_deg_p50"] == pytest.approx(want)
    assert compute_metrics({**recs, "/planner": [{**p, "q": None} for p in recs["/planner"]]},
                           duration=8.0)["high_angle"] == []  # no joint solutions kept: nothing to say
