"""The session obeys the web monitor's controls: pause, step, inject a cue, resume (over real HTTP)."""

from __future__ import annotations

import threading
import time

import httpx
import pytest

from stargazer.session.outputs.log import read_topics

pytestmark = pytest.mark.slow


def _wait(cond, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError("timed out")


def test_pause_step_inject_resume(tmp_path):
    from stargazer.session import resolve_tree
    from stargazer.session.monitor.server import MonitorServer
    from stargazer.session import SessionConfig, build_session
    from stargazer.session.inputs import ScenarioSource

    mon = MonitorServer(port=0).start()
    client = httpx.Client(base_url=mon.url, headers={"Content-Type": "application/json"})
    try:
        post = lambda body: client.post("/control", json=body)  # noqa: E731
        assert post({"kind": "pause"}).status_code == 200  # paused before the first tick
        cfg = SessionConfig(tree=str(resolve_tree("trees/stargazer.yaml")), out=tmp_path, video=False, timeline=False,
                            progress=False, scenario_name="smoke", duration=6.0)
        session = build_session(cfg, source=ScenarioSource("smoke"), monitor=mon)
        box = {}
        thread = threading.Thread(target=lambda: box.setdefault("result", session.run()), daemon=True)
        thread.start()

        tick_t = lambda: client.get("/state").json().get("tick_t")  # noqa: E731
        time.sleep(1.0)
        assert session.t_now == 0.0  # paused: the session clock does not move
        assert post({"kind": "step", "n": 3}).status_code == 200
        _wait(lambda: session.t_now > 0.05)
        time.sleep(0.5)
        assert abs(session.t_now - 3 / 30) < 0.02  # three director ticks, then paused again
        assert post({"kind": "inject", "cue": "raise_hand", "duration": 2.0}).status_code == 200
        assert post({"kind": "resume"}).status_code == 200
        thread.join(120)
        assert not thread.is_alive() and box["result"].completed
        assert tick_t() is not None
    finally:
        client.close()
        mon.stop()

    rec = read_topics(tmp_path / "session.mcap")
    inject = [e for e in rec["/session/event"] if e["kind"] == "inject"]
    assert len(inject) == 1 and "raise_hand" in inject[0]["message"]
    t_inj = inject[0]["t"]
    held = [c["t"] for c in rec["/cues"] if c["flags"].get("raise_hand") and t_inj <= c["t"] <= t_inj + 2.0]
    assert held and held[-1] - held[0] >= 1.9  # held true for the injected 2 s
    # the default tree answers a raised hand held 1 s with the instructor shot
    shots = [(d["t"], d["kind"]) for d in rec["/director/shot"]]
    assert any(k == "instructor" and t_inj + 0.9 <= t <= t_inj + 1.5 for t, k in shots), shots


def test_hot_reload_mid_take_and_a_broken_edit_never_stops_it(tmp_path):
    """The tree file is edited while the take runs: a broken edit is reported and the running
    tree goes on; the fixed edit swaps in at a tick boundary."""
    from stargazer.session.faults.injectors import _Wrap
    from stargazer.session import SessionConfig, build_session
    from stargazer.session.inputs import ScenarioSource
    from conftest import copy_default_tree

    tree = copy_default_tree(tmp_path)
    good = tree.read_text()

    class Editor(_Wrap):  # the user saving the file at set session times
        edits = [(2.0, good.replace("main:", "main:\n  - this is: [not valid")), (4.0, good + "\n# edited\n")]

        def poll(self, t):
            while self.edits and t >= self.edits[0][0]:
                tree.write_text(self.edits.pop(0)[1])
            return self.inner.poll(t)

    cfg = SessionConfig(tree=str(tree), out=tmp_path / "out", video=False, timeline=False, progress=False,
                        scenario_name="smoke", duration=7.0)
    session = build_session(cfg, source=Editor(ScenarioSource("smoke")))
    result = session.run()
    assert result.completed
    kinds = [(e["t"], e["kind"]) for e in result.events if e["kind"] in ("reload", "reload_error")]
    assert [k for _, k in kinds] == ["reload_error", "reload"], kinds
    assert 2.0 <= kinds[0][0] <= 2.5 and 4.0 <= kinds[1][0] <= 4.5  # noticed within a few ticks
    err = next(e for e in result.events if e["kind"] == "reload_error")
    assert "stargazer.yaml:" in err["message"]  # located: file:line:col
    ticks = [c["t"] for c in result.records["/cues"]]
    assert len(ticks) == pytest.approx(7.0 * 30, abs=2)  # the director never stopped ticking
    assert sum(result.metrics["limits"].values()) == 0 and result.metrics["recoveries"] == 0
