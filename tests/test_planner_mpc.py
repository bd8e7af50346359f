"""Behaviour of the receding-horizon camera planner (one NLP, re-solved every tick)."""

import math

import numpy as np
import pytest

from stargazer.planner.mpc import CameraPlanner, PlannerConfig
from stargazer.planner.request import CameraRequest, OrbitSpec, PlannerInput, Sphere, Weights
from stargazer.robot.kinematics import NEUTRAL_Q


@pytest.fixture(scope="module")
def planner(kin):
    return CameraPlanner(kin, PlannerConfig(horizon=10, dt=0.1, jit=False, time_limit=2.0))


def action(subject, velocity=(0.0, 0.0, 0.0), **kw):
    kw.setdefault("look_dir", np.array([1.0, 0.0]))
    return CameraRequest(shot="action", subject=np.asarray(subject, float),
                         subject_velocity=np.asarray(velocity, float), **kw)


def run(planner, requests, q=None, t0=0.0):
    """Closed loop with perfect tracking of the planned waypoint; yields (t, result)."""
    q = NEUTRAL_Q.copy() if q is None else q
    dq = np.zeros(7)
    out = []
    for i, req in enumerate(requests):
        t = t0 + i * planner.config.dt
        r = planner.update(PlannerInput(t=t, q=q, dq=dq, request=req))
        out.append((t, r, q))
        q, dq = r.q, r.dq
    return out


def assert_no_jump(planner, results):
    vmax = planner.limits.velocity * planner.config.velocity_fraction * planner.config.dt
    lim = planner.limits
    for _, r, q_before in results:
        assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.dq))
        assert np.all(np.abs(r.q - q_before) <= vmax + 1e-6)
        assert np.all(r.q >= lim.lower - 1e-9) and np.all(r.q <= lim.upper + 1e-9)
        assert np.all(np.abs(r.dq) <= lim.velocity + 1e-9)


def test_tracks_moving_hands_with_level_horizon(planner, kin):
    planner.reset(NEUTRAL_Q)
    reqs = []
    for i in range(40):
        t = 0.1 * i
        reqs.append(action([1.1, 0.25 * math.sin(0.8 * t), 0.1], [0.0, 0.2 * math.cos(0.8 * t), 0.0]))
    res = run(planner, reqs)
    assert all(r.status == "ok" for _, r, _ in res)
    assert_no_jump(planner, res)
    late = [r.framing_error for _, r, _ in res[10:]]
    assert np.median(late) < 0.03
    for _, r, _ in res:
        T = kin.camera_pose(r.q)
        assert abs(T[2, 0]) < 0.02  # image x axis parallel to the ground
        # manipulability floor holds on the real (pinocchio) measure along the solutions
        assert kin.manipulability(r.q) >= 0.9 * planner.config.min_manipulability


def test_straight_down_view_is_level_and_nan_free(planner, kin):
    planner.reset(NEUTRAL_Q)
    high = Weights(smooth=1.0, distance=0.0, pitch=1.0, orientation=0.0, framing=1.0)
    req = CameraRequest(shot="object", subject=np.array([0.85, 0.0, 0.0]), pitch=math.pi / 2, weights=high,
                        distance=0.35)
    res = run(planner, [req] * 40)
    assert all(r.status == "ok" for _, r, _ in res), planner.last_failure
    assert_no_jump(planner, res)
    T = kin.camera_pose(res[-1][1].q)
    assert T[2, 2] < -0.9  # optical axis close to straight down (pitch > 64 deg)
    for _, r, _ in res:
        assert abs(kin.camera_pose(r.q)[2, 0]) < 0.02
        assert np.isfinite(r.cost)
    # exactly straight down (subject right below the camera): cost and gradient stay finite
    q = res[-1][1].q
    cam = kin.camera_pose(q)[:3, 3]
    below = CameraRequest(shot="object", subject=cam - np.array([0, 0, 0.4]), pitch=math.pi / 2, weights=high,
                          look_dir=np.array([0.0, 1.0]))
    p = planner._parameters(0.0, q, np.zeros(7), below)
    x = np.concatenate([np.tile(q, planner.config.horizon), np.zeros(planner._nslack)])
    f, grad = planner._cost_fn(x, p)
    assert np.isfinite(float(f)) and np.all(np.isfinite(np.array(grad)))
    r = planner.update(PlannerInput(t=4.0, q=q, dq=np.zeros(7), request=below))
    assert r.status == "ok" and np.all(np.isfinite(r.q))


def test_unreachable_target_gives_closest_framing(planner, kin):
    planner.reset(NEUTRAL_Q)
    far = action([2.6, 0.6, 0.4], distance=0.3)  # 2.6 m away: the arm cannot get within 0.3 m
    res = run(planner, [far] * 40)
    assert all(r.status == "ok" for _, r, _ in res)
    assert_no_jump(planner, res)
    d0 = np.linalg.norm(kin.camera_pose(NEUTRAL_Q)[:3, 3] - far.subject)
    d_end = np.linalg.norm(res[-1][1].camera_position - far.subject)
    assert d_end < d0 - 0.05  # moved towards the subject as far as it could
    assert res[-1][1].framing_error < 0.03  # and still frames it


def test_injected_failures_slow_down_without_jump(planner):
    planner.reset(NEUTRAL_Q)
    reqs = [action([1.1, 0.4 * math.sin(0.5 * 0.1 * i), 0.1], [0, 0.2 * math.cos(0.05 * i), 0]) for i in range(50)]
    q, dq = NEUTRAL_Q.copy(), np.zeros(7)
    speeds, statuses, steps = [], [], []
    vstep = planner.limits.velocity * planner.config.velocity_fraction * planner.config.dt
    for i, req in enumerate(reqs):
        if i == 20:
            planner.fail_next(6)
        r = planner.update(PlannerInput(t=0.1 * i, q=q, dq=dq, request=req))
        steps.append(np.abs(r.q - q))
        assert np.all(np.abs(r.q - q) <= vstep + 1e-9)
        statuses.append(r.status)
        speeds.append(np.linalg.norm(r.q - q))
        q, dq = r.q, r.dq
    assert statuses[20:26] == ["fallback"] * 6
    assert all(s == "ok" for s in statuses[27:])
    assert speeds[19] > 1e-3  # it was moving
    assert speeds[25] < 0.5 * speeds[19]  # and slowed down during the failures
    # the first fallback step continues the motion (no sudden stop either)
    assert speeds[20] > 0.2 * speeds[19]


def test_orbit_moves_along_arc_and_can_be_interrupted(planner, kin):
    planner.reset(NEUTRAL_Q)
    center = np.array([1.1, 0.0, 0.1])
    # settle on the subject first
    res = run(planner, [action(center, distance=0.6)] * 15)
    q = res[-1][1].q
    cam0 = res[-1][1].camera_position
    # the centre drifts (the fingertips move) while the camera orbits
    centers = [center + np.array([0.0, 0.01 * 0.1 * i, 0.0]) for i in range(40)]
    oreqs = [CameraRequest(shot="orbit", subject=c, movement="orbit", orbit=OrbitSpec(center=c, t0=1.5, direction=1))
             for c in centers]
    mid = run(planner, oreqs, q=q, t0=1.5)  # 4 s of a 10 s orbit
    center = centers[-1]
    az = lambda p: math.atan2(p[1] - center[1], p[0] - center[0])  # noqa: E731
    cam_mid = mid[-1][1].camera_position
    turned = (az(cam_mid) - az(cam0) + math.pi) % (2 * math.pi) - math.pi
    assert turned > 0.1  # moved counter-clockwise along the arc
    assert np.linalg.norm(cam_mid - center) == pytest.approx(0.6, abs=0.08)
    # interrupt mid-arc: a track request takes over at the next tick
    track = action([1.2, -0.2, 0.1], [0, 0, 0])
    after = run(planner, [track] * 25, q=mid[-1][1].q, t0=5.5)
    joined = mid + after
    assert_no_jump(planner, joined)
    assert all(r.status == "ok" for _, r, _ in joined)
    # no velocity kink at the switch: the velocity change per tick stays within what the
    # acceleration limits allow (central-difference velocities span two steps)
    dqs = np.array([r.dq for _, r, _ in joined])
    kink = np.abs(np.diff(dqs, axis=0))
    assert np.all(kink <= 2 * planner.limits.acceleration * planner.config.dt + 1e-6)
    assert after[-1][1].framing_error < 0.03


def test_keepout_sphere_and_table_respected(planner, kin):
    planner.reset(NEUTRAL_Q)
    head = np.array([1.1, 0.0, 0.45])
    keep = Sphere(center=head, radius=0.4)  # the camera starts 0.48 m away and wants 0.2 m
    req = CameraRequest(shot="instructor", subject=head, distance=0.2, pitch=0.0, image_target=(0.5, 1 / 3),
                        weights=Weights(pitch=2.0, orientation=1.0), look_dir=np.array([1.0, 0.0]), keepouts=(keep,))
    res = run(planner, [req] * 30)
    assert all(r.status == "ok" for _, r, _ in res)
    dists = [np.linalg.norm(r.camera_position - head) for _, r, _ in res]
    assert min(dists) >= keep.radius - 5e-3
    assert dists[-1] < keep.radius + 0.03  # it pressed against the sphere: the constraint was active
    low = CameraRequest(shot="object", subject=np.array([0.9, 0.0, 0.0]), distance=0.05)
    res = run(planner, [low] * 30)
    for _, r, _ in res:
        assert r.camera_position[2] >= planner.config.table_margin - 5e-3


def test_truck_turns_heading_to_look_dir(planner, kin):
    """A truck shot sets look_dir perpendicular to the finger trace; the camera heading follows."""
    planner.reset(NEUTRAL_Q)
    ang = math.radians(25)
    look = np.array([math.cos(ang), math.sin(ang)])
    req = CameraRequest(shot="truck", movement="truck", subject=np.array([1.1, 0.1, 0.1]), look_dir=look,
                        weights=Weights(orientation=2.0))
    res = run(planner, [req] * 40)
    assert all(r.status == "ok" for _, r, _ in res)
    z = kin.camera_pose(res[-1][1].q)[:3, 2]
    heading = math.atan2(z[1], z[0])
    assert abs(heading - ang) < math.radians(6)
    assert res[-1][1].framing_error < 0.03


def _errors_at_zoom(planner, zoom, ticks=4):
    planner.reset(NEUTRAL_Q)
    req = action([1.2, 0.25, 0.05], zoom=zoom)
    return [r.framing_error for _, r, _ in run(planner, [req] * ticks)]


def test_framing_counts_in_image_units_so_a_zoomed_shot_is_reframed_as_fast(planner):
    wide, tight = _errors_at_zoom(planner, 1.0), _errors_at_zoom(planner, 2.0)
    # the same subject off-centre is twice as far off in a 2x frame at the start; weighing the
    # framing angle by zoom^2 makes the planner close that gap about as fast as in the wide frame
    assert tight[0] > 1.5 * wide[0]
    assert tight[1] < 1.3 * wide[1] and tight[2] < 0.01


def test_the_subject_prediction_decays_over_the_horizon(planner):
    leads = planner.prediction_leads(0.15)
    assert np.all(np.diff(leads) > 0) and leads[-1] < 0.15          # never further than tau ahead
    assert leads[0] == pytest.approx(0.15 * (1 - math.exp(-0.1 / 0.15)))
    assert np.allclose(planner.prediction_leads(None), 0.1 * np.arange(1, 11))  # constant velocity
    assert np.all(planner.prediction_leads(0.0) == 0.0)                         # no prediction


def test_a_decaying_prediction_does_not_carry_a_velocity_blip_a_second_ahead(planner, kin):
    # the subject stands still but one noisy estimate says 0.3 m/s sideways: constant-velocity
    # prediction drags the whole plan (and the camera's next steps) after it, a 0.15 s decay less,
    # and no prediction not at all
    from stargazer.planner.framing import framing_error

    def error_after_blip(tau):
        planner.reset(NEUTRAL_Q)
        still = action([1.2, 0.0, 0.05])
        blip = action([1.2, 0.0, 0.05], [0.0, 0.3, 0.0], prediction_tau=tau)
        res = run(planner, [still] * 10 + [blip] + [still] * 5)
        assert framing_error(kin.camera_pose(res[9][1].q), still) < 0.001  # settled before the blip
        return sum(framing_error(kin.camera_pose(r.q), still) for _, r, _ in res[10:])

    const, decay, none = error_after_blip(None), error_after_blip(0.15), error_after_blip(0.0)
    assert decay < 0.65 * const and none < 0.002, (const, decay, none)
