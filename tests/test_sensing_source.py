"""CameraInstructorSource end to end on real video files (and a RealSense software device):
states come out on the session clock, a file plays at its own frame rate, and a camera that
ends or fails mid-take prints one line and goes quiet without raising.

The bodies run in a ``spawn_child`` process sharing one Perception: MediaPipe's ~400 MB must
not stay in the pytest worker (later tests read its peak RSS)."""

import time
from pathlib import Path

import numpy as np
import pytest

from conftest import require_data, wait_for
from stargazer.errors import UserError
from stargazer.sensing import CameraModel
from stargazer.sensing.source import CameraInstructorSource

DATA = "/usr/share/doc/opencv-doc/examples/data/"


_PERCEPTION = []


def _perception():
    """One set of MediaPipe graphs (about 400 MB) for the module's sources, one after another,
    in the ``spawn_child`` process that runs the bodies (so the memory leaves with it)."""
    if not _PERCEPTION:
        from stargazer.sensing.detect import Perception

        _PERCEPTION.append(Perception())
    return _PERCEPTION[0]


def _in_child(spawn_child, body, tmp_path, video: str) -> None:
    """Run ``body(tmp_path)`` in the module's child process (its assertions fail the test)."""
    require_data(DATA + video, "opencv-doc")
    spawn_child.submit(body, str(tmp_path)).result()


def _clip(tmp_path, name, n, size=None):
    """The first ``n`` frames of an opencv-doc video, at its frame rate, as an MJPG AVI."""
    import cv2

    cap = cv2.VideoCapture(str(require_data(DATA + name, "opencv-doc")))
    fps = cap.get(cv2.CAP_PROP_FPS)
    out = tmp_path / f"{name}.{n}.avi"
    writer = None
    for _ in range(n):
        ok, f = cap.read()
        assert ok
        if size:
            f = cv2.resize(f, size)
        if writer is None:
            writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"MJPG"), fps, (f.shape[1], f.shape[0]))
        writer.write(f)
    writer.release()
    return out, fps


def _run(src, t0, until):
    states = []
    while not until() and time.monotonic() - t0 < 120:
        time.sleep(0.05)
        t = time.monotonic() - t0
        got = src.poll(t)
        assert all(s.t <= t for s in got)
        states += got
    return states


def _megamind_clip_gives_states_at_the_files_frame_rate(tmp_path):
    tmp_path = Path(tmp_path)
    path, fps = _clip(tmp_path, "Megamind.avi", 30)
    lines = []
    t0 = time.monotonic()
    src = CameraInstructorSource(str(path), CameraModel.default(), log=lines.append, perception=_perception())
    try:
        assert src.live and src.duration == pytest.approx(30 / fps, rel=0.01) and src.name == f"camera:{path}"
        states = _run(src, t0, lambda: src.ended)
        took = time.monotonic() - t0
        states += src.poll(time.monotonic() - t0)
        st = src.stats
        assert st["frames"] == 30 and st["processed"] == len(states) >= 2
        assert took >= 29 / fps * 0.95                    # played at its own rate, never faster
        assert st["bodies"] >= st["processed"] - 1        # Megamind: a body in 269 of 270 frames
        ts = [s.t for s in states]
        assert ts == sorted(ts)
        body = [s for s in states if s.joints]
        for s in body:
            assert s.latency is not None and s.latency > 0 and s.image_size == (640, 469)
            assert all(np.isfinite(v).all() and v.shape == (3,) for v in s.joints.values())
            if "head" in s.joints and "neck" in s.joints:
                assert s.joints["head"][2] > s.joints["neck"][2]   # base frame z is up
        assert len(lines) == 1 and "the video ended after 30 frames" in lines[0]
        assert src.poll(time.monotonic() - t0 + 1) == [] and src.failed
    finally:
        src.close()


@pytest.mark.slow
def test_megamind_clip_gives_states_at_the_files_frame_rate(tmp_path, spawn_child):
    _in_child(spawn_child, _megamind_clip_gives_states_at_the_files_frame_rate, tmp_path, "Megamind.avi")


def _megamind_unpaced_every_frame_has_body_face_and_hands_show(tmp_path):
    tmp_path = Path(tmp_path)
    path, _ = _clip(tmp_path, "Megamind.avi", 20)
    src = CameraInstructorSource(str(path), CameraModel.default(), log=lambda m: None, pace=False,
                                 perception=_perception())
    try:
        t0 = time.monotonic()
        states = _run(src, t0, lambda: src.ended) + src.poll(time.monotonic() - t0)
        assert len(states) == 20 == src.stats["processed"]
        assert sum(bool(s.joints) for s in states) >= 19 and src.stats["faces"] >= 15
        assert sum(s.head_direction is not None for s in states) >= 15
        hands = [lm for s in states for lm in s.landmarks.values()]
        assert hands and all(lm.shape == (21, 2) for lm in hands)
        assert all((lm >= -20).all() and (lm[:, 0] <= 660).all() and (lm[:, 1] <= 490).all() for lm in hands)
    finally:
        src.close()


@pytest.mark.slow
def test_megamind_unpaced_every_frame_has_body_face_and_hands_show(tmp_path, spawn_child):
    _in_child(spawn_child, _megamind_unpaced_every_frame_has_body_face_and_hands_show, tmp_path, "Megamind.avi")


def _vtest_people_too_small_no_body_subject_lost(tmp_path):
    tmp_path = Path(tmp_path)
    path, fps = _clip(tmp_path, "vtest.avi", 12)
    lines = []
    t0 = time.monotonic()
    src = CameraInstructorSource(str(path), CameraModel.default(), log=lines.append, pace=False,
                                 perception=_perception())
    try:
        states = _run(src, t0, lambda: src.ended)
        states += src.poll(time.monotonic() - t0)
        assert src.stats["processed"] == 12 == len(states)     # unpaced: every frame is processed
        assert all(not s.joints and not s.landmarks for s in states) and src.stats["bodies"] == 0
        assert len(lines) == 1
    finally:
        src.close()


@pytest.mark.slow
def test_vtest_people_too_small_no_body_subject_lost(tmp_path, spawn_child):
    _in_child(spawn_child, _vtest_people_too_small_no_body_subject_lost, tmp_path, "vtest.avi")


def _a_device_that_errors_mid_take_goes_quiet_with_one_line(tmp_path):
    from stargazer.robot.camera_capture import CameraCapture

    path, _ = _clip(Path(tmp_path), "vtest.avi", 8, size=(320, 240))
    real_read, calls = CameraCapture.read, []

    def failing_read(self):          # a driver that breaks after 4 frames (no real camera here)
        calls.append(1)
        if len(calls) > 4:
            raise OSError("VIDIOC_DQBUF: No such device")
        return real_read(self)

    CameraCapture.read = failing_read
    lines = []
    src = CameraInstructorSource(str(path), CameraModel.default(), log=lines.append, pace=False,
                                 perception=_perception())
    try:
        assert src.wait_ready(60) and src.stats["frames"] == 0   # a file waits for the take's first poll
        time.sleep(0.2)
        assert src.stats["frames"] == 0
        src.poll(0.0)
        assert wait_for(lambda: src.ended, 60)
        src.poll(1.0)
        assert src.poll(2.0) == [] and src.stats["frames"] == 4
        assert len(lines) == 1 and "No such device" in lines[0] and "OSError" in lines[0]
    finally:
        src.close()
        CameraCapture.read = real_read


def test_a_device_that_errors_mid_take_goes_quiet_with_one_line(tmp_path, spawn_child):
    _in_child(spawn_child, _a_device_that_errors_mid_take_goes_quiet_with_one_line, tmp_path, "vtest.avi")


def test_unopenable_sources_are_user_errors(tmp_path):
    with pytest.raises(UserError, match="no such device index, URL or video file"):
        CameraInstructorSource(str(tmp_path / "nope.mp4"))
    bad = tmp_path / "bad.avi"
    bad.write_bytes(b"not a video")
    with pytest.raises(UserError, match="cannot be opened as a file"):
        CameraInstructorSource(str(bad))


def _realsense_depth_source_places_joints_on_the_depth_plane(tmp_path):
    tmp_path = Path(tmp_path)
    import cv2

    from stargazer.sensing.realsense import SoftwareRealSense

    cam = CameraModel.default()
    dev = SoftwareRealSense(cam.K, cam.size)
    cap = cv2.VideoCapture(str(require_data(DATA + "Megamind.avi", "opencv-doc")))
    frames = []
    for _ in range(12):
        ok, f = cap.read()
        frames.append(cv2.cvtColor(cv2.resize(f, cam.size), cv2.COLOR_BGR2RGB))
    plane = np.full((480, 640), 1600, np.uint16)           # everything 1.6 m along the optical axis
    lines = []
    # the device counts as failed after 3 s without a frame: longer than processing one takes
    src = CameraInstructorSource(None, cam, depth=dev.frames, log=lines.append, timeout=3.0, perception=_perception())
    try:
        assert src.wait_ready(60)
        t0 = time.monotonic()
        for k, f in enumerate(frames):
            dev.push(f, plane, k / 30)          # camera timestamps at 30 fps; the first comes unpaired
            # wait for the frame to be processed (a live camera would drop frames on a busy machine)
            assert wait_for(lambda: src.stats["processed"] >= k, 30)
        assert wait_for(lambda: src.ended, 30)
        states = src.poll(time.monotonic() - t0)
        body = [s for s in states if s.joints]
        assert len(body) >= 3
        for s in body:
            z = cam.to_camera(np.array(list(s.joints.values())))[:, 2]
            assert np.abs(z - 1.6).max() < 0.01
        assert len(lines) == 1 and "stopped delivering frames" in lines[0]
        assert src.poll(time.monotonic() - t0 + 1) == []
    finally:
        src.close()


@pytest.mark.slow
def test_realsense_depth_source_places_joints_on_the_depth_plane(tmp_path, spawn_child):
    pytest.importorskip("pyrealsense2", reason="pyrealsense2 needs libusb-1.0-0")
    _in_child(spawn_child, _realsense_depth_source_places_joints_on_the_depth_plane, tmp_path, "Megamind.avi")