"""The director's fast paths decide exactly what py_trees' own code paths decide.

Leaves skip py_trees' eager debug formatting unless py_trees logs at DEBUG level, cache their
constant ports and read blackboard-bound ports without the client's per-call checks.  These
tests tick the same trees both ways and compare every tick.
"""

from __future__ import annotations

import re
from pathlib import Path

import py_trees
import pytest
from py_trees.ports import NoDataAvailable

from stargazer.cues.cueset import Cues
from stargazer.director.cuescript import CueScript
from stargazer.director.director import Director
from stargazer.director.behaviours import Cue, Planner, _Leaf
from stargazer.shots.library import ShotLibrary

ROOT = Path(__file__).resolve().parents[1]
TOUR = ROOT / "tests" / "data" / "cues" / "tour.yaml"
#: py_trees' Timeout reports its remaining wall-clock time, which differs run to run
_REMAINING = re.compile(r"\[remaining: [0-9.e-]+s\]")


@pytest.fixture(scope="module")
def library():
    return ShotLibrary.load()


def _ticks(tree: Path, library, rate: float = 5.0):
    script = CueScript.load(TOUR)
    d = Director.load(tree, library)
    out = []
    try:
        for i in range(int(script.duration * rate)):
            t = i / rate
            o = d.tick(script.cues_at(t), script.feedback_at(t))
            out.append((o.shot, o.kind, o.modifiers, o.cue, o.treatment, o.changed,
                        o.snapshot.to_dict(), {n.name: _REMAINING.sub("", n.feedback_message) for n in d.root.iterate()}))
    finally:
        d.close()
    return out


@pytest.mark.parametrize("tree", ["stargazer.yaml", "object-lock.yaml"])
def test_fast_tick_equals_py_trees_tick(tree, library, monkeypatch, capsys):
    fast = _ticks(ROOT / "trees" / tree, library)
    # the reference: at DEBUG level the leaves run py_trees' own Behaviour.tick/stop unchanged,
    # conditions re-read their ports every tick and bound ports go through get_input
    monkeypatch.setattr(py_trees.logging, "level", py_trees.logging.Level.DEBUG)
    for cls in (Cue, Planner):
        monkeypatch.setattr(cls, "_make_plan", lambda self: False)
    monkeypatch.setattr(_Leaf, "_read_bound", lambda self, name: self.get_input(name))
    reference = _ticks(ROOT / "trees" / tree, library)
    capsys.readouterr()
    assert len(fast) == len(reference) > 100
    for i, (a, b) in enumerate(zip(fast, reference)):
        assert a == b, f"tick {i} differs"
    assert len({f[0] for f in fast}) >= 3  # the tour exercises several shots


def _get_input_or_error(node, port):
    try:
        return ("value", node.get_input(port))
    except NoDataAvailable:
        return ("value", None)
    except Exception as e:  # noqa: BLE001 - compared by type
        return ("error", type(e))


def _read_bound_or_error(node, port):
    try:
        return ("value", node._read_bound(port))
    except NoDataAvailable:
        return ("value", None)
    except Exception as e:  # noqa: BLE001
        return ("error", type(e))


def test_bound_port_reads_equal_get_input(library):
    d = Director.load(ROOT / "trees" / "stargazer.yaml", library)
    try:
        d.tick(Cues(t=0.0, flags={}, points={}, values={}))
        storage = py_trees.blackboard.Blackboard.storage
        checked = 0
        for node in d.root.iterate():
            if not isinstance(node, _Leaf):
                continue
            for port in node.input_ports():
                key = node._get_blackboard_key(port)
                if "__const" in key:
                    continue
                saved = storage.get(key, KeyError)
                try:
                    # present, of the wrong type, None and absent: both paths agree each time
                    for value in (True, "true", 3, 2.5, [1], None, KeyError):
                        if value is KeyError:
                            storage.pop(key, None)
                        else:
                            storage[key] = value
                        assert _read_bound_or_error(node, port) == _get_input_or_error(node, port), (node.name, port, value)
                        checked += 1
                finally:
                    if saved is KeyError:
                        storage.pop(key, None)
                    else:
                        storage[key] = saved
        assert checked >= 7  # the default tree's check_presenting reads {presenting}
    finally:
        d.close()
