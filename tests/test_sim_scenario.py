"""Scenario loading, located errors, expected-shot labels, sensor model rates, hand rendering."""

import numpy as np
import pytest

from stargazer.errors import UserError
from stargazer.sim.hand import POSES, Webcam, aim_hand, hand_points
from stargazer.sim.instructor import SimulatedInstructor
from stargazer.sim.scenario import SHOT_KINDS, Scenario, bundled_scenarios
from stargazer.sim.sensor import SensorModel


def test_bundled_scenarios_load_and_cover_their_duration():
    names = bundled_scenarios()
    assert {"lego", "skateboard", "clay", "hmd", "smoke"} <= set(names)
    for n in names:
        sc = Scenario.load(n)
        iv = sc.expected_intervals()
        assert iv[0][0] == 0.0 and abs(iv[-1][1] - sc.duration) < 1e-6
        assert all(abs(a[1] - b[0]) < 1e-9 for a, b in zip(iv, iv[1:]))
        assert all(k in SHOT_KINDS for _, _, k in iv)
        fr = sc.shot_fractions()
        assert fr["action"] > 0.6, n  # mostly action shots, as in the paper's videos
    assert 100 <= Scenario.load("lego").duration <= 150
    for n in ("skateboard", "clay", "hmd"):
        assert 180 <= Scenario.load(n).duration <= 300


def test_lego_uses_every_cue():
    sc = Scenario.load("lego")
    kinds = {a.kind for a in sc.actions}
    assert {"raise_hand", "work", "point", "sweep", "present_two_hands", "say", "hide_hand", "turn",
            "look_at_camera", "walk_to"} <= kinds
    intents = {a.args["intent"] for a in sc.actions_of("say")}
    assert {"tight", "high"} <= intents
    assert {k for _, _, k in sc.expected_intervals()} == set(SHOT_KINDS)


def test_expected_labels_follow_the_paper():
    sc = Scenario.load("smoke")
    point = sc.actions_of("point")[0]
    assert sc.expected_shot(point.onset + 1.0) == "object"
    assert sc.expected_shot(point.end + 1.0) == "action"
    raise_ = sc.actions_of("raise_hand")[0]
    assert sc.expected_shot(raise_.onset + 0.5) == "action"  # the 1 s hold has not passed yet
    assert sc.expected_shot(raise_.onset + 1.5) == "instructor"
    assert sc.expected_shot(raise_.end + 0.2) == "instructor"  # sticky until the instructor points
    say = sc.actions_of("say")[0]
    hide = sc.actions_of("hide_hand")[0]
    assert sc.expected_modifiers(say.end + 1.0) == ("tight", "standard")
    assert sc.expected_modifiers(hide.end + 0.5) == ("normal", "standard")


def _write(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def test_scenario_errors_are_located(tmp_path):
    p = _write(tmp_path, "timeline:\n  - do: wrok\n    duration: 2\n  - do: point\n    hand: middle\n    target: nowhere\n")
    with pytest.raises(UserError) as e:
        Scenario.load(p)
    msg = str(e.value)
    assert f"{p}:2:9: unknown action 'wrok' (did you mean 'work'?)" in msg
    assert f"{p}:5:11: 'hand' must be 'left' or 'right'" in msg
    assert f"{p}:6:13: unknown prop 'nowhere'" in msg
    p = _write(tmp_path, "timeline:\n  - do: work\n    duration: -1\n")
    with pytest.raises(UserError, match=r"s\.yaml:3:15: 'duration' must be a non-negative number"):
        Scenario.load(p)
    p = _write(tmp_path, "timeline:\n  - do: work\n    duraton: 3\n")
    with pytest.raises(UserError, match=r"s\.yaml:3:5: unknown field 'duraton'.*did you mean 'duration'"):
        Scenario.load(p)
    p = _write(tmp_path, "timeline: [\n")
    with pytest.raises(UserError, match=r"s\.yaml:\d+:\d+: YAML syntax error"):
        Scenario.load(p)
    with pytest.raises(UserError, match="unknown scenario 'lgo'.*did you mean 'lego'"):
        Scenario.load("lgo")


def test_sensor_rates_dropouts_and_latency():
    sc = Scenario.load("smoke")
    sim = SimulatedInstructor(sc, sensor=SensorModel(frame_drop=0.0, joint_dropout=0.0, latency_s=0.1), seed=1)
    frames = sim.sense(10.0)
    assert len(frames) == int((10.0 - 0.1) * 30) + 1
    dts = np.diff([f.t for f in frames])
    assert np.allclose(dts, 1 / 30)
    assert abs(frames[0].t - 0.1) < 1e-9  # arrival = capture + latency
    lossy = SimulatedInstructor(sc, sensor=SensorModel(frame_drop=0.2, joint_dropout=0.02), seed=1).sense(10.0)
    assert 0.7 * len(frames) < len(lossy) < 0.9 * len(frames)
    missing = sum(len(f.joints) < 12 for f in lossy)
    assert missing > 0.05 * len(lossy)
    # the same seed gives the same frames however the stream is polled
    a = SimulatedInstructor(sc, seed=5)
    b = SimulatedInstructor(sc, seed=5)
    fa = a.sense(3.0)
    fb = b.sense(1.0) + b.sense(2.2) + b.sense(3.0)
    assert [f.t for f in fa] == [f.t for f in fb]
    assert all(np.allclose(x.joints["head"], y.joints["head"]) for x, y in zip(fa, fb) if "head" in x.joints)


def test_hand_speeds_are_human():
    sc = Scenario.load("lego")
    sim = SimulatedInstructor(sc)
    ts = np.arange(0, sc.duration, 1 / 30)
    tips = np.array([sim.truth(t).joints["wrist_right"] for t in ts])
    v = np.linalg.norm(np.diff(tips, axis=0), axis=1) * 30
    assert np.percentile(v, 99) < 1.2  # gestures (raising a hand) are the quickest moves
    moving = v[v > 0.06]  # tremor while holding is not a movement
    assert 0.1 < np.median(moving) < 0.5


def test_rendered_hands_look_right_to_the_classifier():
    from stargazer.cues.pointing import PointingClassifier

    clf = PointingClassifier.load_default()
    cam = Webcam.default()
    conf = {}
    for name, pose in POSES.items():
        cs = []
        for side in ("left", "right"):
            for yaw in np.radians([-35, 0, 35]):
                d = np.array([-np.cos(yaw), np.sin(yaw), -0.35])
                w, f = aim_hand(pose, side, [1.3, 0.1 if side == "right" else -0.1, 0.08], d, [0, 0, -1])
                px = cam.project(hand_points(pose, side, w, f, [0, 0, -1]))
                assert px is not None
                cs.append(clf.confidence(px))
        conf[name] = cs
    assert min(conf["point"]) >= 0.85
    for name in ("open", "relaxed", "grasp", "fist", "flat", "pinch"):
        assert max(conf[name]) < 0.85, (name, conf[name])


def test_props_declare_shape_size_and_colour(tmp_path):
    p = _write(tmp_path, """props:
  cup: {at: [1.2, 0.3], shape: cylinder, size: [0.08, 0.1], colour: blue}
  ball: {at: [1.1, -0.2, 0.3], shape: sphere, size: [0.06], colour: [0.9, 0.8, 0.1]}
  spot: [1.3, 0.0, 0.02]
timeline:
  - {do: point, target: cup}
""")
    sc = Scenario.load(p)
    assert set(sc.scene.props) == {"cup", "ball"}  # 'spot' is a place, not a thing
    cup = sc.scene.props["cup"]
    assert cup.shape == "cylinder" and cup.size == (0.04, 0.05)
    np.testing.assert_allclose(cup.center, [1.2, 0.3, 0.05])  # standing on the table
    np.testing.assert_allclose(sc.props["cup"], cup.center)   # a point target aims at its centre
    np.testing.assert_allclose(sc.actions[0].args["target"], cup.center)
    assert sc.scene.props["ball"].rgba == (0.9, 0.8, 0.1, 1.0)
    np.testing.assert_allclose(sc.scene.props["ball"].center, [1.1, -0.2, 0.3])
    for n in bundled_scenarios():  # every bundled scenario draws what it points at
        s = Scenario.load(n)
        targets = {a.args["target"].tobytes() for a in s.actions_of("point")}
        assert targets <= {pr.center.tobytes() for pr in s.scene.props.values()}, n


def test_prop_errors_are_located(tmp_path):
    p = _write(tmp_path, """props:
  cup: {at: [1.2, 0.3], shape: cone, size: [0.08, 0.1]}
  box: {at: [1.2, 0.3], shape: box, size: [0.1, 0.1], colour: mauve}
  pen: {at: [1.2, 0.3], shape: box, size: [0.1, 0.01, 0.01], color: red}
  mug: {shape: cylinder, size: [0.08, 0.1]}
timeline:
  - {do: idle}
""")
    with pytest.raises(UserError) as e:
        Scenario.load(p)
    msg = str(e.value)
    assert f"{p}:2:32: unknown shape 'cone'; shapes: box, cylinder, sphere" in msg
    assert f"{p}:3:43: a box's 'size' is [x, y, z]: 3 positive numbers (m)" in msg
    assert f"{p}:4:62: unknown prop field 'color' (did you mean 'colour'?)" in msg
    assert f"{p}:5:8: prop 'mug' needs 'at'" in msg


def test_a_point_can_hide_its_wrist_from_the_skeleton(tmp_path):
    p = _write(tmp_path, "timeline:\n  - {do: point, target: [1.2, 0.2], duration: 4, occlude: 1.0}\n")
    sim = SimulatedInstructor(Scenario.load(p), sensor=SensorModel.perfect())
    (t0, t1, joints), = sim.occlusions
    assert joints == ("wrist_right",) and abs(t1 - t0 - 1.0) < 1e-9
    frames = sim.sense(4.0)
    assert all(("wrist_right" in f.joints) == (not t0 <= f.t < t1) for f in frames)
    assert all("hand_tip_right" in f.joints for f in frames)
    # what it points at: the table where the finger's ray through [1.2, 0.2, 0.03] meets it (#14)
    target = sim.truth(0.5 * (t0 + t1)).targets["right"]
    assert target[2] == pytest.approx(0.0, abs=1e-9) and np.linalg.norm(target[:2] - [1.2, 0.2]) < 0.06


def test_looking_at_the_camera_looks_at_where_the_camera_is(tmp_path):
    p = _write(tmp_path, "timeline:\n  - {do: look_at_camera, duration: 3}\n  - {do: idle, duration: 3}\n")
    sim = SimulatedInstructor(Scenario.load(p), sensor=SensorModel.perfect())
    head = lambda s: s.joints["head"]  # noqa: E731
    s = sim.truth(1.5)
    np.testing.assert_allclose(s.head_direction, (sim.scenario.camera - head(s)) / np.linalg.norm(sim.scenario.camera - head(s)))
    sim.camera_position = np.array([0.6, -0.5, 0.15])  # the session moves the robot camera
    s = sim.truth(1.5)
    d = sim.camera_position - head(s)
    np.testing.assert_allclose(s.head_direction, d / np.linalg.norm(d))


def test_what_a_hand_points_at_is_what_its_held_ray_meets(tmp_path):
    """The truth of the object shot (#14): a named prop is that prop; a point in the air above the
    bench is the bench (or the thing) the held finger's ray meets beyond it; a sweep's moves along."""
    from stargazer.workcell import WORKCELL

    p = tmp_path / "s.yaml"
    p.write_text("""
props: {cup: {at: [1.16, 0.30], shape: cylinder, size: [0.08, 0.10], colour: blue}}
timeline:
  - {do: point, hand: right, target: cup, duration: 3}
  - {do: point, hand: right, target: [1.25, -0.10, 0.06], duration: 3}
  - {do: sweep, hand: right, from: [1.24, -0.20, 0.05], to: [1.24, 0.10, 0.05], duration: 1.5}
""")
    sc = Scenario.load(p)
    sim = SimulatedInstructor(sc, seed=0)
    cup, air, sweep = sc.actions
    np.testing.assert_allclose(sim.truth(cup.onset + 0.5).targets["right"], sc.props["cup"])
    np.testing.assert_allclose(sim.truth(cup.start + 0.1).targets["right"], sc.props["cup"])  # reaching in too
    on = sim.truth(air.onset + 0.5).targets["right"]
    assert on[2] == pytest.approx(WORKCELL.table_z, abs=1e-6)  # on the table, not 6 cm above it
    tip = sim.truth(air.onset + 0.5).joints["hand_tip_right"]
    d = (np.array([1.25, -0.10, 0.06]) - tip) / np.linalg.norm(np.array([1.25, -0.10, 0.06]) - tip)
    assert np.linalg.norm(np.cross(on - tip, d)) < 0.01  # on the finger's ray through the target
    t_sweep = sweep.onset + sweep.args["hold"]
    ys = [sim.truth(t_sweep + u * 1.5).targets["right"][1] for u in (0.0, 0.5, 1.0)]
    assert ys[0] < ys[1] < ys[2] and ys[2] - ys[0] > 0.25  # it follows the sweep
