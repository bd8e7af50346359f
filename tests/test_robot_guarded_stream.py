"""One guarded 1 kHz stream for the session and the robot node: the same policy on both paths."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from conftest import wait_for
from stargazer.cues.cueset import Cues
from stargazer.robot.guarded_stream import CHECK_EVERY, GuardedStream
from stargazer.robot.keepout import KeepOut
from stargazer.robot.kinematics import NEUTRAL_Q, default_kinematics
from stargazer.session.nodes import RobotConfig, RobotNode
from stargazer.session.nodes.transport import LocalBus
from stargazer.session.watchdog import Watchdog

DT = 0.001


class _Arm:
    name = "recording"

    def __init__(self, fail_between=None):
        self.q, self.fail_between, self.t = [], fail_between, 0.0

    def start(self, q0):
        self.last = np.asarray(q0, float)

    def command(self, q, dq):
        self.t += DT
        if self.fail_between and self.fail_between[0] <= self.t < self.fail_between[1]:
            raise RuntimeError("link down")
        self.q.append(np.array(q))
        self.last = np.array(q)

    def state(self):
        from stargazer.robot.backend import JointState

        return JointState(self.t, self.last.copy(), np.zeros(7))

    def recover(self):
        pass

    def stop(self):
        pass


def _target(kin):
    q1 = np.array(NEUTRAL_Q, float)
    q1[0] += 0.5  # the base turns: the camera sweeps sideways
    return q1


def _run(stream, t0, seconds):
    n0 = int(round(t0 / DT))
    for k in range(int(round(seconds / DT))):
        stream.update((n0 + k + 1) * DT)
    return t0 + seconds


def test_camera_moving_into_the_head_stops_and_resumes_once_the_target_is_clear():
    kin = default_kinematics()
    events = []
    keepout = KeepOut(head=0.25, hands=0.08)
    stream = GuardedStream(_Arm(), kin, NEUTRAL_Q, keepout=keepout, events=lambda t, k, m, **e: events.append((t, k, m)))
    q1 = _target(kin)
    head = kin.camera_pose(q1)[:3, 3]  # the head is where the camera is going
    keepout.set_instructor(Cues(t=0.0, points={"head": head}))
    stream.set_target(q1)
    t = _run(stream, 0.0, 3.0)
    stops = [e for e in events if e[1] == "stop"]
    assert len(stops) == 1 and "keepout" in stops[0][2] and stream.stopped
    # never inside the sphere by its own motion: the arm stopped on the way in
    p = kin.camera_pose(stream.q)[:3, 3]
    assert np.linalg.norm(p - head) > 0.1
    t = _run(stream, t, 1.0)
    assert stream.stopped  # its target is still inside the sphere
    keepout.set_instructor(Cues(t=t))  # the instructor stepped back
    t = _run(stream, t, 0.3 + 2 * CHECK_EVERY * DT)
    assert not stream.stopped and events[-1][1] == "resume"


def test_a_silent_input_stops_on_the_100_sample_grid_and_fresh_inputs_resume_it():
    kin = default_kinematics()
    wd = Watchdog(timeouts={"plan": 0.5}, resume_after=0.2)
    events = []
    stream = GuardedStream(_Arm(), kin, NEUTRAL_Q, watchdog=wd, events=lambda t, k, m, **e: events.append((t, k, m)))
    stream.set_target(_target(kin))
    wd.feed("plan", 0.0)
    _run(stream, 0.0, 1.0)
    (t_stop, kind, msg), = [e for e in events if e[1] == "stop"]
    assert "no input from plan" in msg and 0.5 < t_stop <= 0.6 + 1e-9
    assert round(t_stop / DT) % CHECK_EVERY == 0
    t = 1.0
    for _ in range(10):  # the input is back, fed every 0.1 s
        wd.feed("plan", t)
        t = _run(stream, t, 0.1)
    (t_res, _, _), = [e for e in events if e[1] == "resume"]
    assert 1.2 <= t_res <= 1.4 and not stream.stopped


def test_a_failing_backend_stops_the_stream_and_it_resyncs_at_the_measured_position():
    kin = default_kinematics()
    arm = _Arm(fail_between=(0.3, 0.32))  # the arm's own clock: 1 ms per command it is sent
    events, faults = [], []
    stream = GuardedStream(arm, kin, NEUTRAL_Q, events=lambda t, k, m, **e: events.append((t, k, m)),
                           faults=lambda t, where, err: faults.append(where))
    stream.set_target(_target(kin))
    _run(stream, 0.0, 2.0)
    kinds = [e[1] for e in events]
    assert kinds[:3] == ["stop", "recover", "resume"] and "backend" in events[0][2]
    assert faults and not stream.stopped
    assert sum(stream.counts.values()) == 0


def test_the_end_of_a_take_brakes_to_rest_and_logs_every_sample():
    kin = default_kinematics()
    log = []
    arm = _Arm()
    stream = GuardedStream(arm, kin, NEUTRAL_Q, write=lambda topic, msg: log.append(msg))
    stream.set_target(_target(kin))
    _run(stream, 0.0, 0.5)
    assert np.abs(stream.dq).max() > 0.01  # moving
    assert stream.finish(0.5)
    assert np.abs(stream.dq).max() < 1e-9 and stream.stopped
    logged = [row for m in log for row in m["q"]]
    assert len(logged) == len(arm.q) > 500
    assert np.allclose(np.array(logged), np.array(arm.q), atol=1e-9)  # 1e-9 rad: the log re-checks exactly


def test_the_robot_node_stops_for_the_instructor_s_head_like_the_session():
    """The robot node takes the head from the director's cues and re-checks it every 10 ms."""
    kin = default_kinematics()
    bus = LocalBus()
    events = []
    robot = RobotNode(bus, _Arm(), config=RobotConfig(plan_timeout=5.0), kin=kin, quiet=True)
    stop = threading.Event()
    th = threading.Thread(target=lambda: robot.run(stop=stop))
    th.start()
    try:
        assert wait_for(lambda: robot.stream is not None, 10)
        q1 = _target(kin)
        head = kin.camera_pose(q1)[:3, 3]
        bus.publish("cues", Cues(t=0.0, points={"head": head}).to_dict())
        bus.publish("cues", {"points": "not a dict"})  # malformed: counted
        bus.publish("plan", {"t": 0.0, "seq": 1, "q": q1.tolist(), "dq": [0.0] * 7})
        assert wait_for(lambda: any(e["kind"] == "stop" for e in robot.events), 10)
        stop_ev = next(e for e in robot.events if e["kind"] == "stop")
        assert "keepout" in stop_ev["message"]
        assert robot.stats["cues_malformed"] == 1
    finally:
        stop.set()
        th.join(10)
    assert robot.summary()["limit_violations"] == 0


def test_stage_contracts_fill_in_what_a_stage_does_not_do():
    from stargazer.session.stages import as_detector, as_planner, as_source

    class Frames:  # a source with only poll(), name and duration
        name, duration = "mine", 1.0

        def poll(self, t):
            return []

    src = as_source(Frames())
    assert src.truth(0.5) is None and src.expected(0.5) is None and src.cues_at(0.5) is None
    assert src.provides_cues is False and src.live is False and src.stats == {} and src.sensor_model() is None
    assert src.poll(0.1) == [] and src.name == "mine"

    class OneArg:
        def update(self, state):
            return ("cues", state)

    det = as_detector(OneArg())
    assert det.update("frame", camera_position=np.zeros(3)) == ("cues", "frame")

    class P:
        class config:
            dt = 0.05

        def reset(self, q):
            pass

        def update(self, inp):
            return None

    planner = as_planner(P())
    assert planner.period == pytest.approx(0.05) and planner.follows_horizon is True


def test_the_command_line_reads_backends_and_planners_from_their_registries():
    import argparse

    from stargazer.errors import UserError
    from stargazer.planner.registry import PLANNERS, make_planner
    from stargazer.robot.registry import BACKENDS, make_backend
    from stargazer.session import cli_run

    p = argparse.ArgumentParser()
    cli_run.add_arguments(p)
    choices = {a.dest: a.choices for a in p._actions if a.choices}
    assert choices["backend"] == sorted(BACKENDS) and choices["planner"] == sorted(PLANNERS)
    with pytest.raises(UserError, match="unknown backend 'kuka'"):
        make_backend("kuka")
    with pytest.raises(UserError, match="unknown planner"):
        make_planner("rrt", default_kinematics())
    assert make_planner("baseline", default_kinematics()).follows_horizon is False
