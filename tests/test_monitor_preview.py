"""The monitor node's own camera preview: a local workcell posed from the bus, or a real camera."""

from __future__ import annotations

import contextlib
import threading

import cv2
import httpx
import numpy as np
import pytest

from conftest import wait_for
from stargazer.robot.kinematics import NEUTRAL_Q
from stargazer.session.nodes import BusMonitor, MonitorNode
from stargazer.session.monitor.preview import Preview
from stargazer.session.nodes.transport import LocalBus
from stargazer.sim.instructor import SimulatedInstructor
from stargazer.sim.scenario import Scenario

SIZE = (320, 180)


def corr(a, b):
    a = a.astype(float).ravel() - a.mean()
    b = b.astype(float).ravel() - b.mean()
    return float(a @ b / np.sqrt((a @ a) * (b @ b)))


@pytest.fixture(scope="module")
def pose():
    return SimulatedInstructor(Scenario.load("smoke")).truth(3.0)


def test_sim_preview_draws_the_robot_camera_and_zooms_like_a_centre_crop(pose):
    clock = [0.0]
    p = Preview(size=SIZE, clock=lambda: clock[0])
    try:
        assert p.render() is None  # no joints yet: nothing to draw
        q = np.array(NEUTRAL_Q, float)
        p.robot(q)
        p.instructor(pose.to_dict())
        wide = p.render()
        assert wide.shape == (SIZE[1], SIZE[0], 3) and p.renderer in ("egl", "tiny") and wide.std() > 20
        assert p.render() is None  # nothing changed: no new frame
        # the shot's 2x zoom, once eased: the picture is the centre of the 1x one, magnified
        p.zoom(2.0)
        clock[0] += 0.1
        easing = p.render()
        clock[0] += 5.0
        tight = p.render()
        h, w = wide.shape[:2]
        centre = cv2.resize(wide[h // 4: 3 * h // 4, w // 4: 3 * w // 4], (w, h))
        assert corr(tight, centre) > 0.95 and corr(tight, wide) < 0.6
        assert corr(easing, centre) < corr(tight, centre)  # 0.1 s in, still on its way
        # the arm turns: the view follows it
        q2 = q.copy()
        q2[0] += 0.3
        p.robot(q2)
        assert corr(p.render(), tight) < 0.5
        p.robot(q)
        assert np.array_equal(p.render(), tight)  # back where it was: the same picture
        for bad in (lambda: p.robot([0.0, 1.0]), lambda: p.robot([np.nan] * 7), lambda: p.zoom(-1.0)):
            with pytest.raises(ValueError):
                bad()
        assert p.frames == 5  # one per picture drawn; the Nones are not frames
    finally:
        p.close()


def test_camera_preview_shows_the_camera_cropped_by_the_zoom(tmp_path):
    from test_robot_camera_capture import make_video, red_width

    path = make_video(tmp_path / "take.avi", n=30, size=SIZE)
    clock = [0.0]
    p = Preview(size=SIZE, camera=str(path), clock=lambda: clock[0])
    try:
        first = p.render()
        assert p.kind == "camera" and p.renderer == "camera" and first.shape == (SIZE[1], SIZE[0], 3)
        w1, _ = red_width(first)
        p.zoom(2.0)
        for _ in range(25):  # one second of frames: the camera's eased zoom has arrived
            clock[0] += 0.04
            last = p.render()
        w2, _ = red_width(last)
        assert 1.6 < w2 / w1 < 2.4, (w1, w2)
    finally:
        p.close()


@contextlib.contextmanager
def running_monitor_node():
    """(bus, node, heartbeats) with the node's loop and preview running in a thread."""
    bus = LocalBus()
    node = MonitorNode(bus, quiet=True, preview_fps=20.0, size=SIZE)
    stop = threading.Event()
    th = threading.Thread(target=node.run, args=(stop,), daemon=True)
    beats = []
    bus.subscribe("heartbeat", lambda t, m: beats.append(m))
    th.start()
    try:
        assert wait_for(lambda: node._started, 20)
        yield bus, node, beats
    finally:
        stop.set()
        th.join(10)
    assert not th.is_alive()


def test_monitor_node_serves_a_preview_from_robot_state_instructor_and_plan(pose):
    with running_monitor_node() as (bus, node, beats):
        url = node.server.url
        assert httpx.get(url + "frame.jpg").status_code == 204  # nothing on the bus yet
        q = np.array(NEUTRAL_Q, float)
        bus.publish("robot/state", {"t": 0.0, "q": q.tolist(), "dq": [0.0] * 7, "stopped": False})
        bus.publish("instructor", {**pose.to_dict(), "seq": 1})
        bus.publish("shot", {"t": 0.0, "shot": "follow_hands", "kind": "action",
                             "modifiers": {"framing": "tight", "angle": "standard"}, "movement": "track"})
        bus.publish("plan", {"t": 0.0, "seq": 1, "q": q.tolist(), "dq": [0.0] * 7, "dt": 0.1, "zoom": 2.0})
        assert wait_for(lambda: node.preview.frames >= 1 and abs(node.preview._zoom - 2.0) < 1e-3, 20)
        assert wait_for(lambda: httpx.get(url + "frame.jpg").status_code == 200, 20)
        jpg = httpx.get(url + "frame.jpg").content
        img = cv2.imdecode(np.frombuffer(jpg, np.uint8), cv2.IMREAD_COLOR)
        assert img.shape == (SIZE[1], SIZE[0], 3) and img.std() > 20
        assert node.server.state()["frame_index"] >= 1
        # a malformed robot state is counted and dropped; the preview goes on
        bus.publish("robot/state", {"t": 0.1, "q": [1.0, 2.0]})
        bus.publish("robot/state", {"t": 0.1})
        assert node.stats["dropped_malformed"] == 2
        n = node.preview.frames
        q[0] += 0.2
        bus.publish("robot/state", {"t": 0.2, "q": q.tolist(), "dq": [0.0] * 7, "stopped": False})
        assert wait_for(lambda: node.preview.frames > n, 20)
        assert wait_for(lambda: any(b.get("preview") == "sim" and b.get("preview_frames", 0) >= 2 for b in beats), 20)


def test_without_a_robot_node_the_plans_pose_the_preview_and_robot_state_wins_when_it_comes():
    q_plan, q_robot = np.array(NEUTRAL_Q, float), np.array(NEUTRAL_Q, float)
    q_plan[0] += 0.3
    with running_monitor_node() as (bus, node, _):
        bus.publish("plan", {"t": 0.0, "seq": 1, "q": q_plan.tolist(), "dq": [0.0] * 7, "dt": 0.1})
        assert wait_for(lambda: node.preview.frames >= 1, 20)  # a director and sensors alone: still a picture
        assert np.array_equal(node.preview._q, q_plan)
        bus.publish("robot/state", {"t": 0.1, "q": q_robot.tolist(), "dq": [0.0] * 7, "stopped": False})
        bus.publish("plan", {"t": 0.1, "seq": 2, "q": q_plan.tolist(), "dq": [0.0] * 7, "dt": 0.1})
        assert np.array_equal(node.preview._q, q_robot)  # the arm's own state, not the plan


class PageMonitor:
    """A session monitor that shows pictures (like MonitorServer) and keeps what it is sent."""

    wants_frames = True

    def __init__(self):
        self.kinds = []

    def publish(self, kind, data):
        self.kinds.append(kind)

    def controls(self):
        return []


@pytest.mark.parametrize("where", ["page", "bus"])
def test_a_session_renders_preview_frames_only_for_a_monitor_that_shows_them(tmp_path, where):
    """The director node's monitor is the bus (BusMonitor): its session must not spend a render
    and a JPEG on every other frame only for the bus to drop them."""
    from stargazer.session import SessionConfig, build_session

    kinds = []
    if where == "page":
        mon = PageMonitor()
        kinds = mon.kinds
    else:
        bus = LocalBus()
        for topic in ("tick", "shot", "cues", "tree", "event", "frame"):
            bus.subscribe(topic, lambda t, m: kinds.append(t))
        mon = BusMonitor(bus)
    cfg = SessionConfig(tree="trees/stargazer.yaml", out=tmp_path, video=False, timeline=False, progress=False,
                        duration=1.0, scenario_name="smoke")
    sess = build_session(cfg, monitor=mon)
    renders = []
    inner = sess.backend.render
    sess.backend.render = lambda *a, **k: renders.append(1) or inner(*a, **k)
    sess.run()
    assert kinds.count("tick") >= 25 and kinds.count("shot") >= 1
    if where == "page":
        assert kinds.count("frame") >= 5 and len(renders) >= 5
    else:
        assert "frame" not in kinds and renders == []
