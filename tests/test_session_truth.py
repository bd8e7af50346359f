"""Scoring the camera against where the subject really is (stargazer.session.outputs.truth)."""

import dataclasses

import numpy as np
import pytest

from stargazer.cues.cueset import Cues
from stargazer.cues.state import InstructorState
from stargazer.planner.request import CameraRequest
from stargazer.session.outputs.truth import true_subject

L, R, HEAD = np.array([1.30, 0.15, 0.10]), np.array([1.30, -0.05, 0.10]), np.array([1.75, 0.0, 0.66])
ERR = np.array([0.01, -0.02, 0.005])  # the sensors' error on every anchor


def _truth():
    return InstructorState(t=1.0, joints={"hand_tip_left": L, "hand_tip_right": R, "head": HEAD,
                                           "spine_mid": HEAD - [0, 0, 0.4]})


def _cues(**points):
    return Cues(t=1.0, points=points, values={"pointing_side": "right"})


def _req(subject, source):
    return CameraRequest(shot="s", subject=np.asarray(subject, float), subject_source=source)


def test_hands_mid_moves_by_the_fingertips_sensing_error():
    cues = _cues(fingertip_left=L + ERR, fingertip_right=R + ERR, hands_mid=(L + R) / 2 + ERR)
    p = true_subject(_req((L + R) / 2 + ERR, "point:hands_mid"), cues, _truth())
    np.testing.assert_allclose(p, (L + R) / 2)
    # one hand hidden: hands_mid is the visible tip, and so is the truth
    cues = _cues(fingertip_right=R + ERR, hands_mid=R + ERR)
    np.testing.assert_allclose(true_subject(_req(R + ERR, "point:hands_mid"), cues, _truth()), R)


def test_offsets_and_derived_points_keep_their_offset():
    off = np.array([0.0, 0.0, -0.1])
    cues = _cues(head=HEAD + ERR, eyes=HEAD + ERR + [0.08, 0, -0.04], fingertip_right=R + ERR,
                 pointing_aim=R + ERR + [-0.12, 0, 0])
    np.testing.assert_allclose(true_subject(_req(HEAD + ERR + [0.08, 0, -0.04], "point:eyes"), cues, _truth()),
                               HEAD + [0.08, 0, -0.04])
    np.testing.assert_allclose(true_subject(_req(R + ERR + [-0.12, 0, 0] + off, "point:pointing_aim"), cues,
                                            _truth()), R + [-0.12, 0, 0] + off)


def test_pointing_focus_is_scored_against_what_the_true_finger_points_at():
    from stargazer.robot.scene import Prop, Scene

    cup = Prop.on_table("cup", "cylinder", (0.08, 0.06), (1.10, -0.05), (0.2, 0.3, 0.8, 1))
    wrist = R + [0.12, 0.0, 0.03]  # the finger points down the bench, -x and down, at the cup
    truth = InstructorState(t=1.0, joints={"hand_tip_right": R, "wrist_right": wrist})
    sensed = np.array([1.25, 0.0, 0.0])  # wherever the sensed ray went
    cues = Cues(t=1.0, points={"pointing_focus": sensed}, values={"pointing_side": "right"})
    req = _req(sensed, "point:pointing_focus")
    np.testing.assert_allclose(true_subject(req, cues, truth, scene=Scene.of([cup])), cup.center)
    # no prop on the ray's way: the table point it meets (default scene: the bare table)
    s = R[2] / 0.03 * 0.12  # horizontal run down to the table top
    np.testing.assert_allclose(true_subject(req, cues, truth), R + [-s, 0.0, -R[2]], atol=1e-9)
    # the paper's point in the air is that far from what was pointed at
    assert np.linalg.norm(true_subject(req, cues, truth) - (R + [-0.12, 0, -0.03])) > 0.2


@pytest.mark.parametrize("source, expect", [("prop:mug", "same"), ("fixed", "same"), ("point:unknown", None),
                                            (None, None)])
def test_props_are_where_they_are_and_unknown_points_are_not_scored(source, expect):
    req = _req([1.2, 0.1, 0.03], source)
    p = true_subject(req, _cues(), _truth())
    assert (p is None) if expect is None else np.allclose(p, req.subject)
    assert true_subject(req, _cues(), None) is None  # no truth (a live take)


def test_targets_are_truth_only():
    s = InstructorState(t=1.0, joints={"head": HEAD}, targets={"right": np.array([1.2, 0.1, 0.03])})
    assert "targets" not in s.to_dict()  # the network schema has no such field
    back = InstructorState.from_dict(s.to_dict(targets=True))
    np.testing.assert_allclose(back.targets["right"], [1.2, 0.1, 0.03])


def test_the_truck_is_scored_against_what_the_sweeping_finger_points_at():
    """``pointing_aim`` (the truck): the truth's sweep target where it has one, with the shot's
    offset; without one, the fingertip's sensing error as before (#14)."""
    target = np.array([1.22, -0.1, 0.03])
    truth = dataclasses.replace(_truth(), targets={"right": target})
    aim = R + ERR + [-0.12, 0, 0]
    cues = _cues(fingertip_right=R + ERR, pointing_aim=aim)
    off = np.array([0.0, 0.0, -0.1])
    np.testing.assert_allclose(true_subject(_req(aim + off, "point:pointing_aim"), cues, truth), target + off)
    np.testing.assert_allclose(true_subject(_req(aim, "point:pointing_aim"), cues, _truth()), R + [-0.12, 0, 0])
    # a sweep's trace, where the truth has one, wins over what its ray meets (the object shot's)
    trace = np.array([1.18, -0.05, 0.04])
    truth = dataclasses.replace(_truth(), targets={"right": target, "trace_right": trace})
    np.testing.assert_allclose(true_subject(_req(aim, "point:pointing_aim"), cues, truth), trace)
    focus = _cues(fingertip_right=R + ERR, pointing_focus=aim)
    np.testing.assert_allclose(true_subject(_req(aim, "point:pointing_focus"), focus, truth), target)


def test_a_simulated_sweep_gives_its_trace_beside_what_its_ray_meets():
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario

    sc = Scenario.load("lego")
    sweep = next(a for a in sc.actions if a.kind == "sweep")
    sim = SimulatedInstructor(sc, seed=0)
    s = sweep.args["hand"]
    t_mid = sweep.onset + sweep.args["hold"] + 0.5 * sweep.args["sweep_time"]
    tg = sim.truth(t_mid).targets
    mid = 0.5 * (sweep.args["from"] + sweep.args["to"])
    np.testing.assert_allclose(tg[f"trace_{s}"], mid, atol=1e-9)
    # the ray goes on to what it meets (lego: its baseplate), centimetres from the trace
    assert np.linalg.norm(tg[s] - tg[f"trace_{s}"]) > 0.02
