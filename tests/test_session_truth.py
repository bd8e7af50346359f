"""Scoring the camera against where the subject really is (stargazer.session.outputs.truth)."""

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
                 pointing_focus=R + ERR + [-0.12, 0, 0])
    np.testing.assert_allclose(true_subject(_req(HEAD + ERR + [0.08, 0, -0.04], "point:eyes"), cues, _truth()),
                               HEAD + [0.08, 0, -0.04])
    np.testing.assert_allclose(true_subject(_req(R + ERR + [-0.12, 0, 0] + off, "point:pointing_focus"), cues,
                                            _truth()), R + [-0.12, 0, 0] + off)


@pytest.mark.parametrize("source, expect", [("prop:mug", "same"), ("fixed", "same"), ("point:unknown", None),
                                            (None, None)])
def test_props_are_where_they_are_and_unknown_points_are_not_scored(source, expect):
    req = _req([1.2, 0.1, 0.03], source)
    p = true_subject(req, _cues(), _truth())
    assert (p is None) if expect is None else np.allclose(p, req.subject)
    assert true_subject(req, _cues(), None) is None  # no truth (a live take)
