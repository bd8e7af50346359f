"""Why the action shot barely predicts (``predict: 0.05 s`` in shots/action.yaml, #14).

On a bundled take's sensed hands (the simulated skeleton: 6 mm of noise per joint and axis, 50 ms
late, 30 Hz), the shot's own velocity estimate, extrapolated the way the planner would over one
0.1 s planner period with a longer fade or at constant velocity, puts ``hands_mid`` farther from
where the true hands are by then than the
shot's short 0.05 s fade does: the camera, which acts on a frame about that much later, frames the
hands better with the short fade (in the bundled takes too: SHOTS.md, ``predict``)."""

import math

import numpy as np
import pytest

from stargazer.shots.library import ShotLibrary
from stargazer.shots.shot import estimate_velocity

AHEAD = 0.1  # s after a frame's arrival: one planner period


def lead(tau: float | None) -> float:
    """How far along its velocity the planner predicts the subject at its first step (latency 0)."""
    if tau is None:
        return AHEAD
    return 0.0 if tau <= 0 else tau * (1.0 - math.exp(-AHEAD / tau))


@pytest.fixture(scope="module")
def sensed_hands():
    """(arrival time, sensed hands_mid, true hands_mid AHEAD later) over lego's first 20 s."""
    from stargazer.cues.detectors import CueDetector
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario

    class NoSpeech:
        def classify(self, text):
            return ("none", 0.0)

    sc = Scenario.load("lego")
    sim = SimulatedInstructor(sc, seed=0)
    det = CueDetector(None, intent_classifier=NoSpeech(), scene=sc.scene)
    rows = []
    for fr in sim.sense(20.0):
        m = det.update(fr).point("hands_mid")
        if m is None:
            continue
        tr = sim.truth(fr.t + AHEAD).joints
        rows.append((fr.t, np.asarray(m, float), 0.5 * (tr["hand_tip_left"] + tr["hand_tip_right"])))
    assert len(rows) > 400
    return rows


def miss_p50(rows, tau) -> float:
    mem, out = {}, []
    for t, z, truth in rows:
        v = estimate_velocity(mem, "v", t, z)
        out.append(float(np.linalg.norm(z + v * lead(tau) - truth)))
    return float(np.median(out))


def test_the_action_shot_predicts_the_hands_no_further_than_helps(sensed_hands):
    tau = ShotLibrary.load().get("action").subject.predict
    ours = miss_p50(sensed_hands, tau)
    for other in (0.15, 0.3, None):  # the 0.15 s fade it used before #14, a slower one, constant velocity
        assert ours < miss_p50(sensed_hands, other), (tau, other)
