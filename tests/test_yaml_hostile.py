"""Hostile YAML: control bytes, deep nesting and alias bombs are refused with a located
``file:line:col`` message and exit code 2 by every command that reads YAML, and a hot reload of
such a file neither stalls the director's ticks nor replaces the running tree."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from stargazer.cli import main
from stargazer.errors import UserError
from stargazer.yamlsrc import MAX_BYTES, MAX_DEPTH, MAX_NODES, load_yaml, parse_yaml

ROOT = Path(__file__).resolve().parents[1]

BOMB = "\n".join(['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
                 + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 8)]
                 + ["main: *a7", ""])
HOSTILE = {
    "nul": ("main:\n  - sequence:\x00\n", r":2:14: control character U\+0000 \(NUL\)"),
    "bel": ("main:\n  sequence: a\x07b\n", r":2:14: control character U\+0007 \(BEL\)"),
    "sequences": ("main:\n" + "".join("  " * (i + 1) + "- sequence:\n" for i in range(300)) + "  " * 301 + "- shot: action\n",
                  rf":\d+:\d+: nesting deeper than {MAX_DEPTH} levels"),
    "brackets": ("main: " + "[" * 5000 + "]" * 5000 + "\n", rf":1:\d+: nesting deeper than {MAX_DEPTH} levels"),
    "bomb": (BOMB, rf":\d+:\d+: document too large: more than {MAX_NODES} nodes with aliases expanded"),
}


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    out = {}
    for name, (text, _) in HOSTILE.items():
        p = d / f"{name}.yaml"
        p.write_text(text, encoding="utf-8")
        out[name] = p
    return out


@pytest.mark.parametrize("name", list(HOSTILE))
def test_parse_yaml_refuses_with_a_location(name, hostile):
    with pytest.raises(UserError) as err:
        load_yaml(hostile[name])
    assert re.match(re.escape(str(hostile[name])) + HOSTILE[name][1], str(err.value)), str(err.value)


def test_ordinary_anchors_depth_and_size_still_load():
    doc = parse_yaml("base: &b {a: 1, b: [1, 2]}\nuse: [*b, *b]\n")
    assert doc["use"] == [{"a": 1, "b": [1, 2]}] * 2
    parse_yaml("x: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1))
    with pytest.raises(UserError, match="nesting deeper"):
        parse_yaml("x: " + "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1))
    with pytest.raises(UserError, match="too large"):
        parse_yaml("a: '" + "x" * MAX_BYTES + "'")
    with pytest.raises(UserError, match="undefined alias"):
        parse_yaml("a: *nope")


def test_a_file_too_large_is_not_read_whole(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_bytes(b"a: 1\n" * (MAX_BYTES // 4))
    with pytest.raises(UserError, match=rf"{re.escape(str(big))}: file is too large"):
        load_yaml(big)


@pytest.mark.parametrize("name", list(HOSTILE))
def test_the_three_entry_points_exit_2_with_the_location(name, hostile, tmp_path, capsys):
    path = str(hostile[name])
    for argv in (["tree", "check", path], ["run", "--scenario", path, "--out", str(tmp_path / "a")],
                 ["run", "--detectors", path, "--out", str(tmp_path / "b")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert re.search(re.escape(path) + HOSTILE[name][1], err), (argv, err)
        assert "Traceback" not in err


def test_no_traceback_from_the_command_line(hostile):
    p = subprocess.run([sys.executable, "-m", "stargazer", "tree", "check", str(hostile["bomb"])],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr and str(hostile["bomb"]) + ":" in p.stderr


# ----------------------------------------------------------------------------- hot reload
@pytest.fixture
def director(tmp_path):
    from stargazer.director.director import Director
    from stargazer.shots.library import ShotLibrary

    for f in ("stargazer.yaml", "common.yaml"):
        shutil.copy(ROOT / "trees" / f, tmp_path / f)
    d = Director.load(tmp_path / "stargazer.yaml", ShotLibrary.load())
    d.watch()
    yield d
    d.close()


def test_hot_reload_of_a_hostile_file_keeps_the_running_tree(director, tmp_path):
    from stargazer.cues.cueset import Cues

    before = director.tick(Cues(t=0.0)).shot
    for i, name in enumerate(HOSTILE):
        (tmp_path / "stargazer.yaml").write_text(HOSTILE[name][0], encoding="utf-8")
        errors = director.poll_reload(wait=10)
        assert errors and re.match(re.escape(str(tmp_path / "stargazer.yaml")) + HOSTILE[name][1], errors[0]), errors
        assert director.tick(Cues(t=0.1 * (i + 1))).shot == before
    assert director.reloads == 0


def test_a_reload_that_hangs_never_blocks_the_ticks_and_is_given_up(director, tmp_path, monkeypatch):
    from stargazer.cues.cueset import Cues

    release = threading.Event()
    entered = threading.Event()
    real_check = type(director)._check

    def stuck(self, path, shots):  # a parse that does not come back (until the test ends)
        entered.set()
        release.wait(30)
        return real_check(self, path, shots)

    monkeypatch.setattr(type(director), "_check", stuck)
    director.reload_timeout_s = 0.3
    tree = tmp_path / "stargazer.yaml"
    tree.write_text(tree.read_text() + "\n")
    try:
        assert director.poll_reload() is None        # started off-thread; this call did not wait
        assert entered.wait(10)
        ticks = 0
        while director.poll_reload() is None:          # the ticks go on meanwhile
            director.tick(Cues(t=ticks / 30))
            ticks += 1
            entered.wait(0.01)
        errors = director.last_reload_errors
        assert ticks > 0 and len(errors) == 1 and "reload gave up after 0.3 s" in errors[0]
        assert director.reloads == 0
    finally:
        release.set()
    monkeypatch.undo()
    tree.write_text(tree.read_text() + "\n")
    assert director.poll_reload(wait=10) == [] and director.reloads == 1
