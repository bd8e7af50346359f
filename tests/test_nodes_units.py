"""Node pieces on the in-process bus: lockstep frames equal the scenario's, restarts, malformed input,
the robot node braking when plans stop and resuming when they return."""

import threading
import time

import numpy as np
import pytest

from conftest import wait_for
from stargazer.session.nodes import BusMonitor, BusSource, RobotConfig, RobotNode, SensorsNode
from stargazer.session.schedule import tick_times as _director_ticks
from stargazer.session.inputs import ScenarioSource
from stargazer.session.nodes.transport import LocalBus


def _ticks(rate, until):
    out = []
    for t in _director_ticks(rate):
        if t >= until:
            return out
        out.append(t)


def test_director_tick_times_follow_the_session_schedule():
    ts = _ticks(30.0, 0.2)
    assert ts == [0.0, 0.033, 0.067, 0.1, 0.133, 0.167]


def test_lockstep_source_hands_the_director_exactly_the_scenario_frames():
    bus = LocalBus()
    src = BusSource(bus, lockstep=True, wait_s=0.5)
    sensors = SensorsNode(bus, ScenarioSource("smoke", seed=0), pace=0.0, wait_director=False, duration=3.0, quiet=True)
    sensors.run(stop=threading.Event())
    ref = ScenarioSource("smoke", seed=0)
    n = 0
    for t in _ticks(30.0, 3.0):
        got = [s.to_dict() for s in src.poll(t)]
        want = [s.to_dict() for s in ref.poll(t)]
        assert got == want, f"frames differ at t={t}"
        assert src.expected(t) == ref.expected(t)
        n += len(got)
    assert n > 60 and src.stats["stalls"] == 0
    # the end-of-take clock was seen
    src.poll(3.0)
    assert src.ended


def test_lockstep_waits_for_a_late_clock_and_gives_up_after_its_timeout():
    bus = LocalBus()
    src = BusSource(bus, lockstep=True, wait_s=0.3)
    t0 = time.monotonic()
    assert src.poll(0.0) == []
    assert time.monotonic() - t0 >= 0.29 and src.stats["stalls"] == 1

    frame = {"t": 0.01, "joints": {"head": [1.7, 0.0, 0.4]}, "seq": 1, "tp": 0.033, "run": "a"}

    def later():
        time.sleep(0.1)
        bus.publish("instructor", frame)
        bus.publish("clock", {"t": 0.033, "seq": 1, "run": "a", "sent": 1.0})

    threading.Thread(target=later).start()
    got = src.poll(0.033)
    assert [s.t for s in got] == [0.01] and src.stats["stalls"] == 1


def test_a_restarted_sensors_node_is_rebased_onto_the_session_clock():
    bus = LocalBus()
    src = BusSource(bus, lockstep=True, wait_s=0.2)
    head = {"head": [1.7, 0.0, 0.4]}
    bus.publish("instructor", {"t": 0.9, "joints": head, "seq": 1, "tp": 1.0, "run": "a"})
    bus.publish("clock", {"t": 1.0, "seq": 1, "run": "a", "sent": 1.0})
    assert [s.t for s in src.poll(1.0)] == [0.9]
    # the sensors node restarts: its clock starts again at 0
    bus.publish("instructor", {"t": 0.0, "joints": head, "seq": 1, "tp": 0.0, "run": "b"})
    bus.publish("clock", {"t": 0.0, "seq": 1, "run": "b", "sent": 2.0})
    bus.publish("instructor", {"t": 0.03, "joints": head, "seq": 2, "tp": 0.033, "run": "b"})
    bus.publish("clock", {"t": 0.033, "seq": 2, "run": "b", "sent": 2.1})
    got = src.poll(1.033)
    assert src.stats["sensor_restarts"] == 1
    assert [round(s.t, 3) for s in got] == [1.033]
    assert [round(s.t, 3) for s in src.poll(1.066)] == [1.063]


def test_malformed_frames_and_clocks_are_counted_and_dropped():
    bus = LocalBus()
    src = BusSource(bus, lockstep=False)
    bus.publish("instructor", {"joints": {}})                       # no t
    bus.publish("instructor", {"t": "soon", "joints": {}})          # not a number
    bus.publish("instructor", {"t": 1.0, "joints": {"head": [1, 2, 3]}, "seq": "x"})
    bus.publish("clock", {"seq": 3})
    bus.publish("clock", {"t": float("nan")})
    bus.publish("instructor", {"t": 1.0, "joints": {"head": [1.7, 0.0, 0.4]}})
    assert src.stats["dropped_malformed"] == 5
    got = src.poll(2.5)
    assert len(got) == 1 and got[0].t == 2.5  # live mode stamps frames with the session clock


def test_bus_monitor_forwards_session_output_and_validates_controls():
    bus = LocalBus()
    mon = BusMonitor(bus)
    seen = []
    for topic in ("tick", "shot", "tree"):
        bus.subscribe(topic, lambda tp, m: seen.append(tp))
    mon.publish("tick", {"t": 0.0, "statuses": {}})
    mon.publish("shot", {"t": 0.0, "shot": "action"})
    mon.publish("tree", {"name": "root", "type": "Selector", "children": []})
    mon.publish("frame", b"jpeg")  # the director has no camera: ignored
    assert seen == ["tick", "shot", "tree"] and mon.tree["name"] == "root"
    bus.publish("control", {"kind": "inject", "cue": "raise_hand", "duration": 0.5})
    bus.publish("control", {"kind": "explode"})
    bus.publish("control", {"kind": "inject", "cue": "no_such_cue"})
    cs = mon.controls()
    assert [(c.kind, c.cue) for c in cs] == [("inject", "raise_hand")] and mon.stats["dropped_malformed"] == 2
    assert mon.controls() == []


class _RecordingBackend:
    """The contract's shape with the real kinematics behind it (PyBullet is exercised in the e2e tests)."""

    name = "recording"

    def __init__(self):
        self.q = []

    def start(self, q0):
        self.q.append(np.asarray(q0, float))

    def command(self, q, dq):
        self.q.append(np.asarray(q, float))

    def state(self):
        return None

    def stop(self):
        pass


def test_robot_node_brakes_when_plans_stop_and_resumes_when_they_return():
    from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics
    from stargazer.robot.limits_check import LimitMonitor

    kin = default_kinematics()
    bus = LocalBus()
    backend = _RecordingBackend()
    states = []
    bus.subscribe("robot/state", lambda tp, m: states.append(m))
    robot = RobotNode(bus, backend, config=RobotConfig(plan_timeout=0.2, resume_after=0.1), kin=kin, quiet=True)
    stop = threading.Event()
    th = threading.Thread(target=lambda: robot.run(stop=stop))
    th.start()
    q0 = np.asarray(NEUTRAL_Q, float)
    try:
        assert wait_for(lambda: robot.stream is not None)  # started (imports take a while on a busy machine)

        def plans(seconds, seq0):
            for k in range(int(seconds * 20)):
                q = q0 + 0.3 * np.sin(0.5 * (seq0 + k) / 20.0) * np.array([1, 0.5, 0, 0.5, 0, 0.5, 1.0])
                bus.publish("plan", {"t": 0.0, "seq": seq0 + k, "q": q.tolist(), "dq": [0.0] * 7, "sent": time.time()})
                time.sleep(0.05)
        plans(1.0, 1)
        assert not robot.smoother.stopped
        time.sleep(0.6)             # the director went away
        assert robot.smoother.stopped and robot.stats["stops"] == 1
        time.sleep(0.8)
        assert states[-1]["stopped"] and np.allclose(states[-1]["dq"], 0.0, atol=1e-6)
        bus.publish("plan", {"q": [0.0] * 3})                       # malformed: dropped
        bus.publish("plan", {"q": [float("nan")] * 7})
        plans(0.8, 100)             # it came back
        assert not robot.smoother.stopped and robot.stats["resumes"] == 1
    finally:
        stop.set()
        th.join(10)
    summary = robot.summary()
    assert summary["plans_malformed"] == 2
    assert summary["limit_violations"] == 0 and summary["gate_blocked"] == 0
    # re-check the stream the backend got, independently, at 1 kHz
    mon = LimitMonitor(kin.limits)
    for q in backend.q:
        mon.observe(q)
    assert sum(mon.counts.values()) == 0
    assert len(backend.q) > 1500 and np.ptp(np.array(backend.q)[:, 0]) > 0.05
    assert summary["latency_ms"]["plan_p50"] is not None and summary["latency_ms"]["plan_p50"] < 200


def test_monitor_node_serves_bus_messages_and_publishes_its_controls():
    import httpx

    from stargazer.session.nodes import MonitorNode

    bus = LocalBus()
    controls = []
    bus.subscribe("control", lambda tp, m: controls.append(m))
    node = MonitorNode(bus, port=0, quiet=True)
    stop = threading.Event()
    th = threading.Thread(target=lambda: node.run(stop=stop))
    th.start()
    try:
        assert wait_for(lambda: node._started)
        bus.publish("shot", {"t": 1.0, "shot": "point", "kind": "object", "modifiers": {}, "movement": "track"})
        bus.publish("tick", {"t": 1.0, "statuses": {"root": "RUNNING"}, "blackboard_changes": {"shot": "point"}})
        st = httpx.get(node.server.url + "state", timeout=5).json()
        assert st["shot"]["kind"] == "object" and st["statuses"] == {"root": "RUNNING"}
        assert httpx.post(node.server.url + "control", json={"kind": "inject", "cue": "raise_hand"}, timeout=5).status_code == 200
        assert wait_for(lambda: controls)
        assert controls[0]["kind"] == "inject" and controls[0]["cue"] == "raise_hand"
    finally:
        stop.set()
        th.join(10)


def test_node_command_reports_bad_input_without_a_traceback(capsys):
    from stargazer.cli import main

    assert main(["node", "director", "--tree", "no-such-tree.yaml"]) == 2
    assert "no-such-tree.yaml: no such tree file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["node", "robot", "--connect", "127.0.0.1:7447"])
    assert exc.value.code == 2 and "tcp/127.0.0.1:7447" in capsys.readouterr().err


class _PictureSource:
    """A live source with a picture and no instructor: what ``node sensors --camera`` sees in an empty room."""

    live = True
    duration = 1.0

    def __init__(self):
        self.img = np.zeros((48, 64, 3), np.uint8)
        self.img[:, :32] = (255, 0, 0)  # left half red (RGB)
        self.calls = 0

    def poll(self, t):
        return []

    def preview(self):
        self.calls += 1
        return self.img

    def expected(self, t):
        return None

    def close(self):
        pass


def test_sensors_node_camera_picture_reaches_the_monitor_node_and_bad_pictures_are_dropped():
    import base64

    import cv2
    import httpx

    from stargazer.session.nodes import MonitorNode

    bus = LocalBus()
    monitor = MonitorNode(bus, port=0, quiet=True, preview=False)
    stop = threading.Event()
    th = threading.Thread(target=lambda: monitor.run(stop=stop))
    th.start()
    try:
        assert wait_for(lambda: monitor._started)
        assert httpx.get(monitor.server.url + "sensing.jpg", timeout=5).status_code == 204  # nothing yet
        src = _PictureSource()
        sent = []
        bus.subscribe("sensing", lambda tp, m: sent.append(m))
        stats = SensorsNode(bus, src, pace=0.0, wait_director=False, quiet=True, preview_fps=5.0).run()
        assert stats["ticks"] == 30 and stats["previews"] == 5 == len(sent) == src.calls  # 5 Hz of a 30 Hz tick
        assert [m["t"] for m in sent] == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8])
        assert monitor.stats["sensing"] == 5
        r = httpx.get(monitor.server.url + "sensing.jpg", timeout=5)
        assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
        bgr = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
        assert bgr.shape == (48, 64, 3)
        assert bgr[24, 10, 2] > 200 and bgr[24, 10, 0] < 60 and bgr[24, 50].max() < 60  # red stays left
        before = monitor.stats["dropped_malformed"]
        png = base64.b64encode(cv2.imencode(".png", bgr)[1].tobytes()).decode()
        for bad in ({"t": 1}, {"jpeg": 5}, {"jpeg": "not base64!"}, {"jpeg": png},
                    {"jpeg": "A" * (MonitorNode.max_sensing_chars + 4)}):
            bus.publish("sensing", bad)
        assert monitor.stats["dropped_malformed"] - before == 5 and monitor.stats["sensing"] == 5
        assert httpx.get(monitor.server.url + "sensing.jpg", timeout=5).content == r.content  # the last good one stays
        quiet = SensorsNode(bus, _PictureSource(), pace=0.0, wait_director=False, quiet=True, preview_fps=0).run()
        assert "previews" not in quiet and monitor.stats["sensing"] == 5
    finally:
        stop.set()
        th.join(10)
