"""A take whose video comes from a real camera (a video file as the OpenCV capture source)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from stargazer.cli import main
from stargazer.session.outputs.log import read_topics

pytestmark = pytest.mark.slow

SIZE = (160, 90)


def _make_video(path, n, size=SIZE, fps=10):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    assert w.isOpened()
    for i in range(n):
        img = np.full((size[1], size[0], 3), 40, np.uint8)
        cx, cy = size[0] // 2, size[1] // 2
        cv2.rectangle(img, (cx - 10, cy - 10), (cx + 10, cy + 10), (0, 0, 255), -1)  # red square (BGR)
        w.write(img)
    w.release()
    return path


def _red_width(bgr):
    red = (bgr[:, :, 2] > 150) & (bgr[:, :, 1] < 100) & (bgr[:, :, 0] < 100)
    cols = np.nonzero(red.any(axis=0))[0]
    return 0 if len(cols) == 0 else cols.max() - cols.min() + 1


def _frames(path):
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, img = cap.read()
        if not ok:
            return out
        out.append(img)


def test_camera_file_drives_video_and_zoom_follows_the_tight_cue(tmp_path):
    fps, duration, n_file = 10, 7.0, 60
    src = _make_video(tmp_path / "camera.avi", n_file)
    out = tmp_path / "take"
    code = main(["run", "--scenario", "smoke", "--duration", str(duration), "--out", str(out), "--fps", str(fps),
                 "--size", f"{SIZE[0]}x{SIZE[1]}", "--camera", str(src), "--no-timeline", "--quiet"])
    assert code == 0
    n = round(duration * fps)

    rec = read_topics(out / "session.mcap")
    cam = rec["/camera/frame"]
    assert [c["index"] for c in cam] == list(range(n))
    ts = [c["t"] for c in cam]
    assert all(b > a for a, b in zip(ts, ts[1:])) and ts[-1] == pytest.approx(duration - 1 / fps, abs=1e-6)
    # the file's own clock and frame numbers, then the last picture held once it has ended
    assert [c["source_index"] for c in cam[:n_file]] == list(range(n_file))
    assert all(c["source_index"] is None for c in cam[n_file:])
    src_t = [c["source_t"] for c in cam[:n_file]]
    assert all(b > a for a, b in zip(src_t, src_t[1:]))
    assert "/instructor/truth" not in rec  # no avatar is posed: nothing is rendered
    events = [e for e in rec["/session/event"] if e["kind"] == "camera"]
    assert str(src) in events[0]["message"]
    assert any("holding the last one" in e["message"] for e in events[1:])

    # zoom: 1x before the "take a closer look" cue (~4.2 s), eased up to the tight shot's 2x after
    tight = [d["t"] for d in rec["/director/shot"] if d["modifiers"]["framing"] == "tight"]
    assert tight, rec["/director/shot"]
    t_tight = tight[0]
    zoom = {c["t"]: c["zoom"] for c in cam}
    before = [z for t, z in zoom.items() if t < t_tight]
    after = [z for t, z in zoom.items() if t >= t_tight + 1.0]
    assert before and max(before) == pytest.approx(1.0)
    assert after and min(after) > 1.8
    zs = [z for t, z in sorted(zoom.items()) if t_tight <= t < t_tight + 1.0]
    assert any(1.05 < z < 1.95 for z in zs)  # eased, not a jump
    assert all(b >= a - 1e-9 for a, b in zip(zs, zs[1:]))

    # video.mp4 and the overlay video are the camera's pictures, one per logged frame, zoomed
    from stargazer.session.outputs.video import video_info

    for name in ("video.mp4", "video_overlay.mp4"):
        info = video_info(out / name)
        assert info["frames"] == n and (info["width"], info["height"]) == SIZE, (name, info)
    frames = _frames(out / "video.mp4")
    w_first = _red_width(frames[0])
    i_zoomed = next(i for i, c in enumerate(cam) if c["zoom"] > 1.95 and c["source_index"] is not None)
    assert 18 <= w_first <= 24
    assert _red_width(frames[i_zoomed]) == pytest.approx(2 * w_first, abs=4)

    m = json.loads((out / "metrics.json").read_text())
    assert m["video_frames"] == n
    assert m["camera"] == {"source": str(src), "frames_held": n - n_file}
    assert sum(m["limits"].values()) == 0 and m["exceptions_caught"] == 0


def test_a_camera_that_cannot_open_is_a_one_line_error(tmp_path, capsys):
    code = main(["run", "--scenario", "smoke", "--duration", "1", "--out", str(tmp_path / "x"),
                 "--camera", str(tmp_path / "missing.avi"), "--quiet", "--no-timeline"])
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot open camera source" in err and "Traceback" not in err


def test_the_monitor_preview_shows_the_camera_with_the_shot_zoom(tmp_path):
    import httpx

    from stargazer.session.monitor.server import MonitorServer
    from stargazer.session import SessionConfig, build_session

    src = _make_video(tmp_path / "camera.avi", 80)
    cfg = SessionConfig(out=tmp_path / "take", scenario_name="smoke", video=False, overlay=False, timeline=False,
                        progress=False, duration=7.0, size=SIZE, fps=10.0, camera=str(src))
    mon = MonitorServer(port=0).start()
    try:
        session = build_session(cfg, monitor=mon)
        session.run()
        # the latest preview is the camera's picture (not a render), cropped by the tight zoom the
        # smoke take's first utterance asks for: the red square is twice as wide as in the file
        r = httpx.get(mon.url + "frame.jpg", timeout=5)
        assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
        img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
        assert (img.shape[1], img.shape[0]) == SIZE
        assert _red_width(img[SIZE[1] // 2 - 8: SIZE[1] // 2 + 8]) == pytest.approx(2 * 21, abs=4)
        # and it is the bare picture: the page draws its live widgets over it, so the overlay
        # (whose pointing dots are red) is not burnt in as well; the square is the only red
        assert _red_width(img) == pytest.approx(2 * 21, abs=4)
        assert httpx.get(mon.url + "state", timeout=5).json()["frame_index"] > 10
    finally:
        mon.stop()
