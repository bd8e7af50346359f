"""The high angle ("look from the top") reaches the steepest view the arm can hold (#14).

The reachable pitch comes from :func:`stargazer.planner.reach.steepest_view`; the planner must
get within a few degrees of it on a fixed subject, also from a warm start that a lego take
left stuck beyond a singular stretch (the take then held 34 deg where 41 deg was reachable).
"""

import math

import numpy as np
import pytest

from stargazer.planner.mpc import CameraPlanner, PlannerConfig
from stargazer.planner.reach import steepest_view
from stargazer.planner.request import CameraRequest, PlannerInput, Sphere, Weights

# a subject at the bench centre at hands height (the bundled scenarios' high-angle intervals
# frame hands at x 1.23-1.30 m, z 0.05-0.09 m)
SUBJECT = np.array([1.28, 0.0, 0.05])
HIGH = Weights(smooth=2.0, distance=0.0, pitch=1.0, orientation=0.0, framing=1.0)  # shots/modifiers.yaml
STANDARD = Weights(smooth=2.0, distance=0.2, pitch=0.0, orientation=0.5, framing=1.0)  # shots/action.yaml

# lego, 25.6 s into the take (old planner): the measured state and the shifted warm start,
# whose last steps lie beyond a singular stretch (manipulability 0.002 in between, 0.016 at
# step N against the 0.02 floor); from here the old planner stayed put with a cost of ~450
TRAP_Q = np.array([-0.019061, 1.268827, 0.059039, -0.62084, -0.051663, 2.363949, 0.728403])
TRAP_DQ = np.array([-0.475654, -0.284026, 0.467497, 0.238374, -0.122355, -0.875747, -0.804199])
TRAP_PLAN = np.array([
    [0.025881, 1.300208, 0.016017, -0.642439, -0.039659, 2.454877, 0.806566],
    [-0.018692, 1.268714, 0.058476, -0.62103, -0.051404, 2.36397, 0.729644],
    [-0.071235, 1.244114, 0.112244, -0.593784, -0.065337, 2.280261, 0.638038],
    [-0.128031, 1.226248, 0.170621, -0.562098, -0.077004, 2.206, 0.539659],
    [-0.187319, 1.216404, 0.229014, -0.525725, -0.082714, 2.142128, 0.439846],
    [-0.248837, 1.217658, 0.285269, -0.484316, -0.079917, 2.085796, 0.340905],
    [-0.312846, 1.232563, 0.338026, -0.442882, -0.065193, 2.030734, 0.245135],
    [-0.378753, 1.259238, 0.385484, -0.414862, -0.0387, 1.968414, 0.155618],
    [-0.444144, 1.296618, 0.425785, -0.395879, -0.004042, 1.891453, 0.071099],
    [-0.506471, 1.343969, 0.457599, -0.372939, 0.034079, 1.800027, -0.00974],
    [-0.567207, 1.389351, 0.489413, -0.35, 0.07083, 1.708602, -0.089809],
])
TRAP_SUBJECT = np.array([1.345133, -0.018671, 0.026768])
TRAP_KEEPOUTS = (Sphere(np.array([1.804, 0.004, 0.666]), 0.25), Sphere(np.array([1.778, 0.006, 0.259]), 0.3))


def request(subject, weights, pitch=None, keepouts=()):
    return CameraRequest(shot="action", subject=np.asarray(subject, float), subject_size=0.2, frame_fraction=0.5,
                         distance=0.2 / math.tan(math.radians(30)), pitch=pitch, weights=weights,
                         look_dir=np.array([1.0, 0.0]), keepouts=tuple(keepouts))


def pitch_deg(kin, q):
    return math.degrees(math.asin(-kin.camera_pose(q)[2, 2]))


def closed_loop(planner, q, dq, requests, t0=0.0):
    out = []
    for i, req in enumerate(requests):
        r = planner.update(PlannerInput(t=t0 + i * planner.config.dt, q=q, dq=dq, request=req))
        out.append(r)
        q, dq = r.q, r.dq
    return out


@pytest.fixture(scope="module")
def reachable(kin):
    view = steepest_view(SUBJECT, kin=kin, starts=1)
    assert view is not None
    return view


def test_the_reachable_high_angle_is_set_by_reach_not_by_the_manipulability_floor(kin, reachable):
    # the bench's work area is 1.3 m from the base: an upright, level, centred view tops out near 42 deg
    assert 38.0 < reachable.pitch_deg < 46.0
    assert reachable.manipulability >= PlannerConfig().min_manipulability - 1e-4
    no_floor = steepest_view(SUBJECT, kin=kin, min_manipulability=0.0, starts=1)
    assert no_floor.pitch_deg - reachable.pitch_deg < 1.0
    # nearer the robot (the planner benchmark's top view, x = 0.95 m) it is far steeper
    assert steepest_view([0.95, 0.0, 0.02], kin=kin, starts=1).pitch_deg > 55.0


def test_the_planner_holds_the_reachable_high_angle_with_the_subject_framed(kin, reachable):
    planner = CameraPlanner(kin, PlannerConfig(time_limit=10.0))
    q = np.asarray(PlannerConfig().rest_q, float)
    planner.reset(q)
    settle = closed_loop(planner, q, np.zeros(7), [request(SUBJECT, STANDARD)] * 30)
    assert pitch_deg(kin, settle[-1].q) < 20.0  # the standard action shot looks across the bench
    high = closed_loop(planner, settle[-1].q, settle[-1].dq, [request(SUBJECT, HIGH, pitch=math.pi / 2)] * 50,
                       t0=3.0)
    held = high[25:]  # after 2.5 s
    assert all(r.status == "ok" for r in high), planner.last_failure
    assert np.median([pitch_deg(kin, r.q) for r in held]) >= reachable.pitch_deg - 2.0
    assert np.median([r.framing_error for r in held]) <= 0.02
    assert min(kin.manipulability(r.q) for r in high) >= 0.98 * planner.config.min_manipulability


def test_a_warm_start_beyond_a_singular_stretch_does_not_hold_the_camera_down(kin):
    planner = CameraPlanner(kin, PlannerConfig(time_limit=10.0))
    planner.reset(TRAP_Q)
    planner._prev = TRAP_PLAN.copy()  # the shifted plan the take had at this tick
    req = request(TRAP_SUBJECT, HIGH, pitch=math.pi / 2, keepouts=TRAP_KEEPOUTS)
    out = closed_loop(planner, TRAP_Q.copy(), TRAP_DQ.copy(), [req] * 40, t0=25.6)
    assert planner.reseeds >= 1
    # the old planner: cost ~450 (the floor's slack) and 33 deg after 4 s; reachable here: ~41 deg
    assert out[-1].cost < 10.0
    assert pitch_deg(kin, out[-1].q) >= 38.0
    assert out[-1].framing_error <= 0.02
