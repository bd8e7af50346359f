"""The action shot, our planner against the paper's baseline in the same closed loop (#14).

Ratios, not times: both planners run the same subject through the real Ruckig smoother (the
planner bench's loop, :func:`stargazer.planner.bench._run_one`), framing is measured on the
smoothed 1 kHz camera pose against the true subject at 30 fps, jerk on the same stream.

* hands moving smoothly over the table (the planner bench's 0.3 m/s closed curve): the
  receding horizon predicts them, so ours frames them at least twice as well as the one-step
  baseline, with at most half its jerk;
* hands that move in short random reaches, sensed like the simulated sensor (8 mm jitter per
  fingertip and axis, 50 ms late, 30 Hz): what the bundled takes look like.  There no
  prediction helps (SHOTS.md, `predict`; issue #14), and ours is about 0.7-1.4x the
  baseline's median; the guard fails if that grows past 1.5x, or the jerk past 0.5x.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from stargazer.planner.baseline import BaselinePlanner
from stargazer.planner.bench import Scenario, _run_one, _scenarios, _summary
from stargazer.planner.mpc import CameraPlanner, PlannerConfig
from stargazer.planner.request import CameraRequest, Weights


@pytest.fixture(scope="module")
def planners(kin):
    return CameraPlanner(kin, PlannerConfig(jit=False, time_limit=2.0)), BaselinePlanner(kin)


def both(planners, kin, scen):
    ours, base = planners
    return _summary([_run_one(ours, scen, kin, 0.1, baseline=False)]), \
        _summary([_run_one(base, scen, kin, 0.1, baseline=True)])


def reaching_hands(seconds: float, seed: int = 3) -> Scenario:
    """Hands in short minimum-jerk reaches between random points, sensed 50 ms late with jitter."""
    rng = np.random.default_rng(seed)
    c = np.array([1.15, 0.0, 0.08])
    keys = [c]
    for _ in range(int(seconds / 0.8) + 2):
        keys.append(c + rng.uniform([-0.06, -0.1, -0.02], [0.06, 0.1, 0.02]))
    noise = rng.normal(0.0, 0.008 / math.sqrt(2), size=(int(seconds * 30) + 40, 3))

    def truth(t):
        i, u = int(t / 0.8), (t % 0.8) / 0.8
        s = u * u * u * (10 - 15 * u + 6 * u * u)
        return keys[i] + (keys[i + 1] - keys[i]) * s

    mem = {"t": None}

    def request(t):
        k = int(math.floor(max(t - 0.05, 0.0) * 30))  # the last frame captured 50 ms ago
        sensed = truth(k / 30) + noise[k]
        prev = truth(max(k - 1, 0) / 30) + noise[max(k - 1, 0)]
        # the shot's estimate: smoothed finite differences (the shot smooths over 0.25 s)
        v = mem.get("v", np.zeros(3))
        if mem["t"] != k:
            v = v + (1 - math.exp(-(1 / 30) / 0.25)) * ((sensed - prev) * 30 - v)
            mem.update(t=k, v=v)
        req = CameraRequest(shot="action", subject=sensed, subject_velocity=v, prediction_tau=0.15,
                            subject_size=0.2, frame_fraction=0.5, look_dir=np.array([1.0, 0.0]),
                            weights=Weights(smooth=2.0))
        return req, truth(t)

    return Scenario("reaching hands", seconds, request)


def test_moving_hands_ours_at_most_half_the_baseline(planners, kin):
    scen = next(s for s in _scenarios(quick=True) if s.name == "hands 0.3 m/s")
    ours, base = both(planners, kin, replace(scen, duration=4.0))
    assert ours["framing_p50"] <= 0.5 * base["framing_p50"], (ours["framing_p50"], base["framing_p50"])
    assert ours["rms_jerk"] <= 0.5 * base["rms_jerk"], (ours["rms_jerk"], base["rms_jerk"])


def test_sensed_reaching_hands_do_not_fall_behind_the_baseline(planners, kin):
    ours, base = both(planners, kin, reaching_hands(5.0))
    ratio = ours["framing_p50"] / base["framing_p50"]
    assert ratio <= 1.5, (ours["framing_p50"], base["framing_p50"])
    assert ours["rms_jerk"] <= 0.5 * base["rms_jerk"], (ours["rms_jerk"], base["rms_jerk"])


def test_latency_moves_the_prediction_on(planners):
    ours = planners[0]
    assert ours.config.latency == 0.0  # off by default (#14: the shot's velocity is too noisy for it)
    base = ours.prediction_leads(None)
    try:
        ours.config.latency = 0.05
        assert np.allclose(ours.prediction_leads(None), base + 0.05)
        assert np.allclose(ours.prediction_leads(0.15), 0.15 * (1 - np.exp(-(base + 0.05) / 0.15)))
        assert np.all(ours.prediction_leads(0.0) == 0.0)
    finally:
        ours.config.latency = 0.0
