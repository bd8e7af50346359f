"""Every detector on scripted instructor motion; left/right symmetry; joint dropouts; params."""

import numpy as np
import pytest

from stargazer.cues.detectors import CueDetector
from stargazer.cues.state import InstructorState, Utterance
from stargazer.errors import UserError
from stargazer.sim.instructor import SimulatedInstructor
from stargazer.sim.scenario import Scenario
from stargazer.sim.sensor import SensorModel


class KeywordIntent:
    """Stands in for the speech model so detector tests do not depend on its training."""

    def classify(self, text):
        return "tight" if "closer" in text else ("high" if "top" in text else "none")


def run(text, tmp_path, sensor=None, seed=0, mutate=None, params=None):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    sc = Scenario.load(p)
    sim = SimulatedInstructor(sc, sensor=sensor or SensorModel(), seed=seed)
    det = CueDetector(params, intent_classifier=KeywordIntent(), scene=sc.scene)
    out = []
    for f in sim.sense(sc.duration):
        if mutate:
            f = mutate(f)
        out.append(det.update(f))
    return sc, out


def on_between(cues, flag, t0, t1):
    return [c.flag(flag) for c in cues if t0 <= c.t <= t1]


def first_on(cues, flag, after=0.0):
    return next((c.t for c in cues if c.t >= after and c.flag(flag)), None)


SIDE = {"left": "right", "right": "left"}


@pytest.mark.parametrize("hand", ["left", "right"])
def test_pointing_per_hand_and_focus(tmp_path, hand):
    y = -0.2 if hand == "left" else 0.2
    sc, cues = run(f"""
props: {{cup: {{at: [1.22, {y}], shape: cylinder, size: [0.08, 0.06], colour: blue}}}}
timeline:
  - do: work
    duration: 4
  - do: point
    hand: {hand}
    target: cup
    duration: 3.5
  - do: idle
    duration: 3
""", tmp_path)
    a = sc.actions_of("point")[0]
    during = [c for c in cues if a.onset + 0.4 <= c.t <= a.end - 0.5]
    assert all(c.flag(f"point_{hand}") for c in during)
    assert not any(c.flag(f"point_{SIDE[hand]}") for c in cues)
    assert not any(c.flag("two_hand_point") for c in cues)
    assert all(c.value("pointing_side") == hand for c in during)
    focus = np.array([c.point("pointing_focus") for c in during])
    assert np.linalg.norm(focus.mean(axis=0) - sc.props["cup"]) < 0.04
    assert all(c.value("pointing_prop") == "cup" for c in during)  # the ray meets the cup: its centre
    assert not any(c.flag("point") for c in cues if c.t < a.start or c.t > a.end + 0.6)
    latency = first_on(cues, f"point_{hand}", a.start) - a.start
    assert latency < a.args["reach"] + 0.3


@pytest.mark.parametrize("hand", ["left", "right"])
def test_raise_hand_is_hold_free_and_per_side(tmp_path, hand):
    sc, cues = run(f"timeline:\n  - do: work\n    duration: 3\n  - do: raise_hand\n    hand: {hand}\n    duration: 3.5\n"
                   "  - do: work\n    duration: 3\n", tmp_path)
    a = sc.actions[1]
    t_on = first_on(cues, f"raise_hand_{hand}")
    assert a.start < t_on < a.onset + 0.2  # fires when the hand passes the shoulder, no 1 s hold
    assert all(on_between(cues, "raise_hand", a.onset, a.end - 1.0))
    assert not any(c.flag(f"raise_hand_{SIDE[hand]}") for c in cues)
    assert not any(on_between(cues, "raise_hand", 0, a.start))
    assert not any(on_between(cues, "raise_hand", a.end + 0.5, sc.duration))


@pytest.mark.parametrize("hand", ["left", "right"])
def test_hidden_hand_reset_is_debounced(tmp_path, hand):
    sc, cues = run(f"timeline:\n  - do: work\n    duration: 4\n  - do: hide_hand\n    hand: {hand}\n"
                   "  - do: work\n    duration: 4\n", tmp_path)
    a = sc.actions[1]
    assert any(on_between(cues, "hand_hidden", a.onset, a.end))
    assert not any(on_between(cues, "hand_hidden", 0, a.start))
    assert not any(on_between(cues, "hand_hidden", a.end + 0.8, sc.duration))
    # one lost frame (a dropout) does not reset, unlike the prototype
    blink = {"n": 0}

    def drop_one(f):
        blink["n"] += 1
        if blink["n"] % 40 == 0:
            return InstructorState(t=f.t, joints={k: v for k, v in f.joints.items() if hand not in k},
                                   landmarks=f.landmarks, head_direction=f.head_direction)
        return f

    _, cues2 = run("timeline:\n  - do: work\n    duration: 8\n", tmp_path, mutate=drop_one)
    assert not any(c.flag("hand_hidden") for c in cues2)


@pytest.mark.parametrize("hand", ["left", "right"])
def test_sweep_and_its_direction(tmp_path, hand):
    sc, cues = run(f"""
timeline:
  - do: work
    duration: 2
  - do: sweep
    hand: {hand}
    from: [1.22, 0.22, 0.03]
    to: [1.22, -0.18, 0.03]
    duration: 1.8
  - do: idle
    duration: 2
""", tmp_path)
    a = sc.actions_of("sweep")[0]
    t_sweep = a.onset + a.args["hold"]
    on = [c for c in cues if c.flag("sweep")]
    assert on, "sweep never fired"
    assert all(t_sweep - 0.1 <= c.t <= a.end + 0.2 for c in on)  # ends with the pointing
    moving = [c for c in on if c.t <= t_sweep + a.args["sweep_time"]]
    assert len(moving) > 10
    d = np.mean([c.value("sweep_direction") for c in moving], axis=0)
    assert d[1] < -0.9  # towards -y, as the finger moved
    assert np.median([c.value("sweep_speed") for c in moving]) > 0.15
    assert not any(on_between(cues, "sweep", a.onset, t_sweep - 0.1))  # held point: no sweep


def test_two_hand_pointing_and_fingertip_mid(tmp_path):
    sc, cues = run("props: {box: [1.3, 0.0, 0.05]}\ntimeline:\n  - do: work\n    duration: 3\n"
                   "  - do: present_two_hands\n    target: box\n    duration: 6\n  - do: idle\n    duration: 2\n", tmp_path)
    a = sc.actions_of("present_two_hands")[0]
    during = [c for c in cues if a.onset + 0.5 <= c.t <= a.end - 0.8]
    assert all(c.flag("two_hand_point") for c in during)
    mid = np.mean([c.point("fingertip_mid") for c in during], axis=0)
    assert abs(mid[1] - 0.0) < 0.03 and abs(mid[0] - 1.3) < 0.06
    assert not any(on_between(cues, "two_hand_point", 0, a.start))


def test_a_skeleton_dropout_while_both_hands_point_keeps_fingertip_mid(tmp_path):
    """#14: the left hand's skeleton joints drop out for 1 s mid-presentation (the webcam still sees
    the point): the orbit's subject stays, so the orbit does not end and restart with a new dwell."""
    text = ("props: {box: [1.3, 0.0, 0.05]}\ntimeline:\n  - do: work\n    duration: 3\n"
            "  - do: present_two_hands\n    target: box\n    duration: 6\n  - do: idle\n    duration: 2\n")
    gap = (6.0, 7.0)

    def drop_left(f):
        if not gap[0] <= f.t < gap[1]:
            return f
        return InstructorState(t=f.t, joints={k: v for k, v in f.joints.items() if k not in ("wrist_left", "hand_tip_left")},
                               head_direction=f.head_direction, landmarks=f.landmarks)

    sc, cues = run(text, tmp_path, sensor=SensorModel(joint_dropout=0.0, frame_drop=0.0), mutate=drop_left)
    during = [c for c in cues if gap[0] <= c.t <= gap[1] + 0.1]
    assert all(c.flag("two_hand_point") for c in during)
    assert all(c.point("fingertip_mid") is not None for c in during)
    assert all(c.point("fingertip_left") is not None for c in during)
    # a hand that does not point is not held beyond hands.hold_missing_s (0.5 s)
    _, idle = run(text, tmp_path, sensor=SensorModel(joint_dropout=0.0, frame_drop=0.0),
                  mutate=lambda f: drop_left(InstructorState(t=f.t, joints=f.joints, head_direction=f.head_direction,
                                                             landmarks={k: v for k, v in f.landmarks.items() if k != "left"})))
    assert all(c.point("fingertip_left") is None for c in idle if gap[0] + 0.6 <= c.t < gap[1])


def test_torso_normal_follows_a_turn(tmp_path):
    sc, cues = run("timeline:\n  - do: turn\n    yaw: 30\n    offset: 2\n  - do: work\n    duration: 6\n", tmp_path)
    before = cues[20].value("torso_normal")
    after = cues[-1].value("torso_normal")
    assert np.allclose(before, [1, 0], atol=0.05)  # camera looks along +x to face the chest
    ang = np.degrees(np.arctan2(after[1], after[0]))
    assert 24 < ang < 36
    assert np.isclose(np.linalg.norm(after), 1.0)


def test_facing_camera_and_speech(tmp_path):
    sc, cues = run("timeline:\n  - do: say\n    text: take a closer look here\n    intent: tight\n"
                   "  - do: work\n    duration: 5\n  - do: look_at_camera\n    duration: 3\n"
                   "  - do: say\n    text: now from the top\n    intent: high\n  - do: work\n    duration: 6\n", tmp_path)
    look = sc.actions_of("look_at_camera")[0]
    assert any(on_between(cues, "facing_camera", look.start, look.end))
    assert not any(on_between(cues, "facing_camera", 0, look.start - 0.1))
    tight = [c.t for c in cues if c.flag("speech_tight")]
    high = [c.t for c in cues if c.flag("speech_high")]
    assert tight and high
    assert max(tight) - min(tight) >= 0.3 - 1e-6  # event flags last at least 0.3 s
    assert min(tight) > sc.actions_of("say")[0].end
    assert any(c.flag("speaking") for c in cues)


def test_hand_spread_window_and_clip(tmp_path):
    _, cues = run("timeline:\n  - do: work\n    radius: 0.25\n    duration: 12\n", tmp_path)
    early = [c.value("hands_spread") for c in cues if c.t < 4.9]
    assert all(v == 0.15 for v in early)
    late = [c.value("hands_spread") for c in cues if c.t > 6]
    assert all(0.10 <= v <= 0.25 for v in late) and len(set(late)) > 5
    _, small = run("timeline:\n  - do: work\n    radius: 0.02\n    duration: 8\n    speed: 0.1\n", tmp_path)
    assert np.mean([c.value("hands_spread") for c in small if c.t > 6]) < np.mean(late)


def test_missing_wrist_never_swaps_hands(tmp_path):
    def drop_left(f):
        return InstructorState(t=f.t, joints={k: v for k, v in f.joints.items() if not k.endswith("_left")},
                               head_direction=f.head_direction, landmarks={k: v for k, v in f.landmarks.items() if k != "left"})

    sc, cues = run("props: {cup: [1.22, 0.2, 0.03]}\ntimeline:\n  - do: work\n    duration: 2\n"
                   "  - do: point\n    hand: right\n    target: cup\n    duration: 3\n", tmp_path, mutate=drop_left)
    for c in cues:
        assert c.point("fingertip_left") is None or c.t < 0.6
        r = c.point("fingertip_right")
        assert r is not None and r[1] > 0.0  # the right hand stays on the right (+y)
        assert not c.flag("point_left")
        assert not c.flag("raise_hand_left")
    assert any(c.flag("point_right") for c in cues)
    assert not cues[-1].flag("hands_visible")


def test_subject_lost_and_bad_frames():
    det = CueDetector(intent_classifier=KeywordIntent())
    head = np.array([1.7, 0.0, 0.7])
    for i in range(10):
        c = det.update(InstructorState(t=i / 30, joints={"head": head}))
    assert not c.flag("subject_lost") and c.flag("head_visible")
    c = det.update(InstructorState(t=1.5, joints={}))
    assert c.flag("subject_lost")
    # NaN joints are missing joints; old or NaN timestamps are ignored
    c = det.update(InstructorState(t=1.6, joints={"head": np.array([np.nan, 0, 0]), "wrist_left": np.array([1, 2, np.inf])},
                                   landmarks={"left": np.full((21, 2), np.nan)}))
    assert c.point("head") is None
    before = det.ignored
    det.update(InstructorState(t=1.0, joints={"head": head}))
    det.update(InstructorState(t=float("nan"), joints={"head": head}))
    assert det.ignored == before + 2
    c = det.update(InstructorState(t=1.7, joints={"head": head}, utterances=(Utterance("a closer look", 1.0, 1.6),)))
    assert c.flag("speech_tight")


def test_params_override_and_located_errors(tmp_path):
    p = tmp_path / "d.yaml"
    p.write_text("pointing:\n  on_frames: 2\nsweep:\n  min_speed: 0.2\n")
    det = CueDetector(params=p)
    assert det.params.pointing.on_frames == 2 and det.params.sweep.min_speed == 0.2
    assert det.params.pointing.threshold == 0.85  # untouched defaults stay
    p.write_text("pointng:\n  on_frames: 2\npointing:\n  on_frames: 1.5\n  treshold: 0.9\n")
    with pytest.raises(UserError) as e:
        CueDetector(params=p)
    msg = str(e.value)
    assert f"{p}:1:1: unknown section 'pointng' (did you mean 'pointing'?)" in msg
    assert f"{p}:4:14: 'pointing.on_frames' must be a whole number >= 1" in msg
    assert f"{p}:5:3: unknown parameter 'pointing.treshold' (did you mean 'threshold'?)" in msg


def _sweep_run(motion, firm, gap=None, dt=1 / 30):
    """Drive a Sweep: the right hand points along -x at (1.2, 0, 0.05), holds 1 s, then moves with
    ``motion(s)`` (m, in the ground plane, s = seconds since the motion began); ``firm(s)`` says
    whether the classifier calls the hand pointing on that frame; ``gap`` = (t0, t1) without a tip."""
    from stargazer.cues.detect_pointing import Sweep

    sw = Sweep(window_s=0.5, min_speed=0.15, min_straightness=0.8, release_speed=0.07, release_s=0.3)
    rng = np.random.default_rng(0)
    start = np.array([1.2, 0.0, 0.05])
    on = []
    for k in range(int(2.0 / dt)):
        t = k * dt
        s = max(t - 1.0, 0.0)
        tip = start + np.array([*motion(s), 0.0]) + rng.normal(0, 0.002, 3)
        wrist = tip + np.array([0.12, 0.0, 0.02])
        if gap and gap[0] <= t < gap[1]:
            tip = wrist = None
        if sw.update(t, "right", True, tip, wrist, can_start=bool(firm(s)) if s > 0 else True):
            on.append(t)
    return on


def test_a_sweep_across_is_called_after_its_confirmation_time():
    on = _sweep_run(lambda s: (0.0, 0.3 * s), firm=lambda s: True)  # 0.3 m/s across the finger
    assert on and 1.2 <= on[0] <= 1.6


def test_pulling_back_out_of_a_point_is_not_a_sweep():
    # the hand leaves fast and sideways, keeping the pointing pose for 4 frames, then dropping it
    # (without the 0.2 s confirmation this is called a sweep at 1.1 s)
    on = _sweep_run(lambda s: (0.48 * s, 0.8 * s), firm=lambda s: s < 0.15)
    assert on == []


def test_a_fingertip_dropout_while_holding_the_point_does_not_lose_the_sweep():
    on = _sweep_run(lambda s: (0.0, 0.3 * s), firm=lambda s: True, gap=(0.85, 1.02))
    assert on and on[0] <= 1.5


def test_along_a_sweep_the_aim_is_a_line_with_the_sweeps_velocity(tmp_path):
    """#14: while the sweep cue is on, ``pointing_aim`` is the line fitted to the sweep (closer to
    its trace than the frame's own paper point) and ``pointing_aim_velocity`` the sweep's velocity,
    from the cue's first frame on (a finite difference would restart at zero when the truck starts)."""
    p = tmp_path / "s.yaml"
    p.write_text("""
timeline:
  - do: work
    duration: 2
  - do: sweep
    hand: right
    from: [1.22, 0.22, 0.03]
    to: [1.22, -0.22, 0.03]
    duration: 2.0
  - do: idle
    duration: 2
""")
    sc = Scenario.load(p)
    sim, truth = SimulatedInstructor(sc, seed=0), SimulatedInstructor(sc, seed=0)
    det = CueDetector(intent_classifier=KeywordIntent(), scene=sc.scene)
    a = sc.actions_of("sweep")[0]
    t_end = a.onset + a.args["hold"] + a.args["sweep_time"]
    speed = 0.44 / a.args["sweep_time"]
    line, raw, first = [], [], None
    for f in sim.sense(sc.duration):
        c = det.update(f)
        v = c.value("pointing_aim_velocity")
        if not c.flag("sweep"):
            continue
        assert v is not None
        if first is None:
            first = v
        tip, wrist = f.joints.get("hand_tip_right"), f.joints.get("wrist_right")
        trace = truth.truth(f.t - 0.05).targets.get("trace_right")  # the frame was captured 50 ms before
        if c.t < t_end - 0.25 and tip is not None and wrist is not None and trace is not None:
            line.append(np.linalg.norm(c.point("pointing_aim") - trace))
            raw.append(np.linalg.norm(tip + 0.12 * (tip - wrist) / np.linalg.norm(tip - wrist) - trace))
    assert first is not None and abs(-first[1] - speed) < 0.08, first
    assert len(line) > 15
    assert np.median(line) < 0.6 * np.median(raw), (np.median(line), np.median(raw))
