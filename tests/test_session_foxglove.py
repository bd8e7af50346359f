"""session.mcap's foxglove.* channels: official schemas, FK-exact transforms, truncation, replay."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stargazer.planner.request import CameraRequest, PlanResult, fov_at
from stargazer.robot.keepout import KeepOut
from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics
from stargazer.session.outputs.foxglove import (CAMERA, LINKS, SENSING_CAMERA, TOPICS, FoxgloveOptions, FoxgloveScene,
                                                message_class, read_foxglove)
from stargazer.session.outputs.log import SessionLog, read_log, read_records

KIN = default_kinematics()


def _jpeg(w=320, h=180):
    import cv2

    img = np.zeros((h, w, 3), np.uint8)
    img[:, : w // 2] = (200, 30, 30)
    ok, buf = cv2.imencode(".jpg", img)
    assert ok
    return buf.tobytes()


def _take(path, seconds=3.0, flush_interval=0.5, sensing=None, finish=True):
    """A scene driven as the session drives it, on a 1 ms clock: director ticks at 30 Hz, planner at 10 Hz."""
    log = SessionLog(path, flush_interval=flush_interval)
    scene = FoxgloveScene(log, KIN, FoxgloveOptions(), size=(640, 360), props={"mug": [1.1, -0.42, 0.05]},
                          sensing_camera=sensing)
    ko = KeepOut()
    rng = np.random.default_rng(0)
    req = CameraRequest(shot="action", subject=np.array([1.2, 0.0, 0.05]), zoom=1.5, image_target=(0.5, 1 / 3))
    for i in range(int(seconds * 1000)):
        t = i / 1000
        q = NEUTRAL_Q + 0.2 * np.sin(t + np.arange(7))
        if i % 33 == 0:
            log.write("/cues", {"t": t, "flags": {}})
            joints = {"head": [1.75, 0.0, 0.6], "neck": [1.75, 0.0, 0.5], "shoulder_left": [1.75, -0.2, 0.45],
                      "wrist_left": [1.4, -0.1, 0.1 + 0.01 * rng.standard_normal()], "elbow_left": [1.6, -0.2, 0.25]}
            scene.observe("/instructor", {"t": t, "joints": joints})
            scene.observe("/instructor/truth", {"t": t, "joints": joints})
            ko.set_instructor(None)
            scene.robot(t, q)
        if i % 100 == 0:
            traj = np.array([q + 0.01 * k for k in range(11)])
            res = PlanResult(q=traj[1], dq=np.zeros(7), dt=0.1, trajectory=traj, status="ok", solve_ms=5.0)
            ko.spheres = [("head", np.array([1.75, 0.0, 0.6]), 0.25)]
            scene.plan(t, req, res, q, ko)
        if i % 200 == 0:
            scene.observe("/camera/frame", {"t": t, "index": i // 200, "zoom": 1.25})
            scene.image(t, _jpeg(), 1.25, (320, 180))
        if i == 1500:
            scene.observe("/session/event", {"t": t, "kind": "stop", "message": "keep-out: camera 0.2 m from head"})
            scene.observe("/director/shot", {"t": t, "shot": "object", "modifiers": {"framing": "tight"}, "cue": "point"})
    if finish:
        log.close()
    return log


def test_every_foxglove_message_decodes_with_the_official_schema(tmp_path):
    """What Foxglove does: build the classes from the schema in the file, decode, compare with the official classes."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from mcap.reader import make_reader

    path = tmp_path / "session.mcap"
    _take(path, seconds=2.0)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        seen: dict[str, int] = {}
        pools: dict[int, descriptor_pool.DescriptorPool] = {}
        for schema, channel, msg in reader.iter_messages():
            if channel.message_encoding == "json":
                continue
            assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
            assert TOPICS[channel.topic] == schema.name  # the documented schema per topic
            official = message_class(schema.name)()
            official.ParseFromString(msg.data)
            assert official.SerializeToString() == msg.data  # nothing unknown, nothing lost
            pool = pools.get(schema.id)
            if pool is None:  # from the file's own FileDescriptorSet, as a viewer does
                pool = pools[schema.id] = descriptor_pool.DescriptorPool()
                for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                    pool.Add(fd)
            cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            assert cls.FromString(msg.data).SerializeToString() == msg.data
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
    assert set(seen) == set(TOPICS), set(TOPICS) - set(seen)
    assert all(s.name.startswith(("foxglove.", "stargazer.")) for s in summary.schemas.values())

    by = {}
    for topic, _, m in read_foxglove(path):
        by.setdefault(topic, []).append(m)
    assert len(by["/tf"]) == pytest.approx(2.0 * 30, abs=1)  # every director tick of a 30 Hz loop
    ups = by["/scene/camera"][-1].entities
    frustum = next(e for e in ups if e.id == "frustum")
    assert frustum.frame_id == CAMERA and frustum.frame_locked
    # the frustum's corners open at the video's zoom (1.25, from /camera/frame), not the request's 1.5
    corner = frustum.lines[0].points[1]
    assert corner.x / corner.z == pytest.approx(-np.tan(fov_at(1.25) / 2), rel=1e-9)
    horizon = by["/scene/plan"][-1].entities[0].lines[0].points
    assert len(horizon) == 11
    logs = by["/session/log"]
    Log = message_class("foxglove.Log")
    assert [(m.level, m.message.split(":")[0]) for m in logs] == [(Log.WARNING, "stop"), (Log.INFO, "shot object (tight, standard, track) after cue point")]
    img, cal = by["/camera/image"][0], by["/camera/calibration"][0]
    assert img.format == "jpeg" and img.frame_id == CAMERA == cal.frame_id and (cal.width, cal.height) == (320, 180)
    assert cal.K[0] == pytest.approx(160 / np.tan(fov_at(1.25) / 2)) and cal.timestamp == img.timestamp
    import cv2

    assert cv2.imdecode(np.frombuffer(img.data, np.uint8), cv2.IMREAD_COLOR).shape == (180, 320, 3)
    names = {e.id for u in by["/scene/workcell"][:1] for e in u.entities}
    assert {"workbench", "props", "scenario_points"} <= names
    robot = {e.frame_id for e in by["/scene/robot"][0].entities}
    assert {name for name, _ in LINKS[:-1]} | {CAMERA} == robot


def _se3(tf):
    import pinocchio as pin

    r, p = tf.rotation, tf.translation
    return pin.SE3(pin.Quaternion(r.w, r.x, r.y, r.z).matrix(), np.array([p.x, p.y, p.z]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_transforms_agree_with_pinocchio_fk(tmp_path, seed):
    """Composing /tf from ``base`` gives every link and the camera where pinocchio puts them, to 1e-6 m."""
    rng = np.random.default_rng(seed)
    lim = KIN.limits
    q = lim.lower + (lim.upper - lim.lower) * rng.random(7)
    T_sense = np.eye(4)
    T_sense[:3, 3] = [2.0, 0.5, 1.2]
    log = SessionLog(tmp_path / "s.mcap")
    scene = FoxgloveScene(log, KIN, sensing_camera=T_sense)
    msg = scene.transforms(1.0, q)
    log.close()
    world = {"base": np.eye(4)}
    parents = {tf.child_frame_id: tf for tf in msg.transforms}
    assert len(parents) == len(msg.transforms)  # each frame has one parent

    def resolve(name):
        if name not in world:
            tf = parents[name]
            world[name] = resolve(tf.parent_frame_id) @ _se3(tf).homogeneous
        return world[name]

    for name, _ in LINKS:
        T = resolve(name)
        ref = KIN.frame_pose(q, name)
        assert np.abs(T[:3, 3] - ref[:3, 3]).max() < 1e-6, name
        assert np.abs(T[:3, :3] - ref[:3, :3]).max() < 1e-6, name
    cam = resolve(CAMERA)
    ref = KIN.camera_pose(q)  # OpenCV axes: +z forward, +x right, +y down
    assert np.abs(cam - ref).max() < 1e-6
    assert np.allclose(resolve(SENSING_CAMERA), T_sense)


def test_truncated_log_opens_up_to_its_last_complete_chunk(tmp_path):
    """A SIGKILL leaves whole chunks and maybe part of one: every message of the whole chunks decodes."""
    from mcap.reader import make_reader

    path = tmp_path / "session.mcap"
    _take(path, seconds=3.0, flush_interval=0.25)
    data = path.read_bytes()
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 8  # flushed every 0.25 s of session time, the foxglove channels too
    cut_path = tmp_path / "cut.mcap"

    def opened(n_bytes):
        cut_path.write_bytes(data[:n_bytes])
        return list(read_records(cut_path)), list(read_foxglove(cut_path))

    # the messages each chunk ends with (cumulative): what a cut anywhere after it must still give
    ends = sorted(c.chunk_start_offset + c.chunk_length for c in chunks)
    upto = {end: len(opened(end)[0]) for end in ends}
    assert all(a < b for a, b in zip(list(upto.values()), list(upto.values())[1:]))  # each chunk adds messages
    for cut in np.linspace(200, len(data) - 1, 25).astype(int):
        records, fox = opened(cut)  # decodes with the official classes, never raises
        whole = [e for e in ends if e <= cut]
        assert len(records) == (upto[whole[-1]] if whole else 0)
        assert len(fox) == sum(1 for ch, _, _ in records if ch.message_encoding == "protobuf")
        if whole and whole[-1] >= ends[len(ends) // 2]:
            assert {"/tf", "/scene/workcell", "/scene/robot", "/scene/instructor"} <= {t for t, _, _ in fox}


def test_json_readers_skip_the_protobuf_channels(tmp_path):
    path = tmp_path / "session.mcap"
    _take(path, seconds=1.0)
    topics = {r.topic for r in read_log(path)}
    assert topics == {"/cues"}


def test_disabled_writes_nothing_and_errors_go_to_faults(tmp_path):
    log = SessionLog(tmp_path / "s.mcap")
    off = FoxgloveScene(log, KIN, FoxgloveOptions(enabled=False))
    off.robot(0.0, NEUTRAL_Q)
    off.observe("/instructor", {"t": 0.0, "joints": {"head": [1, 0, 0]}})
    assert off.image_spec(0, 15.0) is None
    faults = []
    on = FoxgloveScene(log, KIN, faults=lambda t, where, err: faults.append((t, where, type(err).__name__)))
    on.robot(0.5, np.zeros(3))  # a bad configuration: reported, the take goes on
    on.observe("/instructor", {"t": 0.7, "joints": {"head": "nowhere", "neck": [1.7, 0.0, float("nan")]}})
    log.close()
    assert faults == [(0.5, "foxglove", faults[0][2])]
    assert not any(t.startswith("/tf") for t in log.counts)
    assert log.counts.get("/scene/instructor") == 1  # bad joints are skipped, the rest drawn


def test_image_spec_keeps_every_nth_frame_small():
    scene = FoxgloveScene(None, KIN, FoxgloveOptions(image_fps=5.0, image_width=320), size=(640, 360))
    kept = [i for i in range(30) if scene.image_spec(i, 15.0)]
    assert kept == list(range(0, 30, 3))
    assert scene.image_spec(0, 15.0) == (320, 180, 60)


def test_the_shipped_layout_names_only_what_a_take_writes():
    """Every topic and message path of foxglove_layout.json exists in session.mcap's schemas."""
    from importlib import resources

    from stargazer.session.outputs import log as json_log

    layout = json.loads(resources.files("stargazer.session.outputs").joinpath("foxglove_layout.json").read_text())
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)  # every panel placed, none missing
    kinds = {name.split("!")[0] for name in panels}
    assert {"3D", "Image", "Plot", "StateTransitions", "RosOut"} <= kinds
    for name, cfg in panels.items():
        for topic in cfg.get("topics", {}):
            assert topic in TOPICS, (name, topic)
        image = cfg.get("imageMode", {})
        for key in ("imageTopic", "calibrationTopic"):
            if key in image:
                assert TOPICS[image[key]] in ("foxglove.CompressedImage", "foxglove.CameraCalibration")
        for path in cfg.get("paths", []):
            topic, *fields = path["value"].split(".")
            schema = json_log.TOPICS[topic]
            assert fields[0] in schema["properties"], path["value"]
        if "topicToRender" in cfg:
            assert TOPICS[cfg["topicToRender"]] == "foxglove.Log"


def test_sensing_camera_flag_puts_its_calibrated_pose_on_tf(tmp_path):
    """``--sensing-camera FILE``: the pose from ``stargazer calibrate extrinsics`` is a /tf frame; a file without one
    is a one-line located error before the take starts."""
    import argparse

    from stargazer.errors import UserError
    from stargazer.sensing.calibration import save_calibration
    from stargazer.session.cli_run import add_arguments, config_from_args

    T = np.eye(4)
    T[:3, 3] = [2.1, -0.4, 1.3]
    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    good, bare = tmp_path / "sensing.yaml", tmp_path / "intrinsics.yaml"
    save_calibration(good, K, np.zeros(5), (640, 480), T)
    save_calibration(bare, K, np.zeros(5), (640, 480))
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--scenario", "smoke", "--out", str(tmp_path / "o"), "--sensing-camera", str(good),
                              "--log-images", "2"])
    cfg = config_from_args(args)
    assert cfg.foxglove.enabled and cfg.foxglove.image_fps == 2.0
    log = SessionLog(tmp_path / "s.mcap")
    scene = FoxgloveScene.for_session(log, KIN, cfg, source=None)
    msg = scene.transforms(0.0, NEUTRAL_Q)
    log.close()
    tf = next(x for x in msg.transforms if x.child_frame_id == SENSING_CAMERA)
    assert (tf.parent_frame_id, tf.translation.x, tf.translation.y, tf.translation.z) == ("base", 2.1, -0.4, 1.3)
    args = parser.parse_args(["--scenario", "smoke", "--out", str(tmp_path / "o"), "--sensing-camera", str(bare)])
    with pytest.raises(UserError, match="T_base_camera"):
        config_from_args(args)
    off = config_from_args(parser.parse_args(["--scenario", "smoke", "--out", str(tmp_path / "o"), "--no-foxglove"]))
    assert not off.foxglove.enabled


def test_preview_tool_resolves_the_scene_from_the_file_alone(tmp_path):
    """tools/foxglove_preview.py: every entity's frame resolves through /tf, and the scene is drawn."""
    import subprocess
    import sys
    from pathlib import Path

    path = tmp_path / "session.mcap"
    _take(path, seconds=1.5)
    tool = Path(__file__).resolve().parents[1] / "tools" / "foxglove_preview.py"
    out = tmp_path / "preview.png"
    proc = subprocess.run([sys.executable, str(tool), str(path), "--t", "1.2", "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > 10_000
    for topic in ("/scene/robot", "/scene/camera", "/scene/instructor", "/camera/image"):
        assert topic in proc.stdout
