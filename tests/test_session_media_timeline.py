"""timeline.png: colour bands for shot type/angle/framing/movement, expected shots, keyframes."""

from __future__ import annotations

import numpy as np
import pytest

from stargazer.session.outputs.timeline import KIND_COLORS, keyframe_times, render_timeline
from stargazer.session.outputs.tracks import SessionTracks
from test_session_media_log import synthetic_session, write_session_mcap


def _has_color(img, hex_color, min_pixels=200):
    rgb = np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)])
    return int(np.sum(np.all(np.abs(img[:, :, :3].astype(int) - rgb) <= 3, axis=2))) >= min_pixels


def _read(path):
    import cv2

    img = cv2.imread(str(path))
    assert img is not None
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def test_keyframes_sit_in_the_middle_of_shot_segments():
    rec, _ = synthetic_session()
    kf = keyframe_times(SessionTracks.load(rec))
    assert [round(t, 2) for t, _ in kf] == [1.5, 4.5, 7.5, 10.0, 12.0]
    assert [lab for _, lab in kf] == ["action", "object", "orbit", "instructor", "instructor tight"]
    assert len(keyframe_times(SessionTracks.load(rec), max_keyframes=2)) == 2


def test_timeline_with_keyframes_from_video(tmp_path):
    import cv2

    from stargazer.session.outputs.video import VideoRecorder

    rec, _ = synthetic_session()
    log = write_session_mcap(tmp_path / "session.mcap", rec)
    magenta = (255, 0, 255)
    with VideoRecorder(tmp_path / "video.mp4", 30, (320, 180)) as v:
        for m in rec["/camera/frame"]:
            img = np.zeros((180, 320, 3), np.uint8)
            if 10.0 <= m["t"] < 11.0:  # only the instructor keyframe (t = 10.0) shows magenta
                img[:] = magenta
            v.write(img, m["t"])
    with_kf = render_timeline(log, tmp_path / "timeline.png", keyframes_from=tmp_path / "video.mp4")
    plain = render_timeline(log, tmp_path / "plain.png")
    a, b = _read(with_kf), _read(plain)
    assert a.shape[0] > b.shape[0] + 150 and a.shape[1] == b.shape[1]
    for kind in ("action", "object", "orbit", "instructor"):
        assert _has_color(b, KIND_COLORS[kind]), kind
    assert not _has_color(b, KIND_COLORS["truck"])  # no truck shot in this session
    assert _has_color(b, "#E9C46A")  # the tight framing band
    assert _has_color(b, "#E05A5A", 400)  # the disagreement sliver (the legend patch alone is ~170 px)
    is_mag = np.all(np.abs(a.astype(int) - magenta) < 40, axis=2)
    assert is_mag.sum() > 2000 and not np.all(np.abs(b.astype(int) - magenta) < 40, axis=2).any()
    cols = np.where(is_mag.any(axis=0))[0]
    assert cols.min() > a.shape[1] * 0.55  # the magenta thumbnail is the 4th of 5


def test_timeline_without_expected_or_cues(tmp_path):
    rec, _ = synthetic_session(duration=4.0)
    del rec["/expected"], rec["/cues"]
    for m in rec["/director/shot"]:
        m["cue"] = None
    out = render_timeline(rec, tmp_path / "t.png")
    img = _read(out)
    assert _has_color(img, KIND_COLORS["action"]) and not _has_color(img, "#E05A5A", 1)


def test_auto_cut_row(tmp_path):
    rec, expected = synthetic_session()
    plain = _read(render_timeline(rec, tmp_path / "a.png"))
    marked = _read(render_timeline(rec, tmp_path / "b.png", cuts=expected))
    assert marked.shape[0] > plain.shape[0]
    kept = np.array([0xDD, 0xEE, 0xDD])
    n_kept = [int(np.sum(np.all(np.abs(im.astype(int) - kept) <= 3, axis=2))) for im in (plain, marked)]
    assert n_kept[1] > n_kept[0] + 2000  # the kept-footage band (plain has only anti-aliasing pixels)
