"""``stargazer tree check``: every malformed example reports its exact message and position."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from stargazer.director.director import check_tree
from stargazer.errors import Problems
from stargazer.shots.library import ShotLibrary

BAD = Path(__file__).parent / "data" / "trees_bad"
ROOT = Path(__file__).resolve().parents[1]

# file stem -> every problem, in order, as "line:col: message"
EXPECTED = {
    'bad_duration': ["2:12: timeout duration: bad duration 'soon' (use seconds like 1.5s or milliseconds like 500ms)"],
    'bad_framing': ["2:45: unknown framing 'closeup' (framings: normal, tight)"],
    'bad_name': ["3:9: bad name 'my.shot' (letters, digits, _ and -; no dots or spaces)"],
    'bad_policy': ["3:11: unknown parallel policy 'success_on_any' (did you mean 'success_on_one'?)"],
    'bad_unit': ["3:12: bad duration unit 'min' in '1.0min' (use s or ms, e.g. 1.5s or 500ms)"],
    'bare_needs_value': ["2:14: 'sequence' needs a value: write 'sequence: ...'"],
    'condition_bad_word': ["3:12: unexpected 'during' in cue condition 'raise_hand during 1s' (expected 'for' or 'debounce')"],
    'cycle': ['6:42: subtree cycle: a -> b -> a'],
    'decorator_key_main': ["3:12: '{patience}' cannot be used here: in the main tree a timeout needs a literal value (decorators are built when the tree loads)"],
    'duplicate_key': ["4:7: duplicate key 'cue'"],
    'duplicate_names': ["5:7: duplicate name 'pick' (first used at line 3:7)"],
    'empty_children': ['2:13: selector has no children'],
    'extra_param': ["4:7: unknown parameter 'fro' for cue (did you mean 'for'?)"],
    'extra_subtree_param': ["9:10: unknown parameter 'speed' for subtree 'follow' (parameters: hand)"],
    'ill_typed_bool': ["4:16: shot preempt: expected true or false, got 'maybe'"],
    'ill_typed_int': ["2:10: retry num_failures: expected a whole number, got 'three'"],
    'import_missing': ["1:10: cannot import 'nowhere.yaml': file not found"],
    'key_type': ["3:9: key '{count}' is an int but shot needs a shot"],
    'malformed_key': ["3:9: malformed key reference '{which' (write '{key}' as the whole value)"],
    'missing_do': ["2:3: timeout needs 'do:' (the child to run)"],
    'missing_main': ["1:1: missing 'main:' (the tree to run) or 'subtrees:' (a library of subtrees)"],
    'missing_subtree_param': ["7:3: subtree 'follow' needs parameter 'hand' (cue)"],
    'negative_duration': ["4:17: cue debounce: duration must not be negative, got '-0.5s'"],
    'not_a_list': ['2:13: sequence: expected a list of children, got a mapping'],
    'oneshot_policy': ["3:11: unknown oneshot policy 'always' (policies: on_success, on_completion)"],
    'param_bad_type': ["3:20: unknown type 'seconds' for parameter 'hold' (types: bool, int, float, str, duration, cue, shot, framing, angle)"],
    'reserved_var': ["1:14: 'framing' is reserved: the director writes it"],
    'retry_zero': ['2:10: retry: expected at least 1'],
    'selected_missing': ["5:14: selected: no child named 'b'"],
    'set_readonly': ["2:21: 'shot' is read-only: use a shot node to change the shot"],
    'set_undeclared': ["3:21: unresolved key '{lockd}': no blackboard variable 'lockd' (did you mean 'locked'?)"],
    'set_wrong_type': ["3:29: set locked: expected true or false, got 'yes please'"],
    'several': ["3:12: unknown cue 'raise_hnd' (did you mean 'raise_hand'?)", "4:13: unknown shot 'objekt' (did you mean 'object'?)", "5:16: timeout duration: bad duration unit 'hour' in '1 hour' (use s or ms, e.g. 1.5s or 500ms)"],
    'subtree_param_bad_cue': ["8:9: unknown cue 'point_middle' (did you mean 'point_left'?)"],
    'subtree_written_literal': ["8:9: subtree 'latch' writes parameter 'flag': pass a blackboard key like '{flag}', not a value"],
    'takes_no_value': ["3:14: reset takes no value (write just 'reset')"],
    'two_types': ["4:7: a node has one type, found 'cue' and 'shot' (put them in a sequence)"],
    'unknown_bare': ["2:14: unknown node type 'resett' (did you mean 'reset'?)"],
    'unknown_cue': ["3:12: unknown cue 'raise_hnd' (did you mean 'raise_hand'?)"],
    'unknown_shot': ["2:9: unknown shot 'objekt' (did you mean 'object'?)"],
    'unknown_subtree': ["5:12: unknown subtree 'folow' (did you mean 'follow'?)"],
    'unknown_top': ["1:1: unknown top-level key 'subtree' (did you mean 'subtrees'?)"],
    'unknown_type': ["2:3: unknown node type 'sequense' (did you mean 'sequence'?)"],
    'unresolved_key_main': ["2:9: unresolved key '{which}': no blackboard variable 'which' (declare it under 'blackboard:')"],
    'unresolved_key_subtree': ["5:24: unresolved key '{hnd}': subtree 'follow' has no parameter 'hnd' (did you mean 'hand'?)"],
    'yaml_syntax': ["3:1: YAML syntax error: expected ',' or ']', but got '<stream end>'"],
}


@pytest.fixture(scope="module")
def library():
    return ShotLibrary.load()


def test_at_least_thirty_examples():
    assert len(EXPECTED) >= 30
    assert sorted(p.stem for p in BAD.glob("*.yaml")) == sorted(EXPECTED)


@pytest.mark.parametrize("stem", sorted(EXPECTED))
def test_malformed_example(stem, library):
    path = BAD / f"{stem}.yaml"
    problems = Problems()
    check_tree(path, library, problems)
    assert problems.lines() == [f"{path}:{line}" for line in EXPECTED[stem]]


def test_bundled_trees_are_clean(library):
    for path in sorted((ROOT / "trees").glob("*.yaml")):
        problems = Problems()
        check_tree(path, library, problems)
        assert problems.lines() == [], path


def test_cli_reports_all_files_in_one_pass_exit_2_no_traceback():
    files = [str(BAD / "several.yaml"), str(BAD / "cycle.yaml"), str(ROOT / "trees" / "stargazer.yaml")]
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "check", *files], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = [l for l in proc.stderr.splitlines() if ": " in l and not l.endswith("problems")]
    assert lines == [f"{files[0]}:{l}" for l in EXPECTED["several"]] + [f"{files[1]}:{l}" for l in EXPECTED["cycle"]]
    assert proc.stderr.splitlines()[-1] == "4 problems"


def test_cli_check_ok(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "check", "trees/stargazer.yaml", "trees/common.yaml"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [
        "trees/stargazer.yaml: ok (26 nodes in main, 3 subtrees, 1 imports)",
        "trees/common.yaml: ok (no main (a subtree library), 3 subtrees, 0 imports)",
    ]


def test_durations_and_conditions():
    from stargazer.director.language import parse_condition, parse_duration

    assert parse_duration("1.5s") == 1.5
    assert parse_duration("1.5 s") == 1.5
    assert parse_duration("250ms") == 0.25
    assert parse_duration(2) == 2.0
    for bad in ("1.0min", "-1s", "soon", True, [1]):
        with pytest.raises(ValueError):
            parse_duration(bad)
    assert parse_condition("raise_hand for 1.0 s") == (False, "raise_hand", 1.0, 0.0)
    assert parse_condition("not point debounce 300ms for 1s") == (True, "point", 1.0, 0.3)
    assert parse_condition("!hand_hidden") == (True, "hand_hidden", 0.0, 0.0)
    with pytest.raises(ValueError, match="'for' given twice"):
        parse_condition("point for 1s for 2s")
