"""Whole takes on the short bundled scenario ("smoke"): outputs, replay determinism, SIGKILL survival."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from stargazer.cli import main
from stargazer.session.outputs.log import read_log, read_topics

pytestmark = pytest.mark.slow

ALL_TOPICS = {"/session/meta", "/session/event", "/instructor", "/instructor/truth", "/cues", "/expected",
              "/director/tick", "/director/shot", "/planner", "/robot/command", "/robot/state", "/camera/frame"}


def _shots(records):
    return [(d["t"], d["shot"], d["kind"], d["modifiers"]["framing"], d["modifiers"]["angle"])
            for d in records["/director/shot"]]


def test_end_to_end_take_writes_every_output(tmp_path):
    out = tmp_path / "take"
    fps = 5.0
    # in a process of its own, so its peak_rss_mb is the take's, not this pytest worker's lifetime peak
    proc = subprocess.run([sys.executable, "-m", "stargazer", "run", "--scenario", "smoke", "--duration", "10",
                           "--out", str(out), "--fps", str(fps), "--size", "320x180", "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("session.mcap", "metrics.json", "video.mp4", "video_overlay.mp4", "timeline.png"):
        assert (out / name).stat().st_size > 1000, name

    rec = read_topics(out / "session.mcap")
    assert ALL_TOPICS <= set(rec), ALL_TOPICS - set(rec)
    meta = rec["/session/meta"][0]
    duration = meta["duration"]
    assert meta["scenario"] == "smoke" and meta["backend"] == "pybullet" and duration == 10.0
    # 1 kHz commands, batched per planner period, cover the whole take without gaps, then brake to rest
    cmds = rec["/robot/command"]
    q = np.array([row for c in cmds for row in c["q"]])
    dq = np.array([row for c in cmds for row in c["dq"]])
    n = round(duration * 1000)
    assert q.shape[1] == 7 and n <= len(q) <= n + 3000
    assert np.abs(dq[-1]).max() < 1e-6  # the take ends with the arm at rest, as the robot node does
    assert np.max(np.abs(np.diff(q, axis=0))) < 2.61 * 0.001 + 1e-9  # never faster than the arm allows
    assert len(rec["/cues"]) == pytest.approx(duration * 30, abs=2)  # a director tick each 1/30 s
    assert len(rec["/planner"]) == pytest.approx(duration * 10, abs=1)
    assert all(set(d["statuses"]) for d in rec["/director/tick"][1:])
    assert rec["/session/event"][-1]["kind"] == "end"

    m = json.loads((out / "metrics.json").read_text())
    assert m["duration_s"] == pytest.approx(duration)
    assert m["realtime_factor"] > 0.05
    assert 0.8 <= m["agreement"] <= 1.0
    assert m["limits"] == {"position_violations": 0, "velocity_violations": 0,
                           "acceleration_violations": 0, "jerk_violations": 0}
    assert m["recoveries"] == 0 and m["exceptions_caught"] == 0
    assert 0 < m["planner"]["solve_ms_p50"] <= m["planner"]["solve_ms_p99"]
    assert m["planner"]["updates"] == len(rec["/planner"])
    assert {"action", "object"} <= set(m["kinds"])
    act = m["kinds"]["action"]
    assert 0 <= act["framing_error_p50"] <= act["framing_error_p95"] <= 1.0
    # a simulated take is also scored against the true hands: close to the sensed score, not equal
    assert 0 < act["framing_error_truth_p50"] <= act["framing_error_truth_p95"] <= 1.0
    assert act["framing_error_truth_p50"] != act["framing_error_p50"]
    assert 0.5 < act["framing_error_truth_p50"] / act["framing_error_p50"] < 2.0
    assert sum(s["time_s"] for s in m["shots"].values()) == pytest.approx(duration, abs=0.01)
    kinds = [tr["to_kind"] for tr in m["transitions"]]
    assert kinds[-2:] == ["object", "action"]  # the smoke script points at ~6 s and stops at ~8.8 s
    for tr in m["transitions"]:
        assert tr["latency_s"] is None or 0 <= tr["latency_s"] <= 2.0
        assert tr["settle_s"] is None or 0 <= tr["settle_s"] <= 10.0
    assert 50 < m["peak_rss_mb"] < 1536

    from stargazer.session.outputs.video import video_info

    frames = round(duration * fps)
    for name in ("video.mp4", "video_overlay.mp4"):
        info = video_info(out / name)
        assert abs(info["frames"] - frames) <= 1 and (info["width"], info["height"]) == (320, 180)
    assert abs(len(rec["/camera/frame"]) - frames) <= 1 and m["video_frames"] == len(rec["/camera/frame"])

    # the foxglove.* channels: the render worker's small JPEGs (every frame at 5 fps), /tf at 30 Hz, the log lines
    import cv2

    from stargazer.session.outputs.foxglove import read_foxglove

    fox: dict[str, list] = {}
    for topic, _, msg in read_foxglove(out / "session.mcap"):
        fox.setdefault(topic, []).append(msg)
    assert abs(len(fox["/camera/image"]) - frames) <= 1 and len(fox["/camera/calibration"]) == len(fox["/camera/image"])
    img = cv2.imdecode(np.frombuffer(fox["/camera/image"][-1].data, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (180, 320, 3) and img.std() > 5  # a picture, not a black frame
    assert len(fox["/tf"]) == pytest.approx(duration * 30, abs=2)
    lines = [m.message for m in fox["/session/log"]]
    assert sum(x.startswith("shot ") for x in lines) == len(rec["/director/shot"]) and lines[-1].startswith("end:")
    assert len(fox["/scene/instructor/truth"]) == pytest.approx(frames, abs=1)  # the true skeleton of each frame


def test_replay_reproduces_the_decisions(tmp_path, capsys):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    common = ["--no-video", "--no-timeline", "--quiet"]
    assert main(["run", "--scenario", "smoke", "--duration", "9.5", "--out", str(a), *common]) == 0
    assert main(["replay", str(a / "session.mcap"), "--out", str(b), *common]) == 0
    assert "recorded" in capsys.readouterr().out  # the side-by-side comparison
    assert main(["replay", str(a), "--stream", "instructor", "--out", str(c), *common]) == 0
    ra, rb, rc = (read_topics(d / "session.mcap") for d in (a, b, c))
    shots = _shots(ra)
    assert [k for _, _, k, _, _ in shots][-3:] == ["action", "object", "action"]  # in the first 9.5 s
    assert _shots(rb) == shots  # the recorded cues: same tree, same decisions, same times
    assert _shots(rc) == shots  # cues detected again from the recorded sensor frames
    qa = np.array([r for d in ra["/robot/command"] for r in d["q"]])
    qb = np.array([r for d in rb["/robot/command"] for r in d["q"]])
    assert np.array_equal(qa, qb)  # and the same camera motion, sample for sample
    assert rb["/session/meta"][0]["source"].startswith("log:")
    # the recorded foxglove.* channels did not get in the way, and the replay writes its own
    from stargazer.session.outputs.foxglove import read_foxglove

    for d in (a, b):
        assert {"/tf", "/scene/camera", "/session/log"} <= {topic for topic, _, _ in read_foxglove(d / "session.mcap")}


def test_sigkill_leaves_a_log_readable_to_its_last_second(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "stargazer", "run", "--scenario", "smoke", "--realtime", "--no-video",
           "--no-timeline", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    reported: list[float] = []
    pattern = re.compile(r"^session\s+([0-9.]+)/")

    def read():
        for line in proc.stderr:
            mt = pattern.match(line.strip())
            if mt:
                reported.append(float(mt.group(1)))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and (not reported or reported[-1] < 3.0):
            assert proc.poll() is None, "the session ended before it could be killed"
            time.sleep(0.05)
        assert reported and reported[-1] >= 3.0, "no progress reported"
        t_seen = reported[-1]
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    recs = list(read_log(out / "session.mcap"))
    topics = {r.topic for r in recs}
    assert {"/session/meta", "/instructor", "/cues", "/director/tick", "/planner", "/robot/command"} <= topics
    for topic in ("/cues", "/director/tick", "/planner", "/robot/command"):
        last = max(r.t for r in recs if r.topic == topic)
        assert last >= t_seen - 1.0, (topic, last, t_seen)
    assert not any(r.topic == "/session/event" and r.data["kind"] == "end" for r in recs)
    from stargazer.session.outputs.foxglove import read_foxglove

    epoch = min(stamp for _, stamp, _ in read_foxglove(out / "session.mcap", ["/tf"]))
    last_tf = max(stamp for _, stamp, _ in read_foxglove(out / "session.mcap", ["/tf"]))
    assert (last_tf - epoch) / 1e9 >= t_seen - 1.0  # the scene survives the kill as far as the JSON channels
    assert not (out / "metrics.json").exists()


def test_a_live_take_drops_pictures_not_control_ticks_when_rendering_is_slow(tmp_path):
    """A renderer three frame periods slow: the take keeps the wall clock, the video repeats pictures."""
    import time as _time

    from stargazer.robot.registry import make_backend
    from stargazer.session import ScenarioSource, SessionConfig, build_session

    class SlowRender:
        def __init__(self, inner):
            self.inner = inner

        def __getattr__(self, name):
            return getattr(self.inner, name)

        def render(self, fov_deg=60.0, width=640, height=360):
            _time.sleep(0.2)
            return self.inner.render(fov_deg=fov_deg, width=width, height=height)

    cfg = SessionConfig(out=tmp_path, realtime=True, duration=4.0, fps=15.0, size=(160, 90), render_process=False,
                        overlay=False, timeline=False, progress=False, scenario_name="smoke")
    backend = SlowRender(make_backend("pybullet", render_size=(160, 90), egl=False))
    result = build_session(cfg, source=ScenarioSource("smoke"), backend=backend).run()
    m = result.metrics
    assert m["video_frames_dropped"] > 0 and m["live"]["video_frames_dropped"] == m["video_frames_dropped"]
    # every slot of the video is there: rendered, or the previous picture repeated for a dropped one
    assert m["video_frames"] == pytest.approx(4.0 * 15.0, abs=2)
    from stargazer.session.outputs.foxglove import read_foxglove

    images = list(read_foxglove(tmp_path / "session.mcap", ["/camera/image"]))  # rendered in-process here
    assert 0 < len(images) <= 4.0 * 5 + 1
    # the control loop kept its ticks: every planner tick ran, and every 1 kHz command was sent
    rec = read_topics(tmp_path / "session.mcap", ["/planner", "/robot/command"])
    assert len(rec["/planner"]) == 40
    assert sum(len(c["q"]) for c in rec["/robot/command"]) >= 4000
    events = [e for e in result.events if e["kind"] == "video"]
    assert events and "dropped" in events[0]["message"]
