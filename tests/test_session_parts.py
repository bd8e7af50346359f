"""Session parts without a whole take: metrics, watchdog, keep-out, batched limit checks, sources."""

from __future__ import annotations

import numpy as np
import pytest

from stargazer.cues.cueset import Cues
from stargazer.errors import UserError
from stargazer.robot.batch_limits import BatchLimitMonitor
from stargazer.session.outputs.metrics import compute_metrics
from stargazer.robot.keepout import KeepOut
from stargazer.session.watchdog import Watchdog, WatchdogConfig


def _records():
    shots = [
        {"t": 0.0, "shot": "action", "kind": "action", "modifiers": {}, "cue": None},
        {"t": 4.0, "shot": "object", "kind": "object", "modifiers": {}, "cue": "point debounce 0.3s"},
        {"t": 7.0, "shot": "action", "kind": "action", "modifiers": {}, "cue": None},
        {"t": 7.5, "shot": "action", "kind": "action", "modifiers": {"framing": "tight"}, "cue": "speech_tight"},
    ]
    planner = []
    for k in range(100):
        t = k * 0.1
        err = 0.02 if t < 4.0 else (0.2 if t < 4.6 else 0.01) if t < 7.0 else 0.03
        planner.append({"t": t, "status": "fallback" if k in (10, 11) else "ok", "solve_ms": 5.0 + k % 5,
                        "framing_error_actual": err, "shot": None})
    cues = [{"t": k / 30, "flags": {"point": 3.5 <= k / 30 < 7.0}} for k in range(300)]
    expected = [{"t": 0.0, "shot": "action"}, {"t": 4.0, "shot": "object"}, {"t": 6.0, "shot": "action"}]
    events = [{"t": 2.0, "kind": "stop", "message": "watchdog: no input from cues", "reason": "watchdog"},
              {"t": 2.5, "kind": "resume", "message": "arm resumed"}]
    return {"/director/shot": shots, "/planner": planner, "/cues": cues, "/expected": expected,
            "/session/event": events}


def test_metrics_from_records():
    m = compute_metrics(_records(), duration=10.0, wall_s=2.0,
                        limits={"position_violations": 0, "velocity_violations": 1})
    assert m["realtime_factor"] == pytest.approx(5.0)
    # expected object 4..6 but the take kept it to 7: 1 s of 10 disagrees
    assert m["agreement"] == pytest.approx(0.9, abs=0.002)
    assert m["shots"]["action"]["time_s"] == pytest.approx(7.0)
    assert m["shots"]["object"]["time_s"] == pytest.approx(3.0)
    assert m["shots"]["object"]["framing_error_p50"] == pytest.approx(0.01)
    assert m["shots"]["object"]["framing_error_p95"] == pytest.approx(0.2)
    # modifier changes are not shot transitions
    assert [(tr["from"], tr["to"]) for tr in m["transitions"]] == [("action", "object"), ("object", "action")]
    tr = m["transitions"][0]
    assert tr["cue"] == "point debounce 0.3s"
    assert tr["latency_s"] == pytest.approx(4.0 - 3.5, abs=1 / 30)  # from the rising edge of `point`
    assert tr["settle_s"] == pytest.approx(0.6, abs=1e-6)  # first error <= 5 % after the change
    assert m["transitions"][1]["latency_s"] is None  # no cue: nothing to measure from
    assert m["planner"]["failures"] == 2 and m["planner"]["solve_ms_p50"] == pytest.approx(7.0)
    assert m["limits"] == {"position_violations": 0, "velocity_violations": 1,
                           "acceleration_violations": 0, "jerk_violations": 0}
    assert m["recoveries"] == 1 and m["recoveries_by_reason"] == {"watchdog": 1}
    assert 10 < m["peak_rss_mb"] < 100_000


def test_watchdog_stall_and_resume():
    wd = Watchdog(WatchdogConfig(cues=0.5, director=0.3, planner=0.5, resume_after=0.2))
    for name in wd.INPUTS:
        wd.feed(name, 1.0)
    assert wd.stalled(1.25) == []
    assert wd.stalled(1.35) == ["director"]
    wd.feed("director", 1.35)
    assert wd.stalled(1.6) == ["cues", "planner"]
    assert not wd.may_resume(1.6)
    for name in wd.INPUTS:
        wd.feed(name, 2.0)
    assert not wd.may_resume(2.0)  # fresh, but not for long enough yet
    assert wd.may_resume(2.25)


def test_keepout_blocks_only_closing_motion():
    ko = KeepOut(head=0.25, hands=0.08)
    ko.set_instructor(Cues(t=0.0, points={"head": np.array([1.7, 0.0, 0.6]),
                                           "fingertip_left": np.array([1.2, 0.2, 0.1])}))
    near_head = np.array([1.5, 0.0, 0.6])
    assert "head" in ko.violation(near_head, np.array([0.1, 0.0, 0.0]))  # moving into the face
    assert ko.violation(near_head, np.array([-0.1, 0.0, 0.0])) is None  # backing away is allowed
    assert ko.violation(near_head, None) is not None  # position-only check (resume test)
    assert ko.violation(np.array([1.2, 0.25, 0.1]), np.array([0.0, -0.2, 0.0])) is not None  # the hand
    assert ko.violation(np.array([0.8, 0.0, 0.5]), np.array([0.1, 0.0, 0.0])) is None
    ko.set_instructor(Cues(t=1.0, points={"head": np.array([np.nan, 0, 0])}))  # bad points are ignored
    assert ko.violation(near_head, np.array([0.1, 0.0, 0.0])) is None


def test_batch_monitor_counts_like_the_sample_monitor(kin):
    from stargazer.robot.kinematics import NEUTRAL_Q
    from stargazer.robot.limits_check import LimitMonitor, SafetyGate

    t = np.arange(3000) * 0.001
    Q = NEUTRAL_Q + 0.3 * np.sin(np.outer(t, [1, 2, 3, 1, 2, 3, 1]))
    Q[1200, 3] += 0.004  # a spike: velocity, acceleration and jerk violations
    Q[2000:2005, 0] = kin.limits.upper[0] + 0.01  # position violations
    ref, batch = LimitMonitor(kin.limits), BatchLimitMonitor(kin.limits)
    for q in Q:
        ref.observe(q)
    for k in range(0, len(Q), 97):
        batch.observe_batch(Q[k:k + 97])
    assert batch.counts == ref.counts and ref.total > 0
    assert [f[:3] for f in batch.first] == [f[:3] for f in ref.first]
    for kind in ref.peak_ratio:
        assert batch.peak_ratio[kind] == pytest.approx(ref.peak_ratio[kind], rel=1e-6)
    # NaN rows fall back to the per-sample path
    nan_batch = Q[:10].copy()
    nan_batch[5, 2] = np.nan
    assert BatchLimitMonitor(kin.limits).observe_batch(nan_batch) >= 1

    gate = SafetyGate(kin.limits)
    ok_q, ok_dq = NEUTRAL_Q, np.full(7, 0.5)
    assert gate.passes(ok_q, ok_dq) and gate.check(ok_q, ok_dq) is None
    for q, dq in [(ok_q + np.array([10, 0, 0, 0, 0, 0, 0]), ok_dq), (ok_q, np.full(7, 5.0)),
                  (np.full(7, np.nan), ok_dq), (ok_q, np.full(7, np.inf))]:
        assert not gate.passes(q, dq) and gate.check(q, dq) is not None


def test_log_source_errors(tmp_path):
    from stargazer.session.outputs.log import SessionLog
    from stargazer.session.inputs import LogSource, open_source

    with pytest.raises(UserError, match="no such session log"):
        LogSource(tmp_path / "missing.mcap")
    empty = tmp_path / "empty.mcap"
    with SessionLog(empty) as log:
        log.write("/session/meta", {"t": 0.0})
    with pytest.raises(UserError, match="no /instructor or /cues"):
        LogSource(empty)
    with pytest.raises(UserError, match="unknown cue source"):
        open_source("carrier-pigeon", None)
    with pytest.raises(UserError, match="scenario is needed"):
        open_source("scenario", None)


def test_log_source_plays_back_in_time_order(tmp_path):
    from stargazer.cues.state import InstructorState
    from stargazer.session.outputs.log import SessionLog
    from stargazer.session.inputs import LogSource

    path = tmp_path / "session.mcap"
    with SessionLog(path) as log:
        log.write("/session/meta", {"t": 0.0, "tree": "x.yaml", "duration": 1.0})
        for k in range(30):
            s = InstructorState(t=k / 30, joints={"head": np.array([1.7, 0.0, 0.6 + k * 0.001])})
            log.write("/instructor", s.to_dict())
            log.write("/cues", {"t": k / 30, "flags": {"point": k >= 15}, "points": {}, "values": {}})
        log.write("/expected", {"t": 0.0, "shot": "action"})
        log.write("/expected", {"t": 0.5, "shot": "object"})
    src = LogSource(path, mode="cues")
    assert src.duration == 1.0 and src.provides_cues
    assert len(src.poll(0.2)) == 7 and len(src.poll(0.2)) == 0 and len(src.poll(1.0)) == 23
    assert not src.cues_at(0.4).flag("point") and src.cues_at(0.5).flag("point")
    assert src.expected(0.49) == "action" and src.expected(0.5) == "object"
    assert src.truth(0.1).joint("head")[2] == pytest.approx(0.603)  # no truth recorded: the sensed frame
    assert not LogSource(path, mode="instructor").provides_cues


def test_progress_lines_when_not_a_terminal():
    import io

    from stargazer.session.progress import Progress

    buf = io.StringIO()
    bar = Progress(total=10.0, label="session", stream=buf, every=0.0)
    bar.update(2.5, note="3.0x real time")
    bar.update(10.0)
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("session") and "2.5/10.0 s" in lines[0] and "25.0%" in lines[0]
    assert "3.0x real time" in lines[0] and "100.0%" in lines[1]
