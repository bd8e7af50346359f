"""The camera monitor on a real session (SESSION-CORE's run loop, PyBullet, the real director
and planner) in headless Chromium: statuses and frames arrive live, and pause, step one tick
and inject a cue act on the running session."""

from __future__ import annotations

import tempfile
import threading

import pytest

from conftest import require_system
from stargazer.session.monitor.server import MonitorServer

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ACTION = "director.shots.action"
RAISE = "director.shots.sequence.raise_hand"


@pytest.mark.slow
def test_monitor_drives_a_real_session(tmp_path):
    chromium = require_system("chromium", "chromium")
    from playwright.sync_api import sync_playwright

    from stargazer.session.outputs.log import read_topics
    from stargazer.session import SessionConfig, build_session

    cfg = SessionConfig(out=tmp_path, scenario_name="smoke", realtime=True, video=False, overlay=False,
                        timeline=False, progress=False, duration=5.0, size=(160, 90), fps=10.0)
    mon = MonitorServer(port=0).start()
    result = {}
    session = build_session(cfg, monitor=mon)
    runner = threading.Thread(target=lambda: result.setdefault("r", session.run()), daemon=True)
    try:
        with tempfile.TemporaryDirectory(prefix="sg-chromium-") as profile, sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(profile, executable_path=chromium, args=ARGS, headless=True)
            page = ctx.new_page()
            errors = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            runner.start()
            page.goto(mon.url)

            def wait_status(path, want, timeout=15000):
                page.wait_for_function(f"""() => {{
                    const n = document.querySelector('#tree g.node[data-path="{path}"]');
                    return n && n.dataset.status === '{want}'; }}""", timeout=timeout)

            wait_status(ACTION, "RUNNING")
            assert page.get_attribute("#shot-icon", "data-kind") == "action"
            page.wait_for_function("document.getElementById('frame').naturalWidth === 160", timeout=15000)
            # pause, then step exactly one director tick
            page.click("#btn-pause")
            page.wait_for_function("document.getElementById('btn-pause').textContent === 'Resume'")
            page.wait_for_timeout(600)
            ticks = int(page.get_attribute("body", "data-ticks"))
            page.wait_for_timeout(400)
            assert int(page.get_attribute("body", "data-ticks")) == ticks  # paused: no ticks arrive
            page.click("#btn-step")
            page.wait_for_function(f"+document.body.dataset.ticks === {ticks + 1}")
            page.wait_for_timeout(400)
            assert int(page.get_attribute("body", "data-ticks")) == ticks + 1
            # inject a raised hand for 2.5 s and resume: the tree's raise_hand cue holds and the
            # director cuts to the instructor shot
            page.select_option("#inject-cue", "raise_hand")
            page.fill("#inject-duration", "2.5")
            page.click("#btn-inject")
            page.click("#btn-pause")  # Resume
            wait_status(RAISE, "SUCCESS")
            page.wait_for_function("document.getElementById('shot-icon').dataset.kind === 'instructor'", timeout=15000)
            page.wait_for_function("document.getElementById('events').textContent.includes('cue raise_hand injected')")
            assert "raise_hand" in page.get_attribute("#cue-strip", "data-cues")
            ctx.close()
            assert errors == [], errors
        runner.join(60)
        assert not runner.is_alive() and result["r"].completed
    finally:
        session._interrupted = True
        runner.join(10) if runner.is_alive() else None
        mon.stop()
    log = read_topics(tmp_path / "session.mcap", ["/session/event", "/director/shot"])
    assert any(e["kind"] == "inject" for e in log["/session/event"])
    assert "instructor" in [m["kind"] for m in log["/director/shot"]]
