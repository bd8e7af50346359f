"""Every node type of the tree language, ticked on session time with real shots."""

from __future__ import annotations

import numpy as np
import pytest

from stargazer.cues.cueset import Cues
from stargazer.director.context import PlannerFeedback
from stargazer.director.cuescript import DEFAULT_POINTS, DEFAULT_VALUES
from stargazer.director.director import Director
from stargazer.shots.library import ShotLibrary

POINTS = {k: np.asarray(v, float) for k, v in DEFAULT_POINTS.items()}
VALUES = {k: (np.asarray(v, float) if isinstance(v, tuple) else v) for k, v in DEFAULT_VALUES.items()}


@pytest.fixture(scope="module")
def library():
    return ShotLibrary.load()


HANDS = ("hands_mid", "fingertip_left", "fingertip_right", "fingertip_mid", "pointing_tip")


def cues(t, *flags, hide=()):
    pts = {k: v for k, v in POINTS.items() if k not in hide}
    return Cues(t=t, flags={f: True for f in flags}, points=pts, values=VALUES)


@pytest.fixture
def make(tmp_path, library):
    made = []

    def _make(text: str) -> Director:
        p = tmp_path / f"t{len(made)}.yaml"
        p.write_text(text)
        d = Director.load(p, library)
        made.append(d)
        return d

    yield _make
    for d in made:
        d.close()


def status(out, suffix):
    hits = [v for k, v in out.snapshot.statuses.items() if k.endswith(suffix)]
    assert len(hits) == 1, (suffix, out.snapshot.statuses)
    return hits[0]


def test_cue_hold_time(make):
    d = make("main:\n  selector:\n    - sequence: [{cue: raise_hand for 1.0s}, {shot: instructor, preempt: true}]\n    - shot: action\n")
    assert d.tick(cues(0.0, "raise_hand")).shot == "action"
    assert d.tick(cues(0.9, "raise_hand")).shot == "action"
    out = d.tick(cues(1.0, "raise_hand"))
    assert (out.shot, out.cue) == ("instructor", "raise_hand")
    assert status(out, ".raise_hand") == "SUCCESS"


def test_cue_hold_restarts_when_released(make):
    d = make("main:\n  sequence: [{cue: raise_hand for 1s}, {shot: instructor}]\n")
    d.tick(cues(0.0, "raise_hand"))
    d.tick(cues(0.6))
    out = d.tick(cues(1.2, "raise_hand"))
    assert status(out, "raise_hand") == "FAILURE"
    assert status(d.tick(cues(2.2, "raise_hand")), "raise_hand") == "SUCCESS"


def test_cue_debounce_and_not(make):
    d = make("main:\n  parallel:\n    - {cue: point, debounce: 0.3s, name: deb}\n    - {cue: not point, name: neg}\n  policy: success_on_all\n  synchronise: false\n")
    out = d.tick(cues(0.0, "point"))
    assert (status(out, ".deb"), status(out, ".neg")) == ("SUCCESS", "FAILURE")
    out = d.tick(cues(0.2))
    assert (status(out, ".deb"), status(out, ".neg")) == ("SUCCESS", "SUCCESS")  # gap shorter than 0.3 s
    out = d.tick(cues(0.35))
    assert status(out, ".deb") == "FAILURE"


def test_planner_condition_and_safe_framing(make, library):
    d = make("main:\n  parallel:\n    - failure_is_success:\n        sequence: [{planner: infeasible, debounce: 1s}, safe_framing]\n    - shot: action\n  policy: success_on_all\n  synchronise: false\n")
    ok = d.tick(cues(0.0), PlannerFeedback())
    assert ok.treatment is None
    bad = d.tick(cues(0.1), PlannerFeedback(status="ok", infeasible=True))
    assert bad.treatment == "safe"
    expected = library.safe_request(ok.request)
    assert bad.request.distance == pytest.approx(expected.distance) and bad.request.weights == expected.weights
    assert d.tick(cues(0.8), PlannerFeedback()).treatment == "safe"  # debounced
    assert d.tick(cues(1.2), PlannerFeedback()).treatment is None


def test_shot_unavailable_fails_to_next_branch_and_hold(make):
    d = make("main:\n  selector:\n    - shot: object\n    - shot: action\n    - hold\n")
    assert d.tick(cues(0.0)).shot == "object"
    out = d.tick(cues(1.0, hide=("pointing_focus",)))
    assert out.shot == "action"
    out = d.tick(cues(2.0, hide=HANDS + ("pointing_focus",)))
    assert (out.kind, out.treatment) == ("hold", "hold")
    assert out.request is not None and not np.any(out.request.subject_velocity)


def test_min_dwell_and_preempt(make, library):
    dwell = library.get("instructor").min_dwell
    assert dwell > 0
    d = make("main:\n  selector:\n    - sequence: [{cue: raise_hand}, {shot: instructor, preempt: true}]\n"
             "    - sequence: [{cue: point}, {shot: object}]\n    - shot: action\n")
    d.tick(cues(0.0))
    assert d.tick(cues(0.1, "raise_hand")).shot == "instructor"
    assert d.tick(cues(0.2)).shot == "instructor"            # action must wait for the dwell
    assert d.tick(cues(0.1 + dwell - 0.05, "point")).shot == "instructor"
    assert d.tick(cues(0.1 + dwell + 0.01, "point")).shot == "object"


def test_dwell_parameter_and_interrupt(make):
    d = make("main:\n  selector:\n    - sequence: [{cue: raise_hand}, {shot: instructor, preempt: true}]\n"
             "    - sequence: [{cue: two_hand_point}, {shot: orbit, dwell: 10s}]\n    - shot: action\n")
    assert d.tick(cues(0.0, "two_hand_point")).shot == "orbit"
    assert d.tick(cues(5.0)).shot == "orbit"
    assert d.tick(cues(9.9)).shot == "orbit"
    assert d.tick(cues(10.0)).shot == "action"
    d.tick(cues(11.0, "two_hand_point"))
    out = d.tick(cues(12.0, "raise_hand"))                   # an explicit cue interrupts the orbit
    assert (out.shot, out.cue) == ("instructor", "raise_hand")


def test_modifiers_and_reset(make):
    d = make("main:\n  parallel:\n    - failure_is_success:\n        selector:\n"
             "          - sequence: [{cue: speech_tight}, {framing: tight}]\n"
             "          - sequence: [{cue: speech_high}, {angle: high}]\n"
             "          - sequence: [{cue: hand_hidden for 0.3s}, reset]\n"
             "    - shot: action\n  policy: success_on_all\n  synchronise: false\n")
    out = d.tick(cues(0.0, "speech_tight"))
    assert (out.modifiers.framing, out.cue, out.changed) == ("tight", "speech_tight", True)
    assert out.snapshot.blackboard_changes["framing"] == "tight"
    out = d.tick(cues(0.5, "speech_high"))
    assert (out.modifiers.framing, out.modifiers.angle) == ("tight", "high")
    assert out.request.zoom > 1.0
    d.tick(cues(1.0, "hand_hidden"))                           # one frame: debounced, no reset
    out = d.tick(cues(1.1))
    assert out.modifiers.angle == "high"
    d.tick(cues(2.0, "hand_hidden"))
    out = d.tick(cues(2.3, "hand_hidden"))
    assert (out.modifiers.framing, out.modifiers.angle, out.cue) == ("normal", "standard", "hand_hidden")


def test_set_check_blackboard(make):
    d = make("blackboard: {latched: false, count: 0}\nmain:\n  selector:\n"
             "    - sequence: [{cue: raise_hand}, {set: {latched: true}}, {set: {count: 3}}, {shot: instructor}]\n"
             "    - sequence: [{check: {latched: true}}, {shot: object}]\n    - shot: action\n")
    out = d.tick(cues(0.0))
    assert out.snapshot.blackboard_changes["latched"] is False
    out = d.tick(cues(1.0, "raise_hand"))
    assert out.snapshot.blackboard_changes == {"latched": True, "count": 3, "shot": "instructor"}
    assert d.blackboard()["latched"] is True and d.blackboard()["count"] == 3
    out = d.tick(cues(9.0))
    assert out.shot == "object" and out.cue == "latched"


@pytest.mark.parametrize("memory,second", [("true", "RUNNING"), ("false", "FAILURE")])
def test_sequence_memory(make, memory, second):
    d = make(f"main:\n  sequence: [{{cue: point}}, running]\n  memory: {memory}\n")
    assert d.tick(cues(0.0, "point")).snapshot.statuses["sequence"] == "RUNNING"
    assert d.tick(cues(0.1)).snapshot.statuses["sequence"] == second


def test_selector_memory(make):
    d = make("main:\n  selector:\n    - {cue: point}\n    - running\n  memory: true\n")
    assert d.tick(cues(0.0)).snapshot.statuses["selector"] == "RUNNING"
    out = d.tick(cues(0.1, "point"))   # memory: resumes the running child, ignores the point
    assert out.snapshot.statuses["selector"] == "RUNNING" and "selector.point" not in out.snapshot.statuses


@pytest.mark.parametrize("policy,extra,expected", [
    ("success_on_one", "", "SUCCESS"),
    ("success_on_all", "", "RUNNING"),
    ("success_on_selected", "\n  selected: [a]", "SUCCESS"),
])
def test_parallel_policies(make, policy, extra, expected):
    d = make(f"main:\n  parallel:\n    - {{name: a, sequence: [success]}}\n    - {{name: b, sequence: [running]}}\n  policy: {policy}{extra}\n")
    assert d.tick(cues(0.0)).snapshot.statuses["parallel"] == expected


@pytest.mark.parametrize("decorator,child,expected", [
    ("inverter", "success", "FAILURE"), ("inverter", "failure", "SUCCESS"),
    ("success_is_failure", "success", "FAILURE"), ("success_is_running", "success", "RUNNING"),
    ("failure_is_success", "failure", "SUCCESS"), ("failure_is_running", "failure", "RUNNING"),
    ("running_is_success", "running", "SUCCESS"), ("running_is_failure", "running", "FAILURE"),
    ("pass_through", "failure", "FAILURE"),
])
def test_status_converters(make, decorator, child, expected):
    d = make(f"main:\n  {decorator}: {child}\n")
    assert d.tick(cues(0.0)).snapshot.statuses[decorator] == expected


def test_timeout_on_session_clock(make):
    d = make("main:\n  selector:\n    - timeout: 1s\n      do: {shot: object}\n    - shot: action\n  memory: true\n")
    assert d.tick(cues(0.0)).shot == "object"
    assert d.tick(cues(0.9)).snapshot.statuses["selector.timeout"] == "RUNNING"
    out = d.tick(cues(1.0))
    assert out.snapshot.statuses["selector.timeout"] == "FAILURE"


def test_retry_repeat_oneshot_wait(make):
    d = make("main:\n  retry: 2\n  do: failure\n")
    assert [d.tick(cues(t)).snapshot.statuses["retry"] for t in (0, 1)] == ["RUNNING", "FAILURE"]
    d = make("main:\n  repeat: 2\n  do: success\n")
    assert [d.tick(cues(t)).snapshot.statuses["repeat"] for t in (0, 1)] == ["RUNNING", "SUCCESS"]
    d = make("main:\n  oneshot: {cue: point}\n")
    assert [d.tick(cues(0.0, "point")).snapshot.statuses["oneshot"], d.tick(cues(1.0)).snapshot.statuses["oneshot"]] == ["SUCCESS", "SUCCESS"]
    d = make("main:\n  oneshot: {cue: point}\n  policy: on_completion\n")
    assert [d.tick(cues(0.0)).snapshot.statuses["oneshot"], d.tick(cues(1.0, "point")).snapshot.statuses["oneshot"]] == ["FAILURE", "FAILURE"]
    d = make("main:\n  wait: 0.5s\n")
    assert [d.tick(cues(t)).snapshot.statuses["wait"] for t in (0.0, 0.4, 0.5)] == ["RUNNING", "RUNNING", "SUCCESS"]


def test_eternal_guard(make):
    d = make("main:\n  selector:\n    - eternal_guard: point for 0.2s\n      do: {shot: object, preempt: true}\n    - shot: action\n")
    assert d.tick(cues(0.0, "point")).shot == "action"
    assert d.tick(cues(0.2, "point")).shot == "object"
    out = d.tick(cues(5.0))
    assert out.shot == "action" and out.snapshot.statuses["selector.guard_point"] == "FAILURE"


def test_hold_then_widen(make, library):
    d = make("main:\n  selector:\n    - sequence:\n        - cue: subject_lost\n        - selector: [{timeout: 1s, do: hold}, widen]\n          memory: true\n    - shot: action\n")
    base = d.tick(cues(0.0)).request
    held = d.tick(cues(0.5, "subject_lost", hide=HANDS))
    assert (held.kind, held.shot) == ("hold", "action") and np.allclose(held.request.subject, base.subject)
    wide = d.tick(cues(1.6, "subject_lost", hide=HANDS))
    assert wide.kind == "widen"
    assert wide.request.desired_distance() >= base.desired_distance()
    assert d.tick(cues(2.0, "subject_lost", hide=HANDS)).kind == "widen"   # stays wide
    assert d.tick(cues(3.0)).kind == "action"


def test_subtree_remapping_and_namespaces(make):
    d = make("""
blackboard: {left_seen: false, right_seen: false}
subtrees:
  latch:
    params: {hand: cue, flag: bool, hold: {type: duration, default: 0s}}
    do:
      sequence: [{cue: "{hand}", for: "{hold}"}, {set: {flag: true}}]
main:
  parallel:
    - failure_is_success: {subtree: latch, name: left, hand: point_left, flag: "{left_seen}"}
    - failure_is_success: {subtree: latch, name: right, hand: point_right, flag: "{right_seen}", hold: 1s}
    - shot: action
  policy: success_on_all
  synchronise: false
""")
    out = d.tick(cues(0.0, "point_left", "point_right"))
    assert out.snapshot.blackboard_changes["left_seen"] is True
    assert d.blackboard()["right_seen"] is False            # its hold parameter is 1 s
    out = d.tick(cues(1.0, "point_left", "point_right"))
    assert out.snapshot.blackboard_changes == {"right_seen": True}
    paths = set(out.snapshot.statuses)
    assert "parallel.failure_is_success.left.sequence.hand" in paths
    assert "parallel.failure_is_success_2.right.sequence.hand" in paths
    s = d.tree_structure()
    assert [c["children"][0]["type"] for c in s["children"][:2]] == ["subtree", "subtree"]


def test_import_and_tree_structure(tmp_path, library):
    (tmp_path / "lib.yaml").write_text("subtrees:\n  follow:\n    do: {shot: object}\n")
    (tmp_path / "main.yaml").write_text("import: [lib.yaml]\nmain:\n  selector: [{subtree: follow}, {shot: action}]\n  name: root\n")
    d = Director.load(tmp_path / "main.yaml", library)
    try:
        s = d.tree_structure()
        assert s["name"] == "root" and s["type"] == "selector"
        assert s["children"][0]["type"] == "subtree" and s["children"][0]["children"][0]["label"] == "shot object"
        assert d.tick(cues(0.0)).snapshot.statuses["root.follow.object"] == "RUNNING"
    finally:
        d.close()
