"""Shipped shots turn synthetic cue snapshots into the paper's camera problems."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stargazer.cues.cueset import Cues
from stargazer.errors import UserError
from stargazer.planner.request import CameraRequest
from stargazer.shots import DEFAULT_DIR, Modifiers, ShotContext, ShotLibrary

TAN30 = math.tan(math.radians(30))
HEAD = np.array([1.75, 0.02, 0.66])
EYES = np.array([1.72, 0.02, 0.62])
TORSO = np.array([1.75, 0.0, 0.3])


def cues(t=1.0, points=None, values=None, **flags) -> Cues:
    pts = {
        "head": HEAD, "eyes": EYES, "torso": TORSO,
        "hands_mid": np.array([1.25, 0.05, 0.08]),
        "fingertip_left": np.array([1.3, 0.15, 0.1]), "fingertip_right": np.array([1.3, -0.05, 0.1]),
        "fingertip_mid": np.array([1.3, 0.05, 0.1]),
        "pointing_focus": np.array([1.1, -0.2, 0.04]), "pointing_tip": np.array([1.18, -0.2, 0.06]),
    }
    pts.update(points or {})
    pts = {k: v for k, v in pts.items() if v is not None}
    vals = {"hands_spread": 0.15, "torso_normal": np.array([1.0, 0.0])}
    vals.update(values or {})
    vals = {k: v for k, v in vals.items() if v is not None}
    return Cues(t=t, flags=flags, points=pts, values=vals)


@pytest.fixture(scope="module")
def lib() -> ShotLibrary:
    return ShotLibrary.load()


def req(lib, name, c=None, mods=None, t=None, started_at=0.0, memory=None) -> CameraRequest:
    c = c if c is not None else cues()
    r = lib.get(name).request(c, mods or Modifiers(), ShotContext(t=c.t if t is None else t, started_at=started_at,
                                                                 memory={} if memory is None else memory))
    assert r is not None
    return r


def test_library_lists_the_shipped_shots_and_modifiers(lib):
    assert {"instructor", "action", "object", "orbit", "truck", "over-the-shoulder"} <= set(lib.names)
    assert lib.modifier_values("framing") == ["normal", "tight"]
    assert lib.modifier_values("angle") == ["standard", "high"]
    assert lib.get("orbit").kind == "orbit" and lib.get("over-the-shoulder").kind == "action"
    assert lib.get("instructor").min_dwell == pytest.approx(2.0)
    assert lib.modifier("tight").axis == "framing"
    with pytest.raises(KeyError, match="did you mean 'action'"):
        lib.get("actoin")
    with pytest.raises(KeyError, match="did you mean 'tight'"):
        lib.modifier("tigt")
    assert DEFAULT_DIR.name == "shots" and lib.validate().lines() == []


@pytest.mark.parametrize("spread, expected_size", [(0.15, 0.30), (0.22, 0.44), (0.4, 0.50), (None, 0.30)])
def test_action_distance_follows_the_five_second_spread(lib, spread, expected_size):
    r = req(lib, "action", cues(values={"hands_spread": spread}))
    assert r.subject_size == pytest.approx(expected_size)
    # prototype: D = spread / tan(30 deg), spread = 2 x hand spread (clipped to [0.10, 0.25] m)
    assert r.desired_distance() == pytest.approx(expected_size / TAN30)
    assert r.frame_fraction == pytest.approx(0.5)
    np.testing.assert_allclose(r.subject, [1.25, 0.05, 0.08])
    assert r.weights.smooth == 2.0 and r.weights.distance == 0.2 and r.weights.orientation == 0.5
    assert r.weights.pitch == 0.0 and r.pitch is None
    np.testing.assert_allclose(r.look_dir, [1.0, 0.0])  # torso_normal
    assert r.movement == "track" and r.orbit is None and r.zoom == 1.0


def test_action_follows_the_visible_hand_when_the_midpoint_is_missing(lib):
    r = req(lib, "action", cues(points={"hands_mid": None, "fingertip_right": None}))
    np.testing.assert_allclose(r.subject, [1.3, 0.15, 0.1])


def test_instructor_puts_the_eyes_on_the_upper_third_level_and_facing(lib):
    normal = np.array([0.8, 0.6])
    r = req(lib, "instructor", cues(values={"torso_normal": normal}))
    np.testing.assert_allclose(r.subject, EYES)
    assert r.image_target == pytest.approx((0.5, 1 / 3))
    assert r.desired_distance() == pytest.approx(0.2 / TAN30)
    assert r.pitch == 0.0 and r.weights.pitch == 2.0 and r.weights.orientation == 1.0
    np.testing.assert_allclose(r.look_dir, normal)
    # without an eye estimate the head is framed
    np.testing.assert_allclose(req(lib, "instructor", cues(points={"eyes": None})).subject, HEAD)


def test_object_frames_the_pointing_focus_without_orientation(lib):
    r = req(lib, "object")
    np.testing.assert_allclose(r.subject, [1.1, -0.2, 0.04])
    assert r.desired_distance() == pytest.approx(0.12 / TAN30)
    assert r.weights.orientation == 0.0 and r.look_dir is None


def test_high_angle_switches_pitch_on_and_distance_and_orientation_off(lib):
    for name in ("action", "object", "truck"):
        base = req(lib, name, cues(values={"sweep_direction": np.array([0.0, 1.0])}))
        high = req(lib, name, cues(values={"sweep_direction": np.array([0.0, 1.0])}), Modifiers(angle="high"))
        assert high.pitch == pytest.approx(math.pi / 2)
        assert high.weights.pitch == 1.0
        assert high.weights.distance == 0.0 and high.weights.orientation == 0.0
        assert base.weights.distance == 0.2
        assert high.weights.smooth == base.weights.smooth and high.zoom == 1.0


def _fields(r: CameraRequest) -> dict:
    out = {}
    for k, v in vars(r).items():
        if k == "orbit" and v is not None:
            v = {kk: (tuple(vv) if isinstance(vv, np.ndarray) else vv) for kk, vv in vars(v).items()}
        elif k == "keepouts":
            v = [(tuple(s.center), s.radius) for s in v]
        elif isinstance(v, np.ndarray):
            v = tuple(v)
        out[k] = v
    return out


def test_instructor_and_orbit_ignore_the_high_angle(lib):
    for name in ("instructor", "orbit"):
        assert _fields(req(lib, name, mods=Modifiers(angle="high"))) == _fields(req(lib, name))


def test_tight_zooms_two_x_keeps_the_distance_and_raises_smoothness(lib):
    for name in ("action", "instructor", "object"):
        base = req(lib, name)
        tight = req(lib, name, mods=Modifiers(framing="tight"))
        assert tight.zoom == 2.0
        assert tight.desired_distance() == pytest.approx(base.desired_distance())
        assert tight.frame_fraction == pytest.approx(2 * base.frame_fraction, rel=1e-9)
        assert tight.weights.smooth == pytest.approx(6.0)  # prototype: w_s 2.0 -> 6.0
        assert tight.fov < base.fov


def test_tight_and_high_combine(lib):
    r = req(lib, "action", mods=Modifiers(framing="tight", angle="high"))
    assert (r.zoom, r.pitch, r.weights.smooth, r.weights.distance) == (2.0, pytest.approx(math.pi / 2), 6.0, 0.0)


def test_orbit_fills_the_orbit_spec_around_the_lowered_fingertip_midpoint(lib):
    r = req(lib, "orbit", t=4.0, started_at=2.5)
    np.testing.assert_allclose(r.subject, [1.3, 0.05, 0.0], atol=1e-12)
    o = r.orbit
    assert r.movement == "orbit" and o is not None
    np.testing.assert_allclose(o.center, [1.3, 0.05, 0.0], atol=1e-12)
    assert (o.radius, o.pitch, o.arc, o.duration, o.t0, o.direction) == pytest.approx(
        (0.6, math.pi / 6, math.pi / 4, 10.0, 2.5, 1))
    assert r.desired_distance() == pytest.approx(0.6) and r.pitch == pytest.approx(math.pi / 6)


@pytest.mark.parametrize("sweep", [(0.0, 1.0), (0.0, -1.0), (0.6, 0.8), (-0.8, 0.6)])
def test_truck_looks_perpendicular_to_the_sweep_and_away_from_the_robot(lib, sweep):
    sweep = np.array(sweep)
    mem: dict = {}
    r = req(lib, "truck", cues(values={"sweep_direction": sweep}), memory=mem)
    assert r.movement == "truck"
    assert abs(float(r.look_dir @ sweep)) < 1e-12
    assert np.linalg.norm(r.look_dir) == pytest.approx(1.0)
    assert float(r.look_dir @ r.subject[:2]) > 0  # looking from the robot's side
    assert r.weights.orientation == 0.5
    # the sweep stops being reported: the last trace direction is kept
    later = req(lib, "truck", cues(t=1.1, values={"sweep_direction": None}), memory=mem)
    np.testing.assert_allclose(later.look_dir, r.look_dir)


def test_truck_without_any_trace_has_the_orientation_term_off(lib):
    r = req(lib, "truck", cues(values={"sweep_direction": None}))
    assert r.look_dir is None and r.weights.orientation == 0.0


@pytest.mark.parametrize("name, missing", [
    ("action", ["hands_mid", "fingertip_left", "fingertip_right"]),
    ("instructor", ["eyes", "head"]),
    ("object", ["pointing_focus"]),
    ("truck", ["pointing_focus", "pointing_tip"]),
    ("orbit", ["fingertip_mid"]),
    ("over-the-shoulder", ["hands_mid"]),
])
def test_missing_subject_gives_none(lib, name, missing):
    c = cues(points={k: None for k in missing})
    assert lib.get(name).request(c, Modifiers(), ShotContext(t=1.0)) is None


def test_keepouts_around_head_and_torso(lib):
    r = req(lib, "action")
    spheres = {tuple(s.center): s.radius for s in r.keepouts}
    assert spheres == {tuple(HEAD): 0.25, tuple(TORSO): 0.3}
    no_head = req(lib, "action", cues(points={"head": None}))
    assert [tuple(s.center) for s in no_head.keepouts] == [tuple(TORSO)]


def test_subject_velocity_is_estimated_from_the_point_history(lib):
    v_true = np.array([0.2, -0.1, 0.0])
    mem: dict = {}
    p0 = np.array([1.2, 0.0, 0.1])
    r = None
    for k in range(30):
        t = k / 30
        r = req(lib, "action", cues(t=t, points={"hands_mid": p0 + v_true * t}), memory=mem)
    np.testing.assert_allclose(r.subject_velocity, v_true, atol=0.01)
    # the same tick again gives the same estimate
    again = req(lib, "action", cues(t=29 / 30, points={"hands_mid": p0 + v_true * 29 / 30}), memory=mem)
    np.testing.assert_allclose(again.subject_velocity, r.subject_velocity)
    # after a long gap the estimate restarts
    gap = req(lib, "action", cues(t=5.0, points={"hands_mid": p0 + 2 * v_true}), memory=mem)
    np.testing.assert_allclose(gap.subject_velocity, 0.0)
    # a jump (sensor glitch) is bounded
    jump = req(lib, "action", cues(t=5.033, points={"hands_mid": p0 + np.array([5.0, 0, 0])}), memory=mem)
    assert np.linalg.norm(jump.subject_velocity) <= 2.0 + 1e-9


def test_first_request_has_zero_velocity(lib):
    np.testing.assert_allclose(req(lib, "object").subject_velocity, 0.0)


def test_safe_request_is_wider_calmer_and_keeps_the_keepouts(lib):
    r = req(lib, "object", mods=Modifiers(framing="tight", angle="high"))
    s = lib.safe_request(r)
    assert s.desired_distance() > r.desired_distance()
    assert 0.35 <= s.desired_distance() <= 0.7
    assert s.zoom == 1.0 and s.pitch is None and s.look_dir is None and s.movement == "track"
    assert s.weights.pitch == 0.0 and s.weights.orientation == 0.0 and s.weights.distance == 0.05
    assert s.weights.smooth >= r.weights.smooth
    assert s.keepouts == r.keepouts
    np.testing.assert_allclose(s.subject, r.subject)
    orbit = lib.safe_request(req(lib, "orbit"))
    assert orbit.orbit is None and orbit.movement == "track"
    assert orbit.desired_distance() == pytest.approx(0.7)


def test_over_the_shoulder_is_pure_yaml(lib):
    r = req(lib, "over-the-shoulder")
    assert r.pitch == pytest.approx(math.radians(50)) and r.weights.pitch == 1.0
    a = math.radians(40)
    np.testing.assert_allclose(r.look_dir, [math.cos(a), math.sin(a)])
    assert r.image_target == pytest.approx((0.5, 0.55))
    assert r.frame_fraction == pytest.approx(0.4)


def test_a_new_yaml_shot_needs_no_python(tmp_path):
    (tmp_path / "mug-overview.yaml").write_text(
        "kind: custom\n"
        "subject: {prop: mug, size: 30 cm}\n"
        "framing: {distance: 45 cm, place: lower_third}\n"
        "pitch: 60 deg\n"
        "orientation: {direction: [1, 1]}\n"
        "zoom: 1.5x\n"
        "min_dwell: 1500 ms\n"
        "keepouts: {head: 20 cm}\n"
        "modifiers:\n"
        "  tight: {zoom: 3x}\n"
    )
    lib = ShotLibrary.load(DEFAULT_DIR, tmp_path)
    shot = lib.get("mug-overview")
    assert shot.kind == "custom" and shot.min_dwell == pytest.approx(1.5)
    c = cues()
    r = shot.request(c, Modifiers(), ShotContext(t=1.0))
    from stargazer.robot.scene import prop_position

    np.testing.assert_allclose(r.subject, prop_position("mug"))
    assert r.desired_distance() == pytest.approx(0.45)
    assert r.image_target == pytest.approx((0.5, 2 / 3))
    np.testing.assert_allclose(r.look_dir, [math.sqrt(0.5)] * 2)
    assert r.zoom == 1.5 and r.pitch == pytest.approx(math.pi / 3) and r.weights.pitch == 1.0
    assert r.weights.orientation == 0.5  # default once a rule is given
    assert [s.radius for s in r.keepouts] == [0.2]
    # the shot's own override of "tight" replaces the library zoom (x3 on top of 1.5x)
    assert shot.request(c, Modifiers(framing="tight"), ShotContext(t=1.0)).zoom == pytest.approx(4.5)
    # ... and keeps the rest of the library modifier
    assert shot.request(c, Modifiers(framing="tight"), ShotContext(t=1.0)).weights.smooth == pytest.approx(6.0)


def test_props_can_come_from_the_context(tmp_path):
    (tmp_path / "p.yaml").write_text("kind: object\nsubject: {prop: box}\n")
    shot = ShotLibrary.load(DEFAULT_DIR, tmp_path).get("p")
    r = shot.request(cues(), Modifiers(), ShotContext(t=0.0, props={"box": [1.0, 0.2, 0.1]}))
    np.testing.assert_allclose(r.subject, [1.0, 0.2, 0.1])
    assert shot.request(cues(), Modifiers(), ShotContext(t=0.0, props={})) is None


def test_fixed_point_subject(tmp_path):
    (tmp_path / "f.yaml").write_text("kind: custom\nsubject: [120 cm, 0, 5 cm]\nframing: {fraction: 1/3}\n")
    r = ShotLibrary.load(DEFAULT_DIR, tmp_path).get("f").request(cues(), Modifiers(), ShotContext(t=0.0))
    np.testing.assert_allclose(r.subject, [1.2, 0.0, 0.05])
    assert r.frame_fraction == pytest.approx(1 / 3)
    assert r.desired_distance() == pytest.approx(0.3 * 3 / (2 * TAN30))


def test_a_later_folder_replaces_a_shipped_shot(tmp_path):
    (tmp_path / "object.yaml").write_text("kind: object\nsubject: {point: pointing_tip, size: 0.2 m}\n")
    lib = ShotLibrary.load(DEFAULT_DIR, tmp_path)
    assert lib.get("object").subject.point == "pointing_tip"
    assert "action" in lib and tmp_path / "object.yaml" in lib.paths


def test_strict_load_raises_every_problem_and_lenient_load_keeps_valid_shots(tmp_path):
    (tmp_path / "good.yaml").write_text("kind: object\nsubject: pointing_focus\n")
    (tmp_path / "bad.yaml").write_text("kind: object\nsubject: pointing_fokus\nzoom: 2 deg\n")
    with pytest.raises(UserError) as err:
        ShotLibrary.load(tmp_path)
    assert str(err.value).splitlines() == [
        f"{tmp_path}/bad.yaml:2:10: subject: unknown cue point 'pointing_fokus' (did you mean 'pointing_focus'?)",
        f"{tmp_path}/bad.yaml:3:7: zoom: '2 deg' is an angle; expected a zoom (x)",
    ]
    lib = ShotLibrary.load(tmp_path, strict=False)
    assert lib.names == ["good"] and len(lib.validate().items) == 2


def test_unknown_modifier_in_request_is_an_error(lib):
    with pytest.raises(KeyError, match="unknown modifier 'wide'"):
        lib.get("action").request(cues(), Modifiers(framing="wide"), ShotContext(t=0.0))


def test_a_user_modifier_file_adds_a_modifier(tmp_path):
    (tmp_path / "extra.modifiers.yaml").write_text(
        "modifiers:\n  wide:\n    axis: framing\n    distance_scale: 1.5\n  low:\n    axis: angle\n    pitch: -10 deg\n")
    lib = ShotLibrary.load(DEFAULT_DIR, tmp_path)
    assert lib.modifier_values("framing") == ["normal", "tight", "wide"]
    base = req(lib, "object")
    wide = req(lib, "object", mods=Modifiers(framing="wide", angle="low"))
    assert wide.desired_distance() == pytest.approx(1.5 * base.desired_distance())
    assert wide.pitch == pytest.approx(math.radians(-10)) and wide.weights.pitch == 0.0


def test_switching_to_a_fallback_point_does_not_look_like_motion(lib):
    mem: dict = {}
    for k in range(10):
        req(lib, "action", cues(t=k * 0.1), memory=mem)
    # the midpoint disappears: the right fingertip (0.2 m away) is framed, without a velocity spike
    r = req(lib, "action", cues(t=1.0, points={"hands_mid": None, "fingertip_left": None}), memory=mem)
    np.testing.assert_allclose(r.subject, [1.3, -0.05, 0.1])
    np.testing.assert_allclose(r.subject_velocity, 0.0)


def test_hold_request_stops_the_prediction(lib):
    mem: dict = {}
    for k in range(5):
        r = req(lib, "object", cues(t=k * 0.1, points={"pointing_focus": np.array([1.1 + 0.03 * k, 0, 0.05])}), memory=mem)
    assert np.linalg.norm(r.subject_velocity) > 0.05
    held = lib.hold_request(r)
    np.testing.assert_allclose(held.subject_velocity, 0.0)
    np.testing.assert_allclose(held.subject, r.subject)
    assert held.desired_distance() == r.desired_distance()


def test_a_shot_override_can_reset_a_modifier_field(tmp_path):
    (tmp_path / "m.modifiers.yaml").write_text("modifiers:\n  wide: {axis: framing, distance_scale: 1.5, zoom: 1x}\n")
    (tmp_path / "a.yaml").write_text("kind: object\nsubject: {point: pointing_focus, size: 0.12 m}\n"
                                     "modifiers: {wide: {distance_scale: 1}}\n")
    (tmp_path / "b.yaml").write_text("kind: object\nsubject: {point: pointing_focus, size: 0.12 m}\n"
                                     "modifiers: {wide: {weights: {smooth: 5}}}\n")
    lib = ShotLibrary.load(DEFAULT_DIR, tmp_path)
    a = req(lib, "a", mods=Modifiers(framing="wide"))
    b = req(lib, "b", mods=Modifiers(framing="wide"))
    assert a.desired_distance() == pytest.approx(0.12 / TAN30)
    assert b.desired_distance() == pytest.approx(1.5 * 0.12 / TAN30) and b.weights.smooth == 5.0


def test_the_subject_prediction_comes_from_the_shot(lib, tmp_path):
    # the action shot's hands: a velocity that fades in 0.05 s (#14); other shots: constant velocity
    assert lib.get("action").request(cues()).prediction_tau == pytest.approx(0.05)
    assert lib.get("instructor").request(cues()).prediction_tau is None
    (tmp_path / "still.yaml").write_text("kind: custom\nsubject: {point: head, predict: 0 s}\n")
    (tmp_path / "steady.yaml").write_text("kind: custom\nsubject: {point: head, predict: constant}\n")
    user = ShotLibrary.load(DEFAULT_DIR, tmp_path)
    assert user.get("still").request(cues()).prediction_tau == 0.0
    assert user.get("steady").request(cues()).prediction_tau is None
