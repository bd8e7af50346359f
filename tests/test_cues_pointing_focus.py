"""What the pointing finger points at: the ray against a scene, dropouts, the paper's mode (#14)."""

import numpy as np
import pytest

from stargazer.cues.detect_pointing import PointingFocus, pointing_focus, ray_focus
from stargazer.robot.scene import EMPTY_SCENE, Prop, Scene

CUP = Prop.on_table("cup", "cylinder", (0.08, 0.06), (1.10, 0.0), (0.2, 0.3, 0.8, 1))
BALL = Prop.on_table("ball", "sphere", (0.06,), (1.00, 0.30), (0.9, 0.8, 0.1, 1))
BOX = Prop.on_table("box", "box", (0.10, 0.10, 0.10), (1.00, -0.30), (0.8, 0.2, 0.1, 1))
SCENE = Scene.of([CUP, BALL, BOX])


def _aim(tip, target, back=0.15):
    """A wrist ``back`` behind ``tip`` on the line from ``target`` through ``tip``."""
    tip, target = np.asarray(tip, float), np.asarray(target, float)
    d = (tip - target) / np.linalg.norm(tip - target)
    return tip + back * d


@pytest.mark.parametrize("prop", [CUP, BALL, BOX], ids=lambda p: p.shape)
def test_a_ray_through_a_prop_frames_its_centre_from_near_and_far(prop):
    for tip in ([1.45, prop.center[1], 0.20], [1.50, prop.center[1] + 0.2, 0.35]):  # near, and a far corner
        point, name = ray_focus(tip, _aim(tip, prop.center), SCENE)
        assert name == prop.name
        np.testing.assert_allclose(point, prop.center)


def test_a_ray_that_misses_every_prop_meets_the_table_and_one_into_the_air_falls_back():
    tip = np.array([1.45, 0.6, 0.20])
    point, name = ray_focus(tip, _aim(tip, [1.05, 0.6, 0.0]), SCENE)
    assert name is None
    np.testing.assert_allclose(point, [1.05, 0.6, 0.0], atol=1e-9)
    up = tip + np.array([0.1, 0.0, -0.1])  # wrist below and behind: the finger points up
    point, name = ray_focus(tip, up, SCENE)
    np.testing.assert_allclose(point, pointing_focus(tip, up, 0.12))
    assert name is None
    # off the bench (beyond its near edge): no table there either
    point, name = ray_focus(tip, _aim(tip, [0.5, 0.6, 0.0]), EMPTY_SCENE, max_range=3.0)
    np.testing.assert_allclose(point, pointing_focus(tip, _aim(tip, [0.5, 0.6, 0.0]), 0.12))


def test_the_paper_mode_keeps_the_point_beyond_the_fingertip():
    tip = np.array([1.45, 0.0, 0.20])
    wrist = _aim(tip, CUP.center)
    f = PointingFocus(SCENE, mode="paper")
    np.testing.assert_allclose(f.update(0.0, "right", tip, wrist), pointing_focus(tip, wrist, 0.12))
    assert f.prop is None
    with pytest.raises(ValueError, match="ray or paper"):
        PointingFocus(SCENE, mode="laser")


def test_a_lost_wrist_keeps_the_last_direction_and_a_lost_hand_holds_the_focus():
    f = PointingFocus(SCENE, smooth_s=0.0, hold_s=1.0)
    tip = np.array([1.45, 0.0, 0.20])
    wrist = _aim(tip, CUP.center)
    t = 0.0
    for _ in range(10):
        assert f.update(t, "right", tip, wrist) is not None
        t += 1 / 30
    assert f.prop == "cup"
    for _ in range(25):  # 0.83 s without the wrist (the #14 dropout): the ray from the tip goes on
        np.testing.assert_allclose(f.update(t, "right", tip, None), CUP.center)
        t += 1 / 30
    for _ in range(25):  # tip gone too: the last focus is held for hold_s
        np.testing.assert_allclose(f.update(t, "right", None, None), CUP.center)
        t += 1 / 30
    t += 1.0
    assert f.update(t, "right", None, None) is None  # held long enough
    assert f.update(t, None, tip, wrist) is None  # nobody points: nothing


def test_a_hand_pulling_back_does_not_drag_the_focus_across_the_bench():
    f = PointingFocus(SCENE, smooth_s=0.0)
    tip = np.array([1.45, 0.0, 0.20])
    wrist = _aim(tip, CUP.center)
    t = 0.0
    for _ in range(15):  # held still on the cup
        f.update(t, "right", tip, wrist)
        t += 1 / 30
    assert f.prop == "cup"
    for k in range(12):  # pulling back and up at 0.6 m/s, the finger sweeping towards the box
        tip = tip + np.array([0.02, -0.01, 0.01])
        np.testing.assert_allclose(f.update(t, "right", tip, _aim(tip, BOX.center)), CUP.center)
        t += 1 / 30
    for _ in range(15):  # still again, on the box: now that is what it points at
        f.update(t, "right", tip, _aim(tip, BOX.center))
        t += 1 / 30
    assert f.prop == "box"


def test_a_wrist_occluded_for_a_second_keeps_the_object_focus(tmp_path):
    from stargazer.cues.detectors import CueDetector
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario
    from stargazer.sim.sensor import SensorModel

    p = tmp_path / "s.yaml"
    p.write_text("""
props: {cup: {at: [1.2, 0.2], shape: cylinder, size: [0.08, 0.06], colour: blue}}
timeline:
  - {do: idle, duration: 1}
  - {do: point, hand: right, target: cup, duration: 4.5, occlude: 1.0}
""")
    sc = Scenario.load(p)
    sim = SimulatedInstructor(sc, sensor=SensorModel(joint_dropout=0.0), seed=0)
    det = CueDetector(scene=sc.scene)
    frames = sim.sense(sc.duration)
    t0, t1, _ = sim.occlusions[0]
    assert 0.9 < t1 - t0 < 1.1
    assert not any("wrist_right" in f.joints for f in frames if t0 + 0.06 <= f.t <= t1)  # arrival = capture + 50 ms
    cues = [det.update(f) for f in frames]
    during = [c for c in cues if t0 - 0.3 <= c.t <= t1 + 0.3]
    assert all(c.flag("point_right") for c in during)
    assert all(c.point("pointing_focus") is not None for c in during)
    assert all(np.linalg.norm(c.point("pointing_focus") - sc.props["cup"]) < 0.02 for c in during)


def test_facing_the_camera_is_not_watching_the_hands_in_front_of_it():
    from stargazer.cues.detect_body import Facing
    from stargazer.cues.state import InstructorState

    head = np.array([1.7, 0.0, 0.6])
    hands = np.array([1.3, 0.0, 0.1])
    cam_behind_hands = head + 1.6 * (hands - head) / np.linalg.norm(hands - head) + [0.0, 0.08, 0.0]
    look = lambda p: (p - head) / np.linalg.norm(p - head)  # noqa: E731
    # watching the hands with the camera 3 deg behind them: not facing; without the hands known, facing
    for at, known, expect in ((hands, hands, False), (hands, None, True), (cam_behind_hands, hands, True)):
        f = Facing(20.0, 28.0, 0.0, [0.55, 0.0, 0.45], hands_margin_deg=2.0)
        s = InstructorState(t=0.0, joints={"head": head}, head_direction=look(at))
        assert bool(f.update(s, cam_behind_hands, known)) is expect, (at, known)


def test_a_fingertip_inside_a_prop_points_past_it():
    board = Prop("board", "box", (0.11, 0.30, 0.01), np.array([1.36, 0.05, 0.07]), (0.7, 0.5, 0.3, 1))
    tool = Prop.on_table("tool", "box", (0.14, 0.03, 0.02), (1.16, 0.34), (0.5, 0.5, 0.5, 1))
    tip = np.array([1.30, 0.20, 0.07])  # the hand rests on (in) the board, pointing at the tool
    point, name = ray_focus(tip, _aim(tip, tool.center), Scene.of([board, tool]))
    assert name == "tool"


def test_a_fingertip_touching_a_prop_points_at_it_and_one_resting_on_a_base_points_past():
    # hmd's box: 20 cm tall; the instructor's finger ends 2 mm short of its face, aimed at its centre
    box = Prop.on_table("box", "box", (0.20, 0.16, 0.20), (1.18, 0.40), (0.8, 0.6, 0.4, 1))
    for tip in ([1.282, 0.363, 0.153], [1.276, 0.364, 0.153]):  # 2 mm out, and 4 mm in (sensor noise)
        tip = np.array(tip)
        point, name = ray_focus(tip, _aim(tip, box.center), Scene.of([box]))
        assert name == "box"
        np.testing.assert_allclose(point, box.center)
    # a finger 1 cm above a flat base's top (within the 3 cm margin), pointing level along it at a cup
    base = Prop.on_table("base", "box", (0.30, 0.30, 0.02), (1.30, 0.0), (0.2, 0.6, 0.2, 1))
    cup = Prop.on_table("cup", "cylinder", (0.05, 0.06), (0.95, 0.0), (0.2, 0.3, 0.8, 1))
    tip = np.array([1.25, 0.0, 0.03])
    point, name = ray_focus(tip, tip + np.array([0.15, 0.0, 0.0]), Scene.of([base, cup]))
    assert name == "cup"
    cup_low = Prop.on_table("cup", "cylinder", (0.05, 0.06), (0.70, 0.0), (0.2, 0.3, 0.8, 1))
    down = np.array([-np.cos(0.06), 0.0, -np.sin(0.06)])  # 3.4 deg down: it enters the base's top, shallowly
    tip = np.array([1.42, 0.0, 0.03])  # near the base's far edge: the ray enters its top 17 cm on
    point, name = ray_focus(tip, tip - 0.15 * down, Scene.of([base, cup_low]))
    assert name != "base"


def test_a_touching_fingertip_points_into_the_prop_only_once_the_hand_holds_still():
    box = Prop.on_table("box", "box", (0.20, 0.16, 0.20), (1.18, 0.40), (0.8, 0.6, 0.4, 1))
    tip = np.array([1.282, 0.363, 0.153])  # 2 mm from the box's face, aimed at its centre
    still = PointingFocus(Scene.of([box]), smooth_s=0.0)
    for k in range(10):  # a hand held against the box for 1/3 s
        p = still.update(k / 30, "right", tip, _aim(tip, box.center))
    assert still.prop == "box"
    np.testing.assert_allclose(p, box.center)
    # a hand leaving a base it worked on, fast, its finger still in the base's margin: not the base
    base = Prop.on_table("base", "box", (0.26, 0.26, 0.01), (1.32, 0.0), (0.2, 0.6, 0.2, 1))
    moving = PointingFocus(Scene.of([base]), smooth_s=0.0)
    for k in range(4):
        tip = np.array([1.29, 0.0 + 0.012 * k, 0.02])  # 0.36 m/s along the base, 1 cm above it
        moving.update(k / 30, "right", tip, tip + np.array([0.12, 0.0, 0.10]))
    assert moving.prop != "base"


def _hold_then(f, tip, wrist, t, frames=15):
    for _ in range(frames):
        f.update(t, "right", tip, wrist)
        t += 1 / 30
    return t


def test_a_finger_sweeping_along_the_bench_takes_the_focus_with_it():
    """A held point whose fingertip then moves across the finger, level, points along a trajectory
    (the paper); the focus follows the ray (a pull-back, along the finger, does not: test above)."""
    f = PointingFocus(SCENE, smooth_s=0.0)
    tip = np.array([1.45, 0.0, 0.20])
    d = CUP.center - tip
    t = _hold_then(f, tip, tip - 0.15 * d / np.linalg.norm(d), 0.0)
    assert f.prop == "cup"
    for _ in range(30):  # 0.25 m/s sideways, the finger's direction unchanged, for 1 s
        tip = tip + np.array([0.0, 0.25 / 30, 0.0])
        point = f.update(t, "right", tip, tip - 0.15 * d / np.linalg.norm(d))
        t += 1 / 30
    assert f.prop is None  # off the cup, on the table the ray meets
    s = -tip[2] / d[2] * 1.0
    np.testing.assert_allclose(point, tip + s * d, atol=0.02)


def test_a_hand_leaving_its_point_sideways_fast_is_no_sweep():
    """A sweep is slow (the bundled ones 0.22-0.25 m/s); a hand that leaves its point sideways at
    0.8 m/s, still in the pointing pose for a few frames, keeps the focus on the cup (#14: corners'
    object shot had followed three such exits, p95 14 % of width)."""
    f = PointingFocus(SCENE, smooth_s=0.0)
    tip = np.array([1.45, 0.0, 0.20])
    d = CUP.center - tip
    t = _hold_then(f, tip, tip - 0.15 * d / np.linalg.norm(d), 0.0)
    held = f.point.copy()
    for _ in range(8):
        tip = tip + np.array([0.0, 0.8 / 30, 0.0])
        point = f.update(t, "right", tip, tip - 0.15 * d / np.linalg.norm(d))
        t += 1 / 30
        assert f.prop == "cup"
        np.testing.assert_allclose(point, held)


def test_a_hand_still_reaching_in_frames_the_papers_point_and_latches_no_prop_it_crosses():
    f = PointingFocus(SCENE, smooth_s=0.0)
    tip = np.array([1.50, 0.0, 0.30])
    for k in range(8):  # reaching in at 0.6 m/s, the ray through the cup all the way
        tip = tip + np.array([-0.02, 0.0, -0.004])
        wrist = _aim(tip, CUP.center)
        point = f.update(k / 30, "right", tip, wrist)
        assert f.prop is None
        np.testing.assert_allclose(point, pointing_focus(tip, wrist, 0.12))
    _hold_then(f, tip, wrist, 8 / 30)  # it holds still: now the ray's prop
    assert f.prop == "cup"


def test_a_prop_wider_than_an_object_shot_is_framed_where_the_ray_meets_it():
    deck = Prop.on_table("deck", "box", (0.22, 0.60, 0.02), (1.30, 0.0), (0.7, 0.5, 0.3, 1))
    tip = np.array([1.50, 0.25, 0.20])
    target = np.array([1.30, 0.25, 0.02])
    point, name = ray_focus(tip, _aim(tip, target), Scene.of([deck]), margin=0.0)
    assert name == "deck" and deck.extent > 0.25
    np.testing.assert_allclose(point, target, atol=1e-6)  # its end, not its middle
    assert np.linalg.norm(point - deck.center) > 0.2


def test_the_aim_follows_a_sweep_across_and_holds_while_the_hand_withdraws():
    """The truck's subject (``aim``, the paper's point) moves with a finger sweeping across the
    bench, and stays where the sweep ended while the hand pulls back along its finger (#14)."""
    f = PointingFocus(SCENE, smooth_s=0.0)
    d = np.array([-0.8, 0.0, -0.6])  # the finger points forward and down
    tip, t, dt = np.array([1.40, 0.25, 0.15]), 0.0, 1 / 30
    aims = []
    for _ in range(45):  # across at 0.25 m/s, perpendicular to the finger
        f.update(t, "right", tip, tip - 0.15 * d)
        aims.append(f.aim.copy())
        tip, t = tip + np.array([0.0, -0.25 * dt, 0.0]), t + dt
    np.testing.assert_allclose(aims[-1], tip + np.array([0.0, 0.25 * dt, 0.0]) + 0.12 * d, atol=1e-9)
    end = aims[-1]
    side = np.array([0.0, 1.0, 0.0])
    for k in range(20):  # withdrawing at 0.5 m/s, half back along the finger and half sideways (as the
        # simulated hand does, cos -0.48), the finger turning up as the pose relaxes
        tip, t = tip + 0.5 * dt * (-0.5 * d + 0.866 * side), t + dt
        wrist = tip - 0.15 * (d + np.array([0.0, 0.0, 0.08 * k]))
        f.update(t, "right", tip, wrist)
        if k >= 3:  # 0.1 s of it tells a withdrawal
            np.testing.assert_allclose(f.aim, end, atol=0.05)
    assert np.linalg.norm(f.aim - end) < 0.05 < np.linalg.norm(tip + 0.12 * d - end)
    for _ in range(10):  # reaching forward again: the aim follows the finger once more
        tip, t = tip + 0.4 * dt * d, t + dt
        f.update(t, "right", tip, tip - 0.15 * d)
    np.testing.assert_allclose(f.aim, tip + 0.12 * d, atol=1e-9)


def test_sensor_jitter_while_holding_a_point_never_freezes_the_aim_for_the_sweep_after_it():
    """6 mm of fingertip jitter on a held point reads about 0.15 m/s over 0.1 s; a hold latched
    by it would keep the truck on the sweep's start (#14): the sweep across the finger releases
    it, and the aim follows the finger."""
    rng = np.random.default_rng(3)
    d = np.array([-0.8, 0.0, -0.6])
    tip0, dt = np.array([1.40, 0.25, 0.15]), 1 / 30
    for seed in range(5):
        f, t, tip = PointingFocus(SCENE, smooth_s=0.1), 0.0, tip0.copy()
        for _ in range(40):  # held still, jittering
            n = rng.normal(0, 0.006, (2, 3))
            f.update(t, "right", tip + n[0], tip + n[1] - 0.15 * d)
            t += dt
        for _ in range(45):  # then across at 0.25 m/s
            tip, t = tip + np.array([0.0, -0.25 * dt, 0.0]), t + dt
            n = rng.normal(0, 0.006, (2, 3))
            f.update(t, "right", tip + n[0], tip + n[1] - 0.15 * d)
        assert np.linalg.norm(f.aim - (tip + 0.12 * d)) < 0.05, seed


CHIP = Prop.on_table("chip", "box", (0.05, 0.05, 0.01), (1.00, 0.0), (0.9, 0.9, 0.9, 1))
TOP = float(CHIP.center[2] - CHIP.half_height)  # the table top


def _onto(tip, x, y):
    """A wrist behind ``tip`` whose ray meets the table top at (x, y)."""
    return _aim(tip, [x, y, TOP])


def test_fingertip_jitter_on_a_held_point_is_no_sweep():
    """Over 0.1 s a held fingertip's jitter reads up to 0.3 m/s (the bundled holds), a sweep's speed;
    over 0.2 s it reads under 0.15.  A tip shaking 2.5 cm across the finger every 0.1 s (0.25 m/s
    over 0.1 s, 0.125 over 0.2 s) must not make the focus follow its ray onto a prop it grazes at
    one end of the shake (#14, clay 185.95 s: the focus jumped onto 'eyes', 6.5 cm off)."""
    f = PointingFocus(Scene.of([CHIP]), smooth_s=0.0)
    tip, t = np.array([1.40, 0.0, 0.30]), 0.0
    t = _hold_then(f, tip, _onto(tip, 0.98, 0.075), t)
    assert f.prop is None
    d = (tip - _onto(tip, 0.98, 0.075)) / 0.15  # the finger's direction (unit), held
    assert CHIP.hit(tip + np.array([0.0, -0.025, 0.0]), d, 0.03) is not None  # the shake's end grazes the chip
    for k in range(30):
        shake = np.array([0.0, -0.025 if (k // 3) % 2 else 0.0, 0.0])  # 2.5 cm toward the chip, 3 frames on, 3 off
        f.update(t, "right", tip + shake, tip + shake - 0.15 * d)
        t += 1 / 30
        assert f.prop is None, k


def test_a_hand_settling_into_its_point_takes_what_its_ray_meets_at_once():
    """The reaching hand's aim, or the first cast of a hand still settling, is no choice to keep:
    for ``fresh_s`` after the hand first holds still, the held ray's prop is the focus at once,
    without waiting ``switch_s`` (corners: far-corner points; skateboard 207.35 s: the first cast
    met the table just in front of the raised deck, the deck waited 0.2 s more)."""
    f = PointingFocus(SCENE, smooth_s=0.0)
    tip = np.array([1.50, 0.0, 0.30])
    for k in range(8):  # reaching in at 0.6 m/s
        tip = tip + np.array([-0.02, 0.0, -0.004])
        f.update(k / 30, "right", tip, _aim(tip, CUP.center))
    assert f.prop is None
    for k in range(4):  # held still: 0.1 s of it tells so, and the cup is the focus then
        f.update((8 + k) / 30, "right", tip, _aim(tip, CUP.center))
    assert f.prop == "cup"
    assert f.switch_s > 4 / 30
    # a hold whose first cast meets the table in front of the cup, then the cup itself
    g = PointingFocus(SCENE, smooth_s=0.0)
    tip = np.array([1.45, 0.0, 0.20])
    in_front = _aim(tip, [1.20, 0.0, 0.0])
    t = _hold_then(g, tip, in_front, 0.0, frames=5)
    assert g.prop is None
    for k in range(3):  # 0.1 s, inside fresh_s, well inside switch_s of the change
        g.update(t, "right", tip, _aim(tip, CUP.center))
        t += 1 / 30
    assert g.prop == "cup"
    np.testing.assert_allclose(g.point, CUP.center)



def test_a_held_table_point_is_the_holds_average_not_each_frames_ray_hit():
    """A still fingertip whose finger direction shakes (the wrist's sensing) casts rays that meet the
    table centimetres apart from frame to frame: the held focus is their average over 0.3 s once the
    hand has settled (``fresh_s``), so the camera is not sent after each frame's hit (#14, clay
    186-187.6 s); a point moved on purpose is followed within a second."""
    f = PointingFocus(EMPTY_SCENE, smooth_s=0.0)
    tip, t = np.array([1.45, 0.60, 0.25]), 0.0
    t = _hold_then(f, tip, _onto(tip, 1.05, 0.60), t, frames=20)  # settled past fresh_s on one point
    assert f.prop is None and abs(f.point[1] - 0.60) < 1e-6
    ys = []
    for k in range(30):  # the ray's table hit alternates 3 cm either side of the point, each frame
        f.update(t, "right", tip, _onto(tip, 1.05, 0.60 + (0.03 if k % 2 else -0.03)))
        t += 1 / 30
        ys.append(f.point[1])
    assert max(abs(y - 0.60) for y in ys) < 0.01, ys  # each frame's own hit would be 0.03 off
    for _ in range(30):  # the finger now holds 5 cm along the bench: the focus goes there
        f.update(t, "right", tip, _onto(tip, 1.05, 0.65))
        t += 1 / 30
    assert abs(f.point[1] - 0.65) < 0.005, f.point
