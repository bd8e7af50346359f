"""Framing quality of the camera planner in the shots that once lost the subject.

The instructor's face (beyond the arm's reach, behind keep-out spheres), a pointing target
that jumps across the table, and a view from straight above.  Each runs closed loop from
the neutral pose; the arm follows through the real Ruckig smoother where timing matters.
Framing is measured independently of the planner's own report: the subject projected
through ``kin.camera_pose`` of the configuration actually reached.
"""

import math

import numpy as np
import pytest

from stargazer.planner.framing import framing_error
from stargazer.planner.mpc import CameraPlanner, PlannerConfig
from stargazer.planner.request import CameraRequest, PlannerInput, Sphere, Weights
from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.smoother import JointSmoother
from stargazer.workcell import WORKCELL

DT = 0.1


@pytest.fixture(scope="module")
def planner(kin):
    # generous clock: these tests check the formulation, not the speed (that is the bench's job)
    return CameraPlanner(kin, PlannerConfig(horizon=10, dt=DT, jit=False, time_limit=2.0))


def closed_loop(planner, kin, request_at, seconds, smoother=False):
    """Run the planner for ``seconds``; yields per tick (t, result, q reached, framing error)."""
    q, dq = NEUTRAL_Q.copy(), np.zeros(7)
    planner.reset(q)
    sm = JointSmoother(kin.limits, q) if smoother else None
    out = []
    for k in range(int(round(seconds / DT))):
        t = k * DT
        req = request_at(t)
        res = planner.update(PlannerInput(t=t, q=q, dq=dq, request=req))
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.dq))
        if sm is None:
            q, dq = res.q, res.dq
        else:
            sm.set_target(res.q, res.dq)
            for _ in range(int(round(DT / sm.dt))):
                s = sm.update()
            q, dq = s.q, s.dq
        truth = req.subject + req.subject_velocity * DT if sm is None else req.subject
        out.append((t, res, q.copy(), framing_error(kin.camera_pose(q), req, subject=truth)))
    return out


def in_camera(kin, q, point):
    T = kin.camera_pose(q)
    return T[:3, :3].T @ (np.asarray(point, float) - T[:3, 3])


def face_request(t):
    """The instructor shot at the instructor's standing position (eyes ~1.1 m beyond the reach)."""
    home = WORKCELL.instructor_home
    y = 0.15 * math.sin(0.5 * t)
    eyes = np.array([home[0], y, WORKCELL.eye_height])
    return CameraRequest(
        shot="instructor", subject=eyes, subject_velocity=np.array([0.0, 0.075 * math.cos(0.5 * t), 0.0]),
        distance=0.2 / math.tan(math.radians(30)), image_target=(0.5, 1 / 3), pitch=0.0,
        look_dir=np.array([1.0, 0.0]), weights=Weights(smooth=2.0, pitch=2.0, orientation=1.0),
        keepouts=(Sphere(eyes, 0.3), Sphere(np.array([home[0], y, 0.25]), 0.35)))


def test_face_at_instructor_position_is_framed(planner, kin):
    res = closed_loop(planner, kin, face_request, 5.0)
    assert all(r.status == "ok" for _, r, _, _ in res), planner.last_failure
    settled = res[25:]  # after 2.5 s
    errors = [e for *_, e in settled]
    assert max(errors) < 0.05, errors
    for t, _, q, _ in settled:
        req = face_request(t)
        pc = in_camera(kin, q, req.subject)
        assert pc[2] > 0.5  # in front of the camera, not behind it
        assert pc[1] < 0  # eyes above the image centre (upper third)
        T = kin.camera_pose(q)
        assert abs(T[2, 0]) < 0.02  # level horizon
        for sphere in req.keepouts:
            assert np.linalg.norm(T[:3, 3] - sphere.center) >= sphere.radius - 0.02
    # unreachable distance: the camera went as close as it could, but stays well-conditioned
    cam = res[-1][1].camera_position
    assert np.linalg.norm(cam - face_request(res[-1][0]).subject) < 1.2
    assert min(kin.manipulability(q) for _, _, q, _ in res) >= 0.9 * planner.config.min_manipulability


def test_pointing_target_jump_is_reframed_quickly(planner, kin):
    a = np.array([1.0, 0.3, 0.02])
    b = a + np.array([0.0, -0.4, 0.0])  # the finger moves to an object 0.4 m away
    jump_at = 3.0

    def pointing(t):
        return CameraRequest(shot="object", subject=a if t < jump_at else b,
                             distance=0.12 / math.tan(math.radians(30)), weights=Weights(smooth=2.0),
                             look_dir=np.array([1.0, 0.0]))

    res = closed_loop(planner, kin, pointing, jump_at + 2.5, smoother=True)
    assert all(r.status == "ok" for _, r, _, _ in res), planner.last_failure
    before = [e for t, _, _, e in res if jump_at - 1.0 <= t < jump_at]
    assert max(before) < 0.05  # framed A before the jump
    just_after = [e for t, _, _, e in res if jump_at <= t < jump_at + 0.15]
    assert max(just_after) > 0.1  # the jump really moved the subject out of place
    after = [(t, e) for t, _, _, e in res if t >= jump_at + 1.5]
    assert after and max(e for _, e in after) < 0.05, after
    for t, _, q, _ in res:
        assert in_camera(kin, q, pointing(t).subject)[2] > 0  # never lost behind the camera


def test_straight_down_over_table_frames_level_without_nan(planner, kin):
    def top(t):
        p = np.array([0.95, 0.1 * math.sin(0.4 * t), 0.02])
        v = np.array([0.0, 0.04 * math.cos(0.4 * t), 0.0])
        return CameraRequest(shot="action", subject=p, subject_velocity=v, subject_size=0.3, pitch=math.pi / 2,
                             weights=Weights(smooth=2.0, distance=0.0, pitch=1.0, orientation=0.0))

    res = closed_loop(planner, kin, top, 4.0)
    assert all(r.status == "ok" for _, r, _, _ in res), planner.last_failure
    for t, r, q, e in res:
        assert np.isfinite(r.cost) and np.isfinite(e)
        T = kin.camera_pose(q)
        assert abs(T[2, 0]) < 0.02  # the image's horizontal axis stays parallel to the ground
        assert T[2, 3] > WORKCELL.table_z + 0.05  # above the table
    settled = res[20:]
    assert max(e for *_, e in settled) < 0.05
    # looking down steeply (as far as the framing and reach allow), not a level side view
    assert all(kin.camera_pose(q)[2, 2] < -0.7 for _, _, q, _ in settled)
