"""Hot reload inside a live session: the user edits the tree file while a take runs (in a thread).

A valid edit (the default shot becomes over-the-shoulder) swaps in at a tick boundary and keeps
the blackboard (the tight framing asked for by speech before the edit); a broken edit (a YAML
error) is reported with file:line:col and the new running tree goes on.  The take never stops.
"""

from __future__ import annotations

import os
import re
import threading
import time

import pytest

from conftest import copy_default_tree

pytestmark = pytest.mark.slow


def _save(path, text):
    """Like an editor: write a temporary file and rename it over the tree (never a half-written file)."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _wait_session_time(session, t, thread, timeout=120.0):
    deadline = time.monotonic() + timeout
    while session.t_now < t:
        assert thread.is_alive(), "the take ended early"
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)
    return session.t_now


def test_edits_while_the_take_runs(tmp_path):
    from stargazer.session import SessionConfig, build_session
    from stargazer.session.inputs import ScenarioSource

    tree = copy_default_tree(tmp_path)
    original = tree.read_text()
    assert original.count("        - shot: action\n") == 1
    swapped = original.replace("        - shot: action\n", "        - shot: over-the-shoulder\n")
    broken = swapped.replace("main:\n", "main:\n  - this is: [not valid\n", 1)

    duration = 10.0
    cfg = SessionConfig(tree=str(tree), out=tmp_path / "out", video=False, timeline=False, progress=False,
                        scenario_name="smoke", duration=duration)
    session = build_session(cfg, source=ScenarioSource("smoke"))
    box = {}
    thread = threading.Thread(target=lambda: box.setdefault("result", session.run()), daemon=True)
    thread.start()
    # smoke asks for a closer look (tight framing) at ~4.2 s, points 5.5-8.7 s, then works again
    t_valid = _wait_session_time(session, 4.8, thread)
    _save(tree, swapped)
    t_broken = _wait_session_time(session, 6.5, thread)
    _save(tree, broken)
    thread.join(180)
    assert not thread.is_alive()
    result = box["result"]
    assert result.completed

    # one event per edit, noticed within a few ticks (poll every 8 ticks = 0.27 s)
    reloads = [e for e in result.events if e["kind"] in ("reload", "reload_error")]
    assert [e["kind"] for e in reloads] == ["reload", "reload_error"], reloads
    t_reload, t_error = reloads[0]["t"], reloads[1]["t"]
    assert t_valid <= t_reload <= t_valid + 0.5 and t_broken <= t_error <= t_broken + 0.5
    assert re.search(r"stargazer\.yaml:\d+:\d+: ", reloads[1]["message"]), reloads[1]["message"]

    # the take went on: every director tick of the whole duration, no stop, no exception
    ticks = [c["t"] for c in result.records["/cues"]]
    assert len(ticks) == pytest.approx(duration * 30, abs=2) and ticks[-1] > duration - 0.1
    assert result.metrics["recoveries"] == 0 and result.metrics["exceptions_caught"] == 0
    assert sum(result.metrics["limits"].values()) == 0

    # the director used the old tree before the valid edit and the new one after it (also after
    # the broken edit, which kept the running tree)
    shots = [(d["t"], d["shot"], d["modifiers"]["framing"]) for d in result.records["/director/shot"]]
    before = {s for t, s, _ in shots if t < t_reload}
    after = [(t, s, f) for t, s, f in shots if t >= t_reload]
    assert "action" in before and "over-the-shoulder" not in before, shots
    assert "action" not in {s for _, s, _ in after}, shots
    assert any(s == "over-the-shoulder" and t > t_error for t, s, _ in after), shots  # back from pointing at ~8.8 s
    # the blackboard carried over: tight framing was asked for before the edit and still holds after it
    tight_at = next(t for t, _, f in shots if f == "tight")
    assert tight_at < t_valid
    assert [f for t, s, f in after if s == "over-the-shoulder"] and \
        all(f == "tight" for t, s, f in after if s == "over-the-shoulder"), shots
    bb = session.director.blackboard()
    assert bb["framing"] == "tight" and bb["shot"] == "over-the-shoulder", bb
