"""The action shot's hands_mid weighs the hands at work (#14): a hand that leaves the other one
(raised, hidden behind the back, its held last position) stops dragging the midpoint."""

import numpy as np

from stargazer.cues.cueset import Cues
from stargazer.cues.detectors import CueDetector
from stargazer.cues.working_hands import WorkingHands
from stargazer.planner.request import CameraRequest
from stargazer.session.outputs.truth import true_subject
from stargazer.sim.instructor import SimulatedInstructor
from stargazer.sim.scenario import Scenario

class _NoIntent:
    """No speech in these takes: no model to load."""

    def classify(self, text):
        return "none"


L0, R0 = np.array([1.30, -0.12, 0.02]), np.array([1.30, 0.11, 0.02])


def test_both_hands_at_work_give_their_midpoint():
    wh = WorkingHands(apart=0.40, fade=0.15)
    for i in range(30):
        w = wh.update(0.1 * i, L0 + [0.0, 0.02 * np.sin(i), 0.0], R0)
        assert np.allclose(w, [1.0, 1.0])
    assert np.allclose(wh.mid, 0.5 * (L0 + [0.0, 0.02 * np.sin(29), 0.0] + R0))


def test_a_hand_raised_away_drops_out_without_a_jump():
    """The left hand rises slowly to 0.7 m above the bench: hands_mid ends on the right hand, and
    no frame moves it more than a fraction of the way the hand itself moved."""
    wh = WorkingHands(apart=0.40, fade=0.15, ahead_s=0.3)
    mids, t = [], 0.0
    for i in range(120):  # 4 s at 30 Hz: 1 s still, then up at 0.35 m/s for 2 s, then held
        t = i / 30.0
        up = min(max(t - 1.0, 0.0), 2.0) * 0.35
        wh.update(t, L0 + [0.0, 0.0, up], R0)
        mids.append(wh.mid.copy())
    mids = np.array(mids)
    assert np.linalg.norm(mids[-1] - R0) < 1e-9, mids[-1]
    steps = np.linalg.norm(np.diff(mids, axis=0), axis=1)
    assert steps.max() < 0.035, steps.max()  # the hand moves 0.012 m per frame; the midpoint follows smoothly
    # and it never wanders farther from the working hand than the midpoint of both did at rest
    assert np.linalg.norm(mids - R0, axis=1).max() < 0.5 * np.linalg.norm(L0 - R0) + 0.12


def test_a_hand_that_flies_off_drops_out_before_it_drags_the_midpoint():
    """Behind the back at 2 m/s (the smoke take, 12.5 s): the weight is gone while the tips are
    still within ``apart``; without looking ahead the midpoint goes 0.15 m off first."""
    def run(ahead):
        wh = WorkingHands(apart=0.40, fade=0.15, ahead_s=ahead)
        worst = 0.0
        for i in range(60):
            t = i / 30.0
            s = min(max(t - 1.0, 0.0), 0.3) * 2.0  # 0.6 m in 0.3 s
            wh.update(t, L0 + [s * 0.8, -s * 0.6, 0.0], R0)
            worst = max(worst, float(np.linalg.norm(wh.mid - R0)))
        return worst
    assert run(0.3) < 0.20, run(0.3)
    assert run(0.0) > run(0.3) + 0.05, (run(0.0), run(0.3))


def test_the_truth_weighs_the_tips_as_the_cue_does():
    """The true subject of hands_mid moves by the *working* hands' sensing error: a held tip of a
    hidden hand (sensed where it vanished, truly elsewhere) with weight 0 does not count."""
    req = CameraRequest(shot="action", subject=np.array(R0), subject_source="point:hands_mid")
    held_left = L0 + [0.5, -0.1, -0.15]
    cues = Cues(t=1.0, points={"hands_mid": R0.copy(), "fingertip_left": held_left, "fingertip_right": R0.copy()},
                values={"hands_mid_weights": np.array([0.0, 1.0])})

    class Truth:
        joints = {"hand_tip_left": held_left + [0.3, 0.0, 0.0], "hand_tip_right": R0 + [0.0, 0.004, 0.0]}
        targets = {}

    p = true_subject(req, cues, Truth())
    assert np.allclose(p, R0 + [0.0, 0.004, 0.0]), p
    # without weights both tips' errors count (the equal mean, as before)
    cues = Cues(t=1.0, points=dict(cues.points))
    assert np.allclose(true_subject(req, cues, Truth()), R0 + [0.15, 0.002, 0.0])


def test_a_hidden_hand_leaves_hands_mid_on_the_working_one(tmp_path):
    """The smoke take's reset: the left hand goes behind the back while the right keeps working.
    From the moment the left hand is half way there, hands_mid stays on the right tip."""
    p = tmp_path / "s.yaml"
    p.write_text("""
timeline:
  - do: work
    duration: 4
  - do: hide_hand
    hand: left
    duration: 2.2
  - do: work
    duration: 2
""")
    sc = Scenario.load(p)
    sim = SimulatedInstructor(sc, seed=0)
    det = CueDetector(intent_classifier=_NoIntent(), scene=sc.scene)
    a = sc.actions_of("hide_hand")[0]
    off = []
    for f in sim.sense(sc.duration):
        c = det.update(f)
        mid, right = c.point("hands_mid"), c.point("fingertip_right")
        if a.start + 0.6 * (a.onset - a.start) <= c.t <= a.end - 0.8 and mid is not None and right is not None:
            off.append(float(np.linalg.norm(mid - right)))
    assert len(off) > 20
    assert max(off) < 0.02, max(off)
