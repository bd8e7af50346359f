"""VideoRecorder writes MP4s that read back frame for frame; draw_overlay draws the monitor widgets."""

from __future__ import annotations

import numpy as np
import pytest

from stargazer.session.outputs.overlay import GREEN, RED, draw_icon
from stargazer.session.outputs.video import VideoRecorder, best_fourcc, draw_overlay, read_frames, video_info


def test_recorder_frame_count_size_and_content(tmp_path):
    path = tmp_path / "video.mp4"
    n, size = 45, (320, 180)
    with VideoRecorder(path, 30, size) as rec:
        for i in range(n):
            img = np.zeros((180, 320, 3), np.uint8)
            img[:, :, 0] = 200  # red in RGB
            img[:, : 10 + 6 * i, 2] = 255  # a blue bar that grows
            assert rec.write(img, t=i / 30) == i
    assert rec.frames == n and rec.times[-1] == pytest.approx((n - 1) / 30)
    info = video_info(path)
    assert info == {"frames": n, "fps": pytest.approx(30.0), "width": 320, "height": 180}
    frames = dict(read_frames(path, [0, 40]))
    assert set(frames) == {0, 40}
    # RGB order survives the BGR round trip
    assert frames[0][90, 300, 0] > 150 and frames[0][90, 300, 2] < 60
    assert frames[40][90, 200, 2] > 200 and frames[0][90, 200, 2] < 60
    assert best_fourcc() in ("avc1", "mp4v")


def test_recorder_resizes_and_rejects_bad_frames(tmp_path):
    with VideoRecorder(tmp_path / "v.mp4", 10, (64, 48)) as rec:
        rec.write(np.zeros((96, 128, 3), np.uint8))
        rec.write(np.ones((48, 64, 3), np.float32) * 0.5)  # floats in 0..1 are scaled
        with pytest.raises(ValueError, match="HxWx3"):
            rec.write(np.zeros((48, 64), np.uint8))
    assert video_info(tmp_path / "v.mp4")["frames"] == 2
    with pytest.raises(RuntimeError, match="after close"):
        rec.write(np.zeros((48, 64, 3), np.uint8))
    with pytest.raises(ValueError, match="fps"):
        VideoRecorder(tmp_path / "w.mp4", 0, (64, 48))


def _near(img, y, x, color, tol=40):
    return np.all(np.abs(img[y, x].astype(int) - np.array(color)) < tol)


def test_overlay_pointing_dots_follow_the_hands():
    frame = np.full((360, 640, 3), 128, np.uint8)
    none = draw_overlay(frame, {"kind": "instructor", "point_left": False, "point_right": False})
    right = draw_overlay(frame, {"kind": "instructor", "point_left": False, "point_right": True})
    assert np.array_equal(frame, np.full((360, 640, 3), 128, np.uint8))  # input untouched
    # dots: bottom left, L then R (k = 1 at 360 p: pad 10, r 11, y = 360 - 10 - 11 - 18)
    y, lx, rx = 321, 31, 63
    assert _near(none, y, lx, RED) and _near(none, y, rx, RED)
    assert _near(right, y, lx, RED) and _near(right, y, rx, GREEN)
    bgr = draw_overlay(frame, {"point_left": True}, bgr=True)
    assert _near(bgr, y, lx, GREEN[::-1])


def test_overlay_icons_badges_differ_by_kind_and_modifiers():
    frame = np.zeros((360, 640, 3), np.uint8)
    icons = {k: draw_overlay(frame, {"kind": k, "shot": "s"})[10:80, 10:80] for k in ("instructor", "action", "object", "orbit", "truck")}
    keys = list(icons)
    for i in range(len(keys)):
        assert icons[keys[i]].max() == 255  # something white is drawn
        for j in range(i + 1, len(keys)):
            assert np.abs(icons[keys[i]].astype(int) - icons[keys[j]]).sum() > 10000, (keys[i], keys[j])
    plain = draw_overlay(frame, {"kind": "action"})
    tight = draw_overlay(frame, {"kind": "action", "framing": "tight", "angle": "high", "movement": "orbit"})
    badges = (slice(10, 90), slice(480, 630))
    assert not np.array_equal(plain[badges], tight[badges])
    # highlighted values are drawn in the accent colour (yellowish: R, G high, B low)
    px = tight[badges].reshape(-1, 3).astype(int)
    assert np.any((px[:, 0] > 180) & (px[:, 1] > 150) & (px[:, 2] < 100))
    # it scales with the frame
    assert draw_overlay(np.zeros((720, 1280, 3), np.uint8), {"kind": "orbit"}).shape == (720, 1280, 3)
    with pytest.raises(ValueError):
        draw_overlay(np.zeros((10, 10), np.uint8), {})


def test_unknown_kind_gets_a_question_mark():
    img = np.zeros((60, 60, 3), np.uint8)
    draw_icon(img, "mystery", 0, 0, 60)
    assert img.max() == 255


def test_skipped_frames_repeat_the_last_picture_so_timestamps_stay_true(tmp_path):
    path = tmp_path / "gaps.mp4"
    fps = 15.0
    with VideoRecorder(path, fps, (64, 48), fill_gaps=True) as rec:
        for k, level in ((0, 40), (1, 120), (4, 220)):  # frames 2 and 3 were skipped (a live take behind)
            rec.write(np.full((48, 64, 3), level, np.uint8), t=k / fps)
    assert rec.frames == 5 and rec.repeated == 2
    assert rec.times == pytest.approx([k / fps for k in range(5)])
    assert video_info(path)["frames"] == 5
    got = dict(read_frames(path, [1, 2, 3, 4]))
    assert abs(int(got[2].mean()) - 120) < 8 and abs(int(got[3].mean()) - 120) < 8  # the previous picture
    assert abs(int(got[4].mean()) - 220) < 8
    # a take that starts and ends on dropped pictures: the first picture fills the slots before it,
    # the last one the slots after it, up to the end of the take
    with VideoRecorder(tmp_path / "ends.mp4", fps, (64, 48), fill_gaps=True) as ends:
        ends.write(np.full((48, 64, 3), 90, np.uint8), t=2 / fps)
        ends.pad_to(5.5 / fps)
    assert ends.frames == 6 and ends.repeated == 5 and video_info(tmp_path / "ends.mp4")["frames"] == 6
    # without fill_gaps (cut videos, captures) frames are written as given
    with VideoRecorder(tmp_path / "plain.mp4", fps, (64, 48)) as plain:
        plain.write(np.zeros((48, 64, 3), np.uint8), t=0.0)
        plain.write(np.zeros((48, 64, 3), np.uint8), t=1.0)
    assert plain.frames == 2 and plain.repeated == 0
