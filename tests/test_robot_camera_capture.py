"""Real-camera path with a video file as the capture source."""

import cv2
import numpy as np
import pytest

from stargazer.robot.camera_capture import CameraCapture, EasedZoom, digital_zoom


def make_video(path, n=12, size=(320, 180)):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, size)
    assert w.isOpened()
    for i in range(n):
        img = np.zeros((size[1], size[0], 3), np.uint8)
        img[:, :] = (40, 40, 40)
        cv2.rectangle(img, (size[0] // 2 - 20, size[1] // 2 - 20), (size[0] // 2 + 20, size[1] // 2 + 20), (0, 0, 255), -1)  # red (BGR)
        cv2.putText(img, str(i), (5, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
        w.write(img)
    w.release()
    return path


def red_width(rgb):
    red = (rgb[:, :, 0] > 150) & (rgb[:, :, 1] < 100) & (rgb[:, :, 2] < 100)
    cols = np.nonzero(red.any(axis=0))[0]
    return cols.max() - cols.min() + 1, red


def test_frames_are_timestamped_and_zoom_is_a_centre_crop(tmp_path):
    path = make_video(tmp_path / "take.avi")
    clock = iter(np.arange(0, 10, 0.1))
    with CameraCapture(str(path), size=(320, 180), zoom_time=0.5, clock=lambda: float(next(clock))) as cam:
        first = cam.read()
        assert first.index == 0 and first.image.shape == (180, 320, 3) and first.zoom == 1.0
        w1, red = red_width(first.image)
        assert 36 <= w1 <= 44  # RGB order: the red square is red
        cam.set_zoom(2.0)  # clock 0.1
        frames = list(cam)
    assert [f.index for f in frames] == list(range(1, 12))
    ts = [f.t for f in frames]
    assert all(b > a for a, b in zip(ts, ts[1:]))
    zooms = [f.zoom for f in frames]
    assert all(b >= a for a, b in zip(zooms, zooms[1:]))  # eased, monotone
    assert 1.0 < zooms[0] < 1.2  # starts gently
    assert zooms[-1] == pytest.approx(2.0)
    w2, red2 = red_width(frames[-1].image)
    assert abs(w2 - 2 * w1) <= 4  # 2x: the square is twice as wide ...
    ys, xs = np.nonzero(red2)
    assert abs(xs.mean() - 160) < 3 and abs(ys.mean() - 90) < 3  # ... and still centred


def test_eased_zoom_clamps_and_is_smooth():
    z = EasedZoom(1.0, duration=1.0)
    z.set(5.0, t=0.0)
    assert z.target == 2.0
    vals = [z.value(t) for t in np.linspace(0, 1, 101)]
    steps = np.diff(vals)
    assert vals[0] == 1.0 and vals[-1] == 2.0
    assert steps[0] < steps[50] and steps[-1] < steps[50]  # slow-fast-slow
    z.set(1.0, t=0.5 + 1.0)  # retarget from rest
    assert z.value(1.5) == pytest.approx(2.0)
    z.set(0.2, t=2.0)
    assert z.target == 1.0


def test_digital_zoom_identity_and_size():
    img = np.random.default_rng(0).integers(0, 255, (90, 160, 3), np.uint8)
    np.testing.assert_array_equal(digital_zoom(img, 1.0), img)
    assert digital_zoom(img, 1.5, (320, 180)).shape == (180, 320, 3)


def test_bad_source_is_a_clear_error(tmp_path):
    with pytest.raises(OSError, match="cannot open camera source"):
        CameraCapture(str(tmp_path / "missing.mp4"))
