"""PyBullet backend: same kinematics as pinocchio, a real camera image, a posable avatar."""

import numpy as np
import pytest

from stargazer.cues.state import InstructorState
from stargazer.robot.backend import Backend, BackendError
from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.robot.scene import DEFAULT_POSE, PROPS, prop_position


@pytest.fixture(scope="module")
def sim():
    from stargazer.robot.pybullet_backend import PyBulletBackend

    b = PyBulletBackend()
    yield b
    b.close()


def random_qs(kin, n, seed=7):
    rng = np.random.default_rng(seed)
    return [rng.uniform(kin.limits.lower, kin.limits.upper) for _ in range(n)]


def test_is_a_backend(sim):
    assert isinstance(sim, Backend)
    assert sim.renderer in ("egl", "tiny")


def test_fk_agrees_with_pybullet_links(sim, kin):
    worst_p = worst_r = 0.0
    for q in random_qs(kin, 8) + [NEUTRAL_Q]:
        sim.start(q)
        np.testing.assert_allclose(sim.state().q, q, atol=1e-12)
        for link in ("panda_link3", "panda_link7", "panda_link8", "panda_hand"):
            A, B = sim.link_pose(link), kin.frame_pose(q, link)
            worst_p = max(worst_p, np.abs(A[:3, 3] - B[:3, 3]).max())
            worst_r = max(worst_r, np.abs(A[:3, :3] - B[:3, :3]).max())
        A, B = sim.camera_pose(), kin.camera_pose(q)
        worst_p = max(worst_p, np.abs(A[:3, 3] - B[:3, 3]).max())
        worst_r = max(worst_r, np.abs(A[:3, :3] - B[:3, :3]).max())
    assert worst_p < 1e-6
    assert worst_r < 1e-6


def test_command_and_state(sim):
    sim.start(NEUTRAL_Q)
    q = NEUTRAL_Q + 0.01
    dq = np.full(7, 0.1)
    sim.command(q, dq)
    s = sim.state()
    np.testing.assert_allclose(s.q, q, atol=1e-12)
    np.testing.assert_allclose(s.dq, dq, atol=1e-12)
    assert s.t == pytest.approx(0.001)


def test_command_outside_limits_is_refused(sim, kin):
    sim.start(NEUTRAL_Q)
    bad = NEUTRAL_Q.copy()
    bad[3] = kin.limits.upper[3] + 0.05
    with pytest.raises(BackendError, match="joint 4 position"):
        sim.command(bad, np.zeros(7))
    with pytest.raises(BackendError, match="velocity"):
        sim.command(NEUTRAL_Q, np.full(7, 10.0))
    np.testing.assert_allclose(sim.state().q, NEUTRAL_Q, atol=1e-12)


def _place_head(sim, point, axis=None):
    """Head at ``point``; with ``axis`` (the camera's optical axis) the body is hidden behind it."""
    point = np.asarray(point, float)
    joints = {"head": point}
    if axis is not None:
        others = [j for j in DEFAULT_POSE if j != "head"]
        joints.update({j: point + (2.0 + 0.05 * i) * axis for i, j in enumerate(others)})
    sim.set_instructor(InstructorState(0.0, joints))


#: the camera 0.63 m above the table, looking level towards the instructor
LOOK_Q = np.array([0.519, 0.256, -0.127, -1.231, -0.345, 2.056, 1.416])


def test_render_and_project_a_point(sim, kin):
    sim.start(LOOK_Q)
    T = kin.camera_pose(LOOK_Q)
    assert abs(T[2, 2]) < 0.15 and T[0, 2] > 0.9
    _place_head(sim, T[:3, 3] - 5 * T[:3, 2], -T[:3, 2])  # behind the camera: out of sight
    base = sim.render(60)
    assert base.shape == (360, 640, 3) and base.dtype == np.uint8
    assert base.std() > 10  # a scene, not a blank frame
    # a point 1 m ahead, right of and above the optical axis: checks every axis direction
    for offset, expect in (((0, 0), (320, 180)), ((0.25, -0.12), None)):
        p = T[:3, 3] + 1.0 * T[:3, 2] + offset[0] * T[:3, 0] + offset[1] * T[:3, 1]
        uv = sim.project(p, 60)
        if expect is not None:
            np.testing.assert_allclose(uv, expect, atol=1e-6)
        else:
            assert uv[0] > 320 + 100 and uv[1] < 180 - 50  # right = +x, up = -y in OpenCV axes
        _place_head(sim, p, T[:3, 2])
        img = sim.render(60)
        changed = np.abs(img.astype(int) - base.astype(int)).sum(axis=2) > 30
        assert changed.sum() > 1500  # a 0.1 m-radius head 1 m away covers ~ pi*55^2 px
        vs, us = np.nonzero(changed)
        np.testing.assert_allclose([us.mean(), vs.mean()], uv, atol=6)
    # a narrower field of view magnifies it
    img_wide = img
    img_tele = sim.render(30)
    blob = lambda im: (np.abs(im.astype(int) - base.astype(int)).sum(axis=2) > 30).sum()
    assert not np.array_equal(img_wide, img_tele)
    assert blob(img_tele) > 3 * blob(img_wide)


def test_moving_the_hand_into_view_changes_the_image(sim, kin):
    sim.start(LOOK_Q)
    sim.set_instructor(InstructorState(0.0, dict(DEFAULT_POSE)))
    before = sim.render(60)
    T = kin.camera_pose(LOOK_Q)
    wrist = T[:3, 3] + 0.5 * T[:3, 2]
    elbow = wrist + 0.25 * T[:3, 2]  # the arm along the view ray, behind the hand
    shoulder = wrist + 0.55 * T[:3, 2]
    arm = {"wrist_right": wrist, "elbow_right": elbow, "shoulder_right": shoulder}
    sim.set_instructor(InstructorState(0.5, arm))
    arm_only = sim.render(60)
    assert (np.abs(arm_only.astype(int) - before.astype(int)).sum(axis=2) > 30).mean() > 0.01
    arm.pop("elbow_right"), arm.pop("shoulder_right")
    before = arm_only
    u_wrist = sim.project(wrist, 60)[0]
    centroids = {}
    for side, sign in (("right", 1), ("left", -1)):
        tip = wrist + sign * 0.15 * T[:3, 0]  # index finger pointing right / left in the image
        # only the right arm's joints are given: everything else keeps its pose
        sim.set_instructor(InstructorState(1.0, {**arm, "hand_tip_right": tip}))
        after = sim.render(60)
        changed = np.abs(after.astype(int) - before.astype(int)).sum(axis=2) > 30
        assert changed.mean() > 0.01
        centroids[side] = np.nonzero(changed)[1].mean()
    assert centroids["right"] > u_wrist + 15
    assert centroids["left"] < u_wrist - 15
    pose = sim.instructor_pose
    np.testing.assert_allclose(pose["wrist_right"], wrist)
    np.testing.assert_allclose(pose["head"], DEFAULT_POSE["head"])
    np.testing.assert_allclose(pose["wrist_left"], DEFAULT_POSE["wrist_left"])
    # non-finite joints are ignored, not drawn
    sim.set_instructor(InstructorState(2.0, {"wrist_right": np.array([np.nan, 0, 0])}))
    np.testing.assert_allclose(sim.instructor_pose["wrist_right"], wrist)


def test_props_are_on_the_table():
    for name, prop in PROPS.items():
        c = prop_position(name)
        assert 0.8 <= c[0] <= 1.6 and -0.8 <= c[1] <= 0.8
        assert prop.center[2] - prop.half_height >= -1e-9
    with pytest.raises(KeyError, match="known: "):
        prop_position("banana")


def test_tiny_renderer_fallback(kin):
    from stargazer.robot.pybullet_backend import PyBulletBackend

    with PyBulletBackend(render_size=(320, 180), egl=False) as b:
        assert b.renderer == "tiny"
        b.start(NEUTRAL_Q)
        img = b.render(60)
        assert img.shape == (180, 320, 3) and img.std() > 10
        np.testing.assert_allclose(b.project(kin.camera_pose(NEUTRAL_Q)[:3, 3] + kin.camera_pose(NEUTRAL_Q)[:3, 2], 60),
                                   (160, 90), atol=1e-6)


def test_a_scenario_scene_is_what_is_drawn():
    import pybullet as p

    from stargazer.robot.pybullet_backend import PyBulletBackend
    from stargazer.sim.scenario import Scenario

    scene = Scenario.load("lego").scene
    with PyBulletBackend(render_size=(64, 36), egl=False, scene=scene) as b:
        assert set(b.props) == set(scene.props) == {"baseplate", "wheels", "bricks", "roof", "car"}
        for name, body in b.props.items():
            pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=b._cid)
            np.testing.assert_allclose(pos, scene.props[name].center, atol=1e-6)
            rgba = p.getVisualShapeData(body, physicsClientId=b._cid)[0][7]
            np.testing.assert_allclose(rgba, scene.props[name].rgba, atol=1e-6)
