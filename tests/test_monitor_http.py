"""The camera monitor's HTTP side (no browser): state, frames, control validation, SSE stream."""

from __future__ import annotations

import json

import httpx
import numpy as np
import pytest

from stargazer.session.monitor.server import Control, MonitorServer, parse_control


@pytest.fixture
def mon():
    m = MonitorServer(port=0).start()
    yield m
    m.stop()


def test_url_state_and_frames(mon):
    assert mon.url.startswith("http://127.0.0.1:") and mon.port > 0
    r = httpx.get(mon.url)
    assert r.status_code == 200 and "Stargazer" in r.text and "/static/monitor.js" in r.text
    for asset in ("monitor.js", "monitor.css"):
        assert httpx.get(mon.url + "static/" + asset).status_code == 200
    assert httpx.get(mon.url + "frame.jpg").status_code == 204  # no frame yet
    mon.publish("frame", np.full((36, 64, 3), 200, np.uint8))
    r = httpx.get(mon.url + "frame.jpg")
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg" and r.content[:2] == b"\xff\xd8"
    mon.publish("tree", {"name": "root", "type": "Selector", "children": [{"name": "a", "type": "Shot"}]})
    mon.publish("tick", {"t": 1.0, "statuses": {"root": "RUNNING", "root/a": "RUNNING"},
                         "blackboard_changes": {"shot": "a", "spread": np.float64(0.2)}})
    mon.publish("tick", {"t": 1.1, "statuses": {"root/a": "SUCCESS"}, "blackboard_changes": {"spread": float("nan")}})
    mon.publish("cues", {"t": 1.1, "flags": {"point_left": True, "speaking": False}})
    s = httpx.get(mon.url + "state").json()
    assert s["tree"]["children"][0]["name"] == "a"
    assert s["statuses"] == {"root/a": "SUCCESS"}  # this tick's statuses: "root" was not ticked
    assert s["blackboard"] == {"shot": "a", "spread": None}  # NaN becomes null, not invalid JSON
    assert s["flags"] == {"point_left": True} and s["cue_log"] == [{"t": 1.1, "cue": "point_left"}]
    assert s["frame_index"] == 1 and "raise_hand" in s["cue_names"]
    with pytest.raises(ValueError, match="unknown monitor kind"):
        mon.publish("tock", {})


def test_controls_are_validated_and_queued(mon):
    post = lambda body: httpx.post(mon.url + "control", headers={"Content-Type": "application/json"},  # noqa: E731
                                   content=body if isinstance(body, bytes) else json.dumps(body))
    assert post({"kind": "step"}).json()["ok"]
    r = post({"kind": "inject", "cue": "raise_hand", "duration": 2.5})
    assert r.status_code == 200 and r.json()["control"]["cue"] == "raise_hand"
    assert post({"kind": "reload"}).status_code == 200
    bad = [
        ({"kind": "stpe"}, "did you mean 'step'"),
        ({"kind": "inject", "cue": "raise_hnd"}, "did you mean 'raise_hand'"),
        ({"kind": "inject", "cue": "raise_hand", "duration": 0}, "duration must be in"),
        ({"kind": "inject", "cue": "raise_hand", "duration": "long"}, "duration must be a number"),
        ({"kind": "step", "n": 0}, "n must be in"),
        (b"{not json", "malformed JSON"),
        ([1, 2], "a control is a JSON object"),
    ]
    for body, msg in bad:
        r = post(body)
        assert r.status_code == 400 and msg in r.json()["error"], (body, r.text)
    got = mon.controls()
    assert [(c.kind, c.cue, c.duration, c.n) for c in got] == [("step", None, None, 1), ("inject", "raise_hand", 2.5, 1),
                                                              ("reload", None, None, 1)]
    assert mon.controls() == []  # drained
    assert parse_control({"kind": "pause"}).kind == "pause"
    assert isinstance(got[0], Control) and got[0].to_dict()["kind"] == "step"


def test_sse_stream_sends_state_then_updates(mon):
    mon.publish("shot", {"t": 0.0, "shot": "follow_hands", "kind": "action"})
    with httpx.stream("GET", mon.url + "events", timeout=5) as r:
        lines = r.iter_lines()
        events = []
        for line in lines:
            if line.startswith("event:"):
                events.append(line.split(":", 1)[1].strip())
            if line.startswith("data:") and events[-1] == "hello":
                hello = json.loads(line[5:])
                assert hello["state"]["shot"]["shot"] == "follow_hands"
                mon.publish("tick", {"t": 0.5, "statuses": {"root": "RUNNING"}})
            if line.startswith("data:") and events[-1] == "tick":
                assert json.loads(line[5:])["statuses"] == {"root": "RUNNING"}
                break
    assert events == ["hello", "tick"]


def test_busy_port_is_a_clear_error(mon):
    with pytest.raises(OSError, match="cannot listen"):
        MonitorServer(port=mon.port).start()


def test_other_sites_cannot_send_controls(mon):
    body = json.dumps({"kind": "pause"})
    r = httpx.post(mon.url + "control", content=body, headers={"Content-Type": "text/plain"})
    assert r.status_code == 415  # a cross-site "simple" request (form/text) is not a control
    r = httpx.post(mon.url + "control", content=body,
                   headers={"Content-Type": "application/json", "Origin": "http://evil.example"})
    assert r.status_code == 403 and "cross-origin" in r.json()["error"]
    r = httpx.get(mon.url + "state", headers={"Host": "evil.example"})
    assert r.status_code == 400  # DNS rebinding: unknown Host
    r = httpx.post(mon.url + "control", content=body,
                   headers={"Content-Type": "application/json", "Origin": f"http://localhost:{mon.port}"})
    assert r.status_code == 200
    assert [c.kind for c in mon.controls()] == ["pause"]


def test_the_same_tree_again_keeps_the_statuses_and_a_new_tree_clears_them(mon):
    tree = {"name": "root", "type": "Selector", "children": [{"name": "a", "type": "Shot"}]}
    mon.publish("tree", tree)
    mon.publish("tick", {"t": 1.0, "statuses": {"root": "RUNNING", "root/a": "RUNNING"}})
    with httpx.stream("GET", mon.url + "events", timeout=5) as r:
        events = []
        for line in r.iter_lines():
            if line.startswith("event:"):
                events.append(line.split(":", 1)[1].strip())
                if events[-1] == "hello":
                    # the director node's periodic re-send of an unchanged tree, then a real change
                    mon.publish("tree", dict(tree))
                    mon.publish("shot", {"t": 1.1, "shot": "a", "kind": "action"})
                if events[-1] == "shot":
                    break
    assert events == ["hello", "shot"]  # the re-sent tree was not pushed to the page as a new one
    assert httpx.get(mon.url + "state").json()["statuses"] == {"root": "RUNNING", "root/a": "RUNNING"}
    mon.publish("tree", {"name": "root2", "type": "Sequence", "children": []})
    s = httpx.get(mon.url + "state").json()
    assert s["tree"]["name"] == "root2" and s["statuses"] == {}


def test_the_sensing_camera_picture_is_served_beside_the_robot_camera(mon):
    assert httpx.get(mon.url + "sensing.jpg").status_code == 204  # not a camera take (yet)
    img = np.zeros((48, 64, 3), np.uint8)
    img[:, :32] = (250, 20, 20)  # red left half, RGB
    mon.publish("sensing", img)
    r = httpx.get(mon.url + "sensing.jpg")
    assert r.status_code == 200 and r.content[:2] == b"\xff\xd8"
    import cv2

    back = cv2.cvtColor(cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert back[24, 10, 0] > 200 and back[24, 50, 0] < 60  # the sensing picture, not the robot camera's
    assert httpx.get(mon.url + "frame.jpg").status_code == 204
    assert httpx.get(mon.url + "state").json()["sensing_index"] == 1


def test_a_camera_take_shows_what_its_camera_senses_on_the_monitor(tmp_path):
    """The session sends the source's preview (the sensed skeleton drawn on its picture) to the monitor."""
    from stargazer.session import ScenarioSource, SessionConfig, build_session

    class Seeing(ScenarioSource):
        def preview(self):
            return np.full((48, 64, 3), 77, np.uint8)

    class Recording:
        wants_frames = True

        def __init__(self):
            self.got = []

        def publish(self, kind, data):
            self.got.append(kind)

        def controls(self):
            return []

    rec = Recording()
    cfg = SessionConfig(out=tmp_path, video=False, duration=2.0, timeline=False, progress=False, fps=15.0)
    build_session(cfg, source=Seeing("smoke"), monitor=rec).run()
    assert rec.got.count("sensing") == pytest.approx(2.0 * 15 / 3, abs=1)  # a third of the video rate
