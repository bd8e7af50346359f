"""A camera goes in, a live session comes out: ``stargazer run --source camera:SRC`` on real video files."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import require_data
from stargazer.session.outputs.log import read_topics

DATA = "/usr/share/doc/opencv-doc/examples/data"


def _run(args, timeout=600):
    return subprocess.run([sys.executable, "-m", "stargazer", "run", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_a_video_of_a_person_drives_a_live_session_and_replays(tmp_path):
    clip = require_data(f"{DATA}/Megamind.avi", "opencv-doc")
    out = tmp_path / "take"
    p = _run(["--source", f"camera:{clip}", "--duration", "8", "--no-video", "--quiet", "--out", str(out)])
    assert p.returncode == 0, p.stderr[-2000:]
    rec = read_topics(out / "session.mcap", ["/session/meta", "/instructor", "/planner"])
    assert rec["/session/meta"][0]["source"].startswith("camera")
    frames = rec["/instructor"]
    with_body = [f for f in frames if "head" in f.get("joints", {}) and "wrist_right" in f.get("joints", {})]
    # MediaPipe found the person frame after frame: the head in nearly every frame (55 of 56 at load 1, the
    # first frame comes before any detection), the right wrist where the clip shows it (24 of 49 frames at
    # load 1: the wrist leaves the picture for seconds). A live source drops the frames it cannot keep up
    # with, so how many frames an 8 s take processes depends on the load (56 at load 1, 16 at load 30, 6
    # with a body at load 16 with a CPU burner): the test asks for shares and a few bodies, not counts
    # that need an idle CPU (the clip without a visible person below gets none).
    with_head = [f for f in frames if "head" in f.get("joints", {})]
    assert len(with_head) >= max(3, 0.7 * len(frames)), (len(with_head), len(frames))
    assert len(with_body) >= 3, (len(with_body), len(frames))
    heads = np.array([f["joints"]["head"] for f in with_body])
    # in the robot base frame, in front of the robot, mostly on the instructor's side of the bench, and above
    # the table (an uncalibrated camera's guess: the depth of one head came out 0.55 m as the person leant in,
    # with the rest 0.76-1.20 m, in a CI run at load 3)
    assert np.all(np.isfinite(heads)) and np.all(heads[:, 0] > 0.3) and np.median(heads[:, 0]) > 0.6
    assert np.all(np.abs(heads[:, 1]) < 1.0)
    assert np.all((heads[:, 2] > 0.1) & (heads[:, 2] < 2.0))
    assert all(f.get("latency") is not None and f["latency"] >= 0 for f in with_body)  # processing latency recorded
    m = json.loads((out / "metrics.json").read_text())
    assert sum(m["limits"].values()) == 0 and m["completed"]
    # the camera take replays like any other
    p2 = subprocess.run([sys.executable, "-m", "stargazer", "replay", str(out / "session.mcap"), "--out",
                         str(tmp_path / "replay"), "--no-video", "--quiet"], capture_output=True, text=True, timeout=600)
    assert p2.returncode == 0, p2.stderr[-2000:]
    assert (tmp_path / "replay" / "metrics.json").exists()


@pytest.mark.slow
def test_a_video_without_a_visible_person_loses_the_subject_and_the_arm_holds(tmp_path):
    clip = require_data(f"{DATA}/vtest.avi", "opencv-doc")
    out = tmp_path / "empty"
    p = _run(["--source", f"camera:{clip}", "--duration", "5", "--no-video", "--quiet", "--out", str(out)])
    assert p.returncode == 0, p.stderr[-2000:]
    rec = read_topics(out / "session.mcap", ["/instructor", "/robot/command", "/director/shot"])
    assert not [f for f in rec["/instructor"] if f.get("joints")]  # people too small: no body
    q = np.array([row for c in rec["/robot/command"] for row in c["q"]])
    assert len(q) >= 4000 and np.abs(q - q[0]).max() < 0.05  # nobody to film: the arm holds its pose
    assert json.loads((out / "metrics.json").read_text())["limits"] == {
        "position_violations": 0, "velocity_violations": 0, "acceleration_violations": 0, "jerk_violations": 0}


def test_camera_flags_without_a_camera_source_are_refused(tmp_path):
    p = _run(["--scenario", "smoke", "--calibration", "x.yaml", "--out", str(tmp_path / "x")], timeout=120)
    assert p.returncode == 2 and "--source camera:SRC" in p.stderr and "Traceback" not in p.stderr
    p = _run(["--source", "camera:/no/such/clip.avi", "--out", str(tmp_path / "y")], timeout=120)
    assert p.returncode == 2 and "no such device index, URL or video file" in p.stderr and "Traceback" not in p.stderr
