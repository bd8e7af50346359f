"""Export to BehaviorTree.CPP v4 XML and back through py_trees' own parser; show and tick commands."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml

from conftest import require_system
from stargazer.director import behaviours as nodes
from stargazer.director.director import Director, node_type
from stargazer.shots.library import ShotLibrary

ROOT = Path(__file__).resolve().parents[1]
TREES = sorted((ROOT / "trees").glob("*.yaml"))


@pytest.fixture(scope="module")
def library():
    return ShotLibrary.load()


def shape(node, by_type=False):
    kids = [shape(c, by_type) for c in node.children]
    return (node.name, node_type(node) if by_type else type(node).__name__, tuple(kids))


def export(tree: Path, out: Path) -> str:
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "export", str(tree), "--xml", "-o", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return out.read_text()


@pytest.mark.parametrize("tree", [t for t in TREES if t.name != "common.yaml"], ids=lambda p: p.stem)
def test_xml_round_trip(tree, tmp_path, library):
    text = export(tree, tmp_path / "tree.xml")
    root = ET.fromstring(text)
    assert root.tag == "root" and root.get("BTCPP_format") == "4" and root.get("main_tree_to_execute") == "main"
    model = root.find("TreeNodesModel")
    used = {el.tag for bt in root.findall("BehaviorTree") for el in bt.iter()} - {"BehaviorTree", "SubTree"}
    declared = {el.get("ID") for el in model}
    assert used - {"Sequence", "Selector", "Inverter"} <= declared          # Groot2 learns every custom node
    assert {el.get("ID") for el in model.findall("SubTree")} == {bt.get("ID") for bt in root.findall("BehaviorTree")} - {"main"}
    d = Director.load(tree, library)
    try:
        ours = d.root
        loaded = parse_behaviour_tree_xml(str(tmp_path / "tree.xml"), node_registry=nodes.node_registry())
        assert shape(loaded) == shape(ours)
        # the stock parser (py_trees' own Timeout/Parallel, only our leaves registered) gives the same structure
        leaves_only = {cls.__name__: cls for cls in nodes.LEAVES}
        if 'policy="success_on_selected"' not in text and "EternalGuard" not in text:
            stock = parse_behaviour_tree_xml(str(tmp_path / "tree.xml"), node_registry=leaves_only)
            assert shape(stock, by_type=True) == shape(ours, by_type=True)
    finally:
        d.close()


def test_round_trip_of_every_node_type(tmp_path, library):
    src = tmp_path / "all.yaml"
    src.write_text("""
blackboard: {flag: false}
subtrees:
  sub:
    params: {which: shot, wait_for: {type: duration, default: 1s}}
    do:
      sequence: [{wait: "{wait_for}"}, {shot: "{which}"}]
main:
  parallel:
    - selector:
        - sequence: [{cue: point for 1s debounce 0.2s}, {framing: tight}, {angle: high}, reset]
        - eternal_guard: raise_hand
          do: {shot: instructor, preempt: true, dwell: 3s}
        - timeout: 2s
          do: hold
        - retry: 2
          do: widen
        - repeat: 3
          do: success
        - oneshot: {planner: infeasible}
          policy: on_completion
        - inverter: failure
        - success_is_failure: success
        - success_is_running: success
        - failure_is_success: failure
        - failure_is_running: failure
        - running_is_success: running
        - running_is_failure: running
        - pass_through: safe_framing
        - sequence: [{set: {flag: true}}, {check: {flag: true}}]
          memory: true
        - subtree: sub
          which: object
      memory: true
      name: a
    - {name: b, shot: action}
  policy: success_on_selected
  selected: [b]
  synchronise: false
""")
    text = export(src, tmp_path / "all.xml")
    d = Director.load(src, library)
    try:
        loaded = parse_behaviour_tree_xml(str(tmp_path / "all.xml"), node_registry=nodes.node_registry())
        assert shape(loaded) == shape(d.root)
        assert {node_type(n) for n in d.root.iterate()} >= {
            "parallel", "selector", "sequence", "cue", "framing", "angle", "reset", "eternal_guard", "shot", "timeout",
            "hold", "retry", "widen", "repeat", "success", "oneshot", "planner", "inverter", "failure",
            "success_is_failure", "success_is_running", "failure_is_success", "failure_is_running", "running",
            "running_is_success", "running_is_failure", "pass_through", "safe_framing", "set", "check", "wait"}
        assert '<SubTree ID="sub" name="sub" which="object" />' in text
        assert '<BehaviorTree ID="sub" wait_for="1.0">' in text
    finally:
        d.close()


def test_show_unicode_and_dot(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "show", "trees/stargazer.yaml"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "⇉ parallel success_on_all  [director]"
    assert any(l.strip().endswith("shot instructor (preempt)") for l in lines)
    assert any("⧉ subtree pointing" in l for l in lines)
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "show", "trees/stargazer.yaml", "--format", "dot"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.stdout.startswith("digraph tree {") and "shot orbit (preempt)" in proc.stdout and "gaze" in proc.stdout


def test_show_svg(tmp_path):
    require_system("dot", "graphviz")
    out = tmp_path / "tree.svg"
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "show", "trees/stargazer.yaml", "--format", "svg", "-o", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    svg = out.read_text()
    assert "<svg" in svg and "raise_hand for 1s" in svg


def test_tick_command_with_step_and_json(tmp_path):
    cues = tmp_path / "cues.yaml"
    cues.write_text("duration: 1.5s\ncues:\n  - {flag: point_right, from: 0.5s, to: 1s}\n")
    log = tmp_path / "ticks.jsonl"
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "tick", "trees/stargazer.yaml", "--cues", str(cues),
                           "--step", "--json", str(log), "--no-color"], input="\n" * 7, capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    summary = [l for l in proc.stdout.splitlines() if l.startswith("t=")]
    assert len(summary) == 7                                  # one tick per Enter, then end of input
    assert summary[5].startswith("t=  0.50s * object") and "cue: point" in summary[5]
    assert "● shot object (preempt)" in proc.stdout
    assert len(log.read_text().splitlines()) == 7


def test_bad_cue_script_is_located(tmp_path):
    cues = tmp_path / "cues.yaml"
    cues.write_text("cues:\n  - {flag: pointt, from: 1s, to: 2s}\n")
    proc = subprocess.run([sys.executable, "-m", "stargazer", "tree", "tick", "trees/stargazer.yaml", "--cues", str(cues)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"{cues}:2:12: unknown cue 'pointt' (did you mean 'point'?)"
