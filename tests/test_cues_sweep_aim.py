"""The truck's subject along a sweep (stargazer/cues/sweep_aim.py): a line at constant speed."""

import numpy as np

from stargazer.cues.cueset import Cues
from stargazer.cues.sweep_aim import SweepAim
from stargazer.shots.library import ShotLibrary
from stargazer.shots.shot import ShotContext
from stargazer.sim.hand import POSES, _unit, aim_hand, hand_points

DT = 1 / 30
SPEED = 0.25
D = _unit(np.array([0.6, 0.0, -0.8]))  # the finger, pointing forward and down
WRIST_BACK = 0.17


def _sweep(seed=0, t_stop=2.0, back_after=True, lose_wrist=None, sigma=0.006):
    """A noisy fingertip sweeping along -y at SPEED from t=0 to t_stop, then (back_after) going
    back along +y; yields (t, tip, wrist, true paper point)."""
    rng = np.random.default_rng(seed)
    tip0 = np.array([1.1, 0.25, 0.12])
    t = -0.6
    while t < t_stop + 0.5:
        t += DT
        s = SPEED * min(max(t, 0.0), t_stop)
        if back_after and t > t_stop:
            s -= 0.4 * (t - t_stop)
        tip = tip0 + np.array([0.0, -s, 0.0])
        wrist = tip - WRIST_BACK * D
        truth = tip + 0.12 * D
        mt = tip + sigma * rng.normal(size=3)
        mw = wrist + sigma * rng.normal(size=3)
        if lose_wrist and lose_wrist[0] <= t < lose_wrist[1]:
            mw = None
        yield t, mt, mw, truth


def _run(aim_filter, frames, cue_on=0.5):
    out = []
    for t, tip, wrist, truth in frames:
        raw = tip + 0.12 * _unit(tip - wrist) if wrist is not None else None
        p, v = aim_filter.update(t, tip, wrist, sweeping=t >= cue_on, aim=raw if raw is not None else truth)
        out.append((t, p, v, truth, raw))
    return out


def test_the_line_is_closer_to_the_sweep_than_the_raw_point_and_starts_with_its_speed():
    errs_line, errs_raw = [], []
    for seed in range(5):
        out = _run(SweepAim(), _sweep(seed))
        for t, p, v, truth, raw in out:
            if t < 0.5:
                assert v is None  # no sweep yet: the aim unchanged, no velocity
                continue
            if abs(t - 0.5) < 1e-6 or (0.5 <= t < 0.5 + DT):
                # the cue's first frame already has the sweep's velocity (seeded from before it)
                assert abs(-v[1] - SPEED) < 0.08, v
            if t <= 1.9:
                errs_line.append(np.linalg.norm(p - truth))
                errs_raw.append(np.linalg.norm(raw - truth))
    assert np.median(errs_line) < 0.5 * np.median(errs_raw), (np.median(errs_line), np.median(errs_raw))
    assert np.median(errs_line) < 0.006


def test_the_point_holds_where_the_sweep_stopped_instead_of_carrying_on():
    for seed in range(5):
        out = _run(SweepAim(), _sweep(seed, t_stop=1.6))
        end = np.array([1.1, 0.25 - SPEED * 1.6, 0.12]) + 0.12 * D
        late = [(t, p, v) for t, p, v, _, _ in out if t >= 1.85]
        for t, p, v in late:
            # a line at constant speed would be 6-15 cm past the end by now
            assert np.linalg.norm(p - end) < 0.02, (seed, t, p - end)
            assert np.allclose(v, 0.0)


def test_a_lost_wrist_leaves_the_tip_line_measured():
    """A tracker's held wrist turns the finger as the tip moves on; this frame's tip with the
    offset's line keeps the point on the sweep."""
    errs, held = [], []
    for seed in range(5):
        out = _run(SweepAim(), _sweep(seed, lose_wrist=(0.8, 1.4)))
        errs += [np.linalg.norm(p - truth) for t, p, v, truth, _ in out if 0.8 <= t < 1.4]
        last = None  # a tracker's held wrist: the last one measured
        for t, tip, wrist, truth in _sweep(seed, lose_wrist=(0.8, 1.4)):
            last = wrist if wrist is not None else last
            if 0.8 <= t < 1.4:
                held.append(np.linalg.norm(tip + 0.12 * _unit(tip - last) - truth))
    assert np.median(errs) < 0.012 and np.median(errs) < 0.3 * np.median(held), (np.median(errs), np.median(held))


def test_withdrawing_holds_the_line_from_before_the_withdrawal():
    s = SweepAim()
    out = []
    for t, tip, wrist, truth in _sweep(0, t_stop=1.5):  # the sweep ends, the hand goes back
        back = t >= 1.5
        p, v = s.update(t, tip, wrist, sweeping=True, aim=truth, withdrawing=back)
        out.append((t, p, v, truth))
    at = {round(t, 3): truth for t, _, _, truth in out}
    held = [(t, p, v) for t, p, v, _ in out if t >= 1.5]
    expect = at[min(at, key=lambda x: abs(x - 1.3))]  # the line 0.2 s before the withdrawal
    for t, p, v in held:
        assert np.linalg.norm(p - expect) < 0.015 and np.allclose(v, 0.0)


def test_a_withdrawal_latch_while_the_sweep_moves_on_is_not_believed():
    """PointingFocus's pull-back latch can fire while the finger sweeps on, when the finger is
    turned against the sweep (a mini clay take: held 13 cm behind the hand for 0.8 s): the points
    moving on along the line from the withdrawn hold start a new line instead."""
    for seed in range(5):
        s = SweepAim()
        late = []
        for t, tip, wrist, truth in _sweep(seed, t_stop=3.0):
            p, v = s.update(t, tip, wrist, sweeping=t >= 0.5, aim=truth, withdrawing=1.5 <= t < 2.5)
            if 1.8 <= t < 2.5:
                late.append((np.linalg.norm(p - truth), v))
        assert max(e for e, _ in late) < 0.025, (seed, max(e for e, _ in late))
        assert all(abs(-v[1] - SPEED) < 0.08 for _, v in late)


def test_the_truck_shot_takes_the_cue_velocity_of_its_subject():
    truck = ShotLibrary.load().get("truck")
    aim = np.array([1.1, 0.1, 0.1])
    vel = np.array([0.0, -0.25, 0.0])
    cues = Cues(t=3.0, flags={"sweep": True, "point_right": True}, points={"pointing_aim": aim, "pointing_tip": aim},
                values={"pointing_side": "right", "pointing_aim_velocity": vel, "sweep_direction": np.array([0, -1.0])})
    req = truck.request(cues, ctx=ShotContext(t=3.0, started_at=3.0, memory={}))
    np.testing.assert_allclose(req.subject_velocity, vel)  # not zero on the truck's first tick
    plain = Cues(t=3.0, flags=cues.flags, points=cues.points, values={"pointing_side": "right"})
    req = truck.request(plain, ctx=ShotContext(t=3.0, started_at=3.0, memory={}))
    np.testing.assert_allclose(req.subject_velocity, 0.0)


def test_aim_hand_puts_the_drawn_finger_on_its_line():
    """The hand ``hand_points`` draws from ``aim_hand``'s wrist and forward axis has its wrist ->
    tip line along the direction and its tip on the target, so the simulated finger's paper point
    (0.12 m beyond the tip) is the target a scenario names (#14: one rotation had left it 6 mm off)."""
    rng = np.random.default_rng(3)
    for i in range(50):
        side = ("left", "right")[i % 2]
        tip = np.array([1.2, 0.1, 0.1]) + 0.1 * rng.normal(size=3)
        # as the instructor points: forward and down, never steeper than the forearm allows
        d = _unit(np.array([0.7, 0.3 * rng.normal(), -0.5]) + 0.15 * rng.normal(size=3))
        sgn = 1.0 if side == "left" else -1.0
        palm = _unit(np.array([0.0, -0.35 * sgn, -1.0]) + 0.1 * rng.normal(size=3))
        wrist, fwd = aim_hand(POSES["point"], side, tip, d, palm)
        pts = hand_points(POSES["point"], side, wrist, fwd, palm)
        np.testing.assert_allclose(pts[8], tip, atol=1e-6)
        np.testing.assert_allclose(_unit(pts[8] - pts[0]), d, atol=1e-6)
