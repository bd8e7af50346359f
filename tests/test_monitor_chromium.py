"""The camera monitor in real headless Chromium (Debian's, through Playwright).

A small session loop drives the page: the real director (default tree ``trees/stargazer.yaml``
and the shipped shots) ticked at 20 Hz on cues from a fixed instructor pose, frames published
as RGB arrays, and the monitor's controls applied the way the session applies them (pause,
step n ticks, inject a cue for a duration, reload).
"""

from __future__ import annotations

import os
import tempfile
import threading
import time

import numpy as np
import pytest

from conftest import ROOT, require_system, wait_for
from stargazer.session.monitor.server import MonitorServer

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

SCREENSHOT = os.environ.get("STARGAZER_MONITOR_SCREENSHOT")  # set to a .png path to look at the page
ACTION = "director.shots.action"
OBJECT = "director.shots.pointing.sequence.selector.object"
POINT_CUE = "director.shots.pointing.sequence.point"

POSE_POINTS = {"head": [1.7, 0, 0.5], "eyes": [1.7, 0, 0.48], "torso": [1.75, 0, 0.3], "hands_mid": [1.3, 0, 0.1],
               "fingertip_left": [1.3, -0.15, 0.1], "fingertip_right": [1.25, 0.15, 0.1], "fingertip_mid": [1.3, 0, 0.1],
               "pointing_tip": [1.25, 0.15, 0.1], "pointing_focus": [1.2, 0.2, 0.05]}
POSE_VALUES = {"hands_spread": 0.15, "torso_normal": np.array([-1.0, 0.0]), "pointing_side": "right"}


class MiniSession(threading.Thread):
    """The director on a steady pose; injected cue flags come from the monitor."""

    def __init__(self, mon: MonitorServer, rate: float = 20.0):
        super().__init__(daemon=True)
        from stargazer.director.director import Director
        from stargazer.shots.library import ShotLibrary

        self.mon, self.dt = mon, 1.0 / rate
        self.director = Director.load(str(ROOT / "trees" / "stargazer.yaml"), ShotLibrary.load())
        self.points = {k: np.asarray(v, float) for k, v in POSE_POINTS.items()}
        self.t, self.ticks, self.paused, self.steps = 0.0, 0, False, 0
        self.injected: dict[str, float] = {}
        self.reloads = 0
        self.stop_flag = threading.Event()

    def apply_controls(self):
        for c in self.mon.controls():
            if c.kind == "pause":
                self.paused = True
            elif c.kind == "resume":
                self.paused = False
            elif c.kind == "step":
                self.paused, self.steps = True, self.steps + c.n
            elif c.kind == "inject":
                self.injected[c.cue] = self.t + c.duration
            elif c.kind == "reload":
                self.reloads += 1
                self.director.reload()
                self.mon.publish("tree", self.director.tree_structure())
                self.mon.publish("event", {"t": self.t, "kind": "reload", "message": "tree reloaded (monitor)"})

    def run(self):
        from stargazer.cues.cueset import Cues

        self.mon.publish("tree", self.director.tree_structure())
        shot = None
        while not self.stop_flag.is_set():
            self.apply_controls()
            if self.paused and not self.steps:
                time.sleep(0.02)
                continue
            if self.steps:
                self.steps -= 1
            flags = {"hands_visible": True, "head_visible": True}
            flags.update({k: self.t < until for k, until in self.injected.items()})
            if flags.get("point_right") or flags.get("point_left"):
                flags["point"] = True
            cues = Cues(t=self.t, flags=flags, points=self.points, values=POSE_VALUES)
            out = self.director.tick(cues)
            self.ticks += 1
            snap = out.snapshot.to_dict()
            snap["blackboard_changes"]["ticks"] = self.ticks
            self.mon.publish("tick", snap)
            self.mon.publish("cues", cues.to_dict())
            if out.shot != shot:
                shot = out.shot
                self.mon.publish("shot", {"t": self.t, "shot": out.shot, "kind": out.kind, "cue": out.cue,
                                          "modifiers": {"framing": out.modifiers.framing, "angle": out.modifiers.angle},
                                          "movement": "track"})
            if self.ticks % 2 == 0:
                img = np.zeros((90, 160, 3), np.uint8)
                img[:, : (self.ticks * 4) % 160] = (60, 120, 200)
                self.mon.publish("frame", img)
            self.t += self.dt
            time.sleep(self.dt)


@pytest.fixture(scope="module")
def browser():
    chromium = require_system("chromium", "chromium")
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="sg-chromium-") as profile, sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=chromium, args=ARGS, headless=True,
                                                    viewport={"width": 1280, "height": 900})
        yield ctx
        ctx.close()


@pytest.fixture
def live(browser):
    mon = MonitorServer(port=0).start()
    sess = MiniSession(mon)
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    sess.start()
    page.goto(mon.url)
    yield mon, sess, page
    sess.stop_flag.set()
    sess.join(2)
    page.close()
    mon.stop()
    assert errors == [], errors


BB_TICKS = "+(document.querySelector('#blackboard tr[data-key=\"ticks\"] td:last-child') || {}).textContent"


def count_nodes(tree):
    return 1 + sum(count_nodes(c) for c in tree.get("children", []))


def wait_status(page, path, want, timeout=5000):
    page.wait_for_function(f"""() => {{
        const n = document.querySelector('#tree g.node[data-path="{path}"]');
        return n && n.dataset.status === '{want}'; }}""", timeout=timeout)


def status(page, path):
    return page.get_attribute(f'#tree g.node[data-path="{path}"]', "data-status")


def test_page_loads_and_statuses_update_live(live):
    mon, sess, page = live
    assert page.title() == "Stargazer camera monitor"
    page.wait_for_selector(f'#tree g.node[data-path="{POINT_CUE}"]')
    n_nodes = page.locator("#tree g.node").count()
    assert n_nodes == count_nodes(sess.director.tree_structure()) > 30
    page.wait_for_function("document.getElementById('conn').textContent === 'live'")
    wait_status(page, ACTION, "RUNNING")
    assert status(page, POINT_CUE) == "FAILURE"
    assert status(page, OBJECT) == "INVALID"  # not ticked while the selector stops at an earlier child
    assert "shot action" in page.text_content(f'#tree g.node[data-path="{ACTION}"]')
    # the tick counter and clock keep moving while the session runs
    n0 = int(page.get_attribute("body", "data-ticks"))
    page.wait_for_function(f"+document.body.dataset.ticks >= {n0 + 5}")
    assert page.text_content("#clock").startswith("t = ")
    # camera preview, shot widget, pointing dots, blackboard
    page.wait_for_function("document.getElementById('frame').naturalWidth === 160")
    assert page.get_attribute("#shot-icon", "data-kind") == "action"
    assert page.text_content("#shot-name") == "action"
    assert "off" in page.get_attribute("#point-right", "class")
    assert page.text_content("#framing") == "NORMAL" and page.text_content("#movement") == "TRACK"
    page.wait_for_selector('#blackboard tr[data-key="ticks"]')
    page.wait_for_selector('#blackboard tr[data-key="shot"]')


def test_inject_cue_changes_the_tree_and_widgets(live):
    mon, sess, page = live
    page.wait_for_selector(f'#tree g.node[data-path="{OBJECT}"]')
    page.select_option("#inject-cue", "point_right")
    page.fill("#inject-duration", "1.5")
    page.click("#btn-inject")
    page.wait_for_function("document.getElementById('control-status').textContent.includes('point_right for 1.5 s')")
    wait_status(page, OBJECT, "RUNNING")
    wait_status(page, POINT_CUE, "SUCCESS")
    assert sess.injected.get("point_right") is not None
    page.wait_for_function("document.getElementById('point-right').classList.contains('on')")
    page.wait_for_function("document.getElementById('shot-icon').dataset.kind === 'object'")
    page.wait_for_function("document.getElementById('cue-strip').dataset.cues.includes('point_right')")
    # after 1.5 s of session time the cue ends and the default shot comes back
    wait_status(page, ACTION, "RUNNING")
    assert status(page, OBJECT) == "INVALID"
    # a bad duration is refused with a message and nothing is queued
    page.fill("#inject-duration", "0")
    before = dict(sess.injected)
    page.click("#btn-inject")
    page.wait_for_function("document.getElementById('control-status').classList.contains('error')")
    assert "duration must be in" in page.text_content("#control-status")
    time.sleep(0.2)
    assert sess.injected == before


def test_pause_and_step_one_tick(live):
    mon, sess, page = live
    page.wait_for_function("+document.body.dataset.ticks > 3")
    page.click("#btn-pause")
    page.wait_for_function("document.getElementById('btn-pause').textContent === 'Resume'")
    assert page.is_visible("#paused")
    deadline = time.time() + 3
    while not sess.paused and time.time() < deadline:
        time.sleep(0.02)
    assert sess.paused
    time.sleep(0.2)
    ticks = sess.ticks
    page.wait_for_function(f"{BB_TICKS} === {ticks}")  # the page shows the session's own tick count
    time.sleep(0.3)
    assert sess.ticks == ticks  # paused: no ticks
    page.click("#btn-step")
    page.wait_for_function(f"{BB_TICKS} === {ticks + 1}")
    time.sleep(0.3)
    assert sess.ticks == ticks + 1  # exactly one tick, then paused again
    page.keyboard.press("s")  # the keyboard shortcut steps too
    page.wait_for_function(f"{BB_TICKS} === {ticks + 2}")
    page.click("#btn-pause")  # now "Resume"
    page.wait_for_function(f"{BB_TICKS} > {ticks + 5}")
    assert not sess.paused
    # reload: the session re-reads the tree and the page redraws it and logs the event
    page.click("#btn-reload")
    page.wait_for_function("document.getElementById('events').textContent.includes('tree reloaded (monitor)')")
    assert sess.reloads == 1
    wait_status(page, ACTION, "RUNNING")
    if SCREENSHOT:
        page.screenshot(path=SCREENSHOT, full_page=True)


def test_buttons_send_the_right_controls(browser):
    """Without a session draining them, the page's buttons queue exactly these Control objects."""
    mon = MonitorServer(port=0).start()
    page = browser.new_page()
    try:
        page.goto(mon.url)
        page.wait_for_function("document.getElementById('conn').textContent === 'live'")
        page.click("#btn-step")
        page.wait_for_function("document.getElementById('control-status').textContent.includes('step')")
        page.select_option("#inject-cue", "raise_hand")
        page.fill("#inject-duration", "2.5")
        page.click("#btn-inject")
        page.wait_for_function("document.getElementById('control-status').textContent.includes('raise_hand')")
        page.click("#btn-reload")
        page.wait_for_function("document.getElementById('control-status').textContent.includes('reload')")
        page.click("#btn-pause")  # step already paused the page, so this button now says Resume
        page.wait_for_function("document.getElementById('control-status').textContent.includes('resume')")
        got = [(c.kind, c.cue, c.duration, c.n) for c in mon.controls()]
        assert got == [("step", None, None, 1), ("inject", "raise_hand", 2.5, 1), ("reload", None, None, 1),
                       ("resume", None, None, 1)]
        # the reload's result shows up in the event list
        mon.publish("event", {"t": 2.0, "kind": "reload", "message": "tree reloaded (monitor)"})
        page.wait_for_function("document.getElementById('events').textContent.includes('tree reloaded')")
    finally:
        page.close()
        mon.stop()


def test_camera_only_view_for_the_instructor(live):
    mon, sess, page = live
    page.goto(mon.url + "?view=camera")
    page.wait_for_function("document.getElementById('frame').naturalWidth === 160")
    assert page.is_visible("#frame") and page.is_visible("#point-left") and page.is_visible("#shot-icon")
    assert not page.is_visible("#tree") and not page.is_visible("#btn-step") and not page.is_visible("header")
    box = page.locator("#camera").bounding_box()
    assert box["width"] >= 1270 and box["height"] >= 890  # fills the 1280x900 window


def test_a_monitor_with_a_token_works_from_its_printed_link_only(browser):
    """The link the monitor prints logs the page in (a cookie); the same page without it gets 401."""
    mon = MonitorServer(port=0, token="chromium-token-0123456789").start()
    sess = MiniSession(mon)
    page = browser.new_page()
    try:
        sess.start()
        assert page.goto(mon.url).status == 401
        assert page.goto(mon.login_url).status == 200
        page.wait_for_function("document.getElementById('conn').textContent === 'live'")  # SSE with the cookie
        page.wait_for_function("document.getElementById('frame').naturalWidth === 160")  # frame.jpg too
        wait_status(page, ACTION, "RUNNING")
        page.click("#btn-pause")  # and its controls
        assert wait_for(lambda: sess.paused, 5.0), "the page's pause did not reach the session"
        assert mon.refused["unauthorized"] >= 1 and mon.refused["forbidden"] == 0  # (the browser also asks for /favicon.ico)
    finally:
        sess.stop_flag.set()
        sess.join(2)
        page.close()
        mon.stop()
