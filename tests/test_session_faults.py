"""Fault injection on short takes: zero limit violations, nothing escapes, the take goes on.

Faults are combined into a few takes (each at its own time) to keep the suite short; every
fault's own effect is asserted, so a fault that silently did nothing would fail the test.
"""

from __future__ import annotations

import pytest

from stargazer.session.bench.faults import run_case
from stargazer.session.faults.injectors import (Corrupt, Dropout, FailingBackend, FailingDirector, FailingPlanner, FaultCase,
                                                HostileReload, PacketPath, Shuffle, fault_cases)

pytestmark = pytest.mark.slow


def _healthy(row):
    assert row["exceptions_escaped"] == 0, row["error"]
    assert row["limit_violations"] == 0, row["limits"]
    assert row["take_continued"]


def _stops(session, reason, t0, t1):
    return [e for e in session.events if e["kind"] == "stop" and e.get("reason") == reason and t0 <= e["t"] < t1]


def _resumed_after(session, t):
    return any(e["kind"] == "resume" and e["t"] >= t for e in session.events)


def test_sensor_faults_dropouts_nan_range_reorder_duplicate():
    w = {}

    def keep(key, wrapper):
        w[key] = wrapper
        return wrapper

    cases = [
        FaultCase("dropout 0.1 s", "source", lambda s: keep("short", Dropout(s, 1.0, 0.1)), 1.1),
        FaultCase("NaN", "source", lambda s: keep("nan", Corrupt(s, 1.5, 0.8, "nan")), 2.3),
        FaultCase("range", "source", lambda s: keep("range", Corrupt(s, 2.5, 0.8, "range")), 3.3),
        FaultCase("shuffle", "source", lambda s: keep("shuffle", Shuffle(s, 3.5, 1.5, seed=3)), 5.0),
        FaultCase("dropout 1 s", "source", lambda s: keep("long", Dropout(s, 5.5, 1.0)), 6.5),
    ]
    row = run_case(cases, duration=8.0)
    _healthy(row)
    s = row["session"]
    assert w["short"].dropped >= 2 and w["long"].dropped >= 25
    assert w["nan"].corrupted >= 20 and w["range"].corrupted >= 20
    assert w["shuffle"].reordered > 0 and w["shuffle"].duplicated > 0
    assert row["dropped_joints"] >= 2 * 20  # bad joints never reached the detectors
    assert s.detector.ignored > 0  # late and duplicated frames were dropped by the detector
    # a 0.1 s gap is bridged; a 1 s gap stops the arm (jerk-limited) and it resumes
    assert not [e for e in s.events if e["kind"] == "stop" and e["t"] < 5.5]
    assert len(_stops(s, "watchdog", 5.5, 6.5)) == 1 and _resumed_after(s, 6.5)


def test_long_sensor_dropout_stops_and_resumes():
    row = run_case(FaultCase("dropout 5 s", "source", lambda s: Dropout(s, 1.5, 5.0), 6.5), duration=8.0)
    _healthy(row)
    s = row["session"]
    stop = _stops(s, "watchdog", 1.5, 6.5)
    assert len(stop) == 1 and "cues" in stop[0]["message"]
    assert _resumed_after(s, 6.5) and not s.metrics["arm_stopped_at_end"]


def test_planner_and_director_faults():
    w = {}

    def keep(key, wrapper):
        w[key] = wrapper
        return wrapper

    cases = [  # the raising wrapper innermost, so every wrapper sees every cycle
        FaultCase("raise", "planner", lambda p: keep("raise", FailingPlanner(p, 60, 5, "raise")), 6.5),
        FaultCase("fail 3", "planner", lambda p: keep("f3", FailingPlanner(p, 15, 3, "fail")), 1.8),
        FaultCase("fail 20", "planner", lambda p: keep("f20", FailingPlanner(p, 30, 20, "fail")), 5.0),
        FaultCase("nan", "planner", lambda p: keep("nan", FailingPlanner(p, 75, 5, "nan")), 8.0),
        FaultCase("director", "director", lambda d: keep("dir", FailingDirector(d, 270, 30)), 10.0),
    ]
    row = run_case(cases, duration=11.5)
    _healthy(row)
    s = row["session"]
    assert [w[k].injected for k in ("raise", "f3", "f20", "nan")] == [5, 3, 20, 5]
    statuses = [p["status"] for p in s.records["/planner"]]
    assert statuses.count("fallback") >= 23 and statuses.count("invalid") == 5
    assert row["errors_by_stage"]["planner"] == 5 and row["errors_by_stage"]["director"] == 30
    # 3 failed cycles ride on the planner's own fallback; 2 s of failures stop the arm until it recovers
    assert not _stops(s, "watchdog", 1.5, 2.5)
    planner_stop = _stops(s, "watchdog", 3.0, 5.0)
    assert len(planner_stop) == 1 and "planner" in planner_stop[0]["message"] and _resumed_after(s, 5.0)
    director_stop = _stops(s, "watchdog", 9.0, 10.0)
    assert len(director_stop) == 1 and "director" in director_stop[0]["message"] and _resumed_after(s, 10.0)


def test_backend_raising_stops_recovers_and_resyncs():
    cases = [FaultCase("backend 0.3 s", "backend", lambda b: FailingBackend(b, 2.0, 0.3), 2.3),
             FaultCase("backend 1 s", "backend", lambda b: FailingBackend(b, 4.5, 1.0), 5.5)]
    row = run_case(cases, duration=7.0)
    _healthy(row)
    s = row["session"]
    assert len(_stops(s, "backend", 2.0, 2.3)) == 1 and len(_stops(s, "backend", 4.5, 5.5)) == 1
    recovers = [e["t"] for e in s.events if e["kind"] == "recover"]
    assert len(recovers) == 2 and 2.3 <= recovers[0] < 2.4 and 5.5 <= recovers[1] < 5.6
    assert _resumed_after(s, 5.5) and row["errors_by_stage"]["backend"] > 10


def test_udp_input_faults_and_a_hostile_reload(tmp_path):
    """Issue #12 through the real UDP input path: an oversize datagram, a sender restart, a
    skeleton jumping 3 m, a still instructor, the tracker's `0` (nobody in view), and a hostile
    tree file hot-reloaded, in one take."""
    w = {}

    def keep(key, wrapper):
        w[key] = wrapper
        return wrapper

    cases = [
        FaultCase("oversize", "source", lambda s: keep("oversize", PacketPath(s, 1.0, 0.5, "oversize")), 1.5),
        FaultCase("restart", "source", lambda s: keep("restart", PacketPath(s, 1.5, 0.5, "restart")), 2.0),
        FaultCase("jump", "source", lambda s: keep("jump", PacketPath(s, 2.5, 1.0, "jump")), 3.5),
        FaultCase("still", "source", lambda s: keep("still", PacketPath(s, 4.0, 1.5, "still")), 5.5),
        FaultCase("nobody", "source", lambda s: keep("nobody", PacketPath(s, 6.0, 1.0, "nobody")), 7.0),
        FaultCase("hostile", "director", lambda d: keep("yaml", HostileReload(d, 60, "bomb")), 2.5),
    ]
    row = run_case(cases, duration=9.0, out=tmp_path)
    _healthy(row)
    s = row["session"]
    from stargazer.session.outputs.log import read_topics

    frames = read_topics(tmp_path / "session.mcap", ["/instructor"])["/instructor"]
    st = {k: w[k].stats for k in ("oversize", "restart", "jump", "still", "nobody")}
    assert st["oversize"]["oversize"] == w["oversize"].injected >= 10
    assert st["restart"]["sender_restarts"] == 1 and st["restart"]["dropped"] == 0
    assert st["jump"]["implausible"] == w["jump"].injected >= 5 and st["jump"]["dropped"] == st["jump"]["implausible"]
    assert st["still"]["dropped"] == 0 and w["still"].injected >= 40
    assert st["nobody"]["dropped"] == 0 and w["nobody"].injected >= 25
    heads = [f["joints"]["head"][1] for f in frames if "head" in f["joints"]]
    assert max(heads) - min(heads) < 1.0                    # no 3 m glitch reached the detectors
    lost = [c["t"] for c in s.records["/cues"] if c["flags"].get("subject_lost")]
    assert lost and 6.0 < min(lost) < 6.8 and max(lost) < 7.3  # the `0` packets: subject lost, then back
    assert any(d["kind"] == "hold" and 6.0 < d["t"] < 7.3 for d in s.records["/director/shot"])
    assert not [e for e in s.events if e["kind"] == "stop"]  # a still instructor is no dead sensor
    errors = [e for e in s.events if e["kind"] == "reload_error"]
    assert len(errors) == 1 and 2.0 <= errors[0]["t"] <= 2.6 and "alias bomb" in errors[0]["message"]
    assert errors[0]["message"].startswith(w["yaml"].path + ":")
    assert not [e for e in s.events if e["kind"] == "reload"]


def test_the_benchmark_covers_every_fault_of_the_issue():
    names = " | ".join(c.name for c in fault_cases())
    for word in ("dropout 0.1 s", "dropout 5 s", "NaN", "out-of-range", "reorder + duplicate", "solver fails",
                 "planner raises", "backend raises", "oversize", "sender restart", "nobody in view", "still instructor",
                 "skeleton jumps", "hostile YAML"):
        assert word in names
