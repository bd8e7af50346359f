"""Four node processes on loopback Zenoh: the take's decisions equal the in-process run's; the robot
node brakes when its director peer disconnects and resumes when it comes back; malformed payloads
on the bus are counted and dropped."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import free_port, wait_for
from stargazer.session.nodes.transport import ZenohBus

SCENARIO, DURATION = "smoke", 7.0
TICK = 1.0 / 30.0


def node(role, *args, log):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "stargazer", "node", role, *args], stdout=log, stderr=subprocess.STDOUT,
                            env=env)


def stop_all(procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


IN_PROCESS = f"""
import json, sys
from stargazer.session import SessionConfig, build_session
from stargazer.session import resolve_tree
cfg = SessionConfig(tree=str(resolve_tree("trees/stargazer.yaml")), out=sys.argv[1], video=False, timeline=False,
                    progress=False, duration={DURATION}, scenario_name="{SCENARIO}")
r = build_session(cfg).run()
print("DECISIONS " + json.dumps([[m["t"], m["kind"], m["shot"]] for m in r.records["/director/shot"]]))
"""


@pytest.mark.slow
@pytest.mark.timeout(150)
@pytest.mark.parametrize("secure", [False, True], ids=["plain", "secured"])
def test_four_nodes_on_loopback_decide_like_the_in_process_run(tmp_path, secure):
    """Secured: every node over Zenoh TLS with its own certificate and the access rules (no preview: lean)."""
    import httpx

    port, prefix = free_port(), f"t/e2e{os.getpid()}"
    z = ["--prefix", prefix]
    proto, probe_cred = "tcp", None
    if secure:
        from stargazer.session.nodes import security

        security.init(tmp_path / "certs")
        z += ["--secure", str(tmp_path / "certs")]
        proto, probe_cred = "tls", security.load(tmp_path / "certs", "monitor")  # the probe reads what a monitor may
    log = open(tmp_path / "nodes.log", "w")
    procs = []
    probe = None
    try:
        # the reference: the same tree and scenario in one process, meanwhile
        ref = subprocess.Popen([sys.executable, "-c", IN_PROCESS, str(tmp_path / "ip")], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True)
        procs.append(ref)
        robot = node("robot", "--listen", f"{proto}/127.0.0.1:{port}", "--out", str(tmp_path / "robot"), *z, log=log)
        procs.append(robot)
        conn = ["--connect", f"{proto}/127.0.0.1:{port}", *z]
        mon = node("monitor", *conn, *(["--no-preview"] if secure else []), log=log)
        director = node("director", *conn, "--out", str(tmp_path / "director"), log=log)
        procs += [mon, director]
        probe = ZenohBus(prefix=prefix, connect=[f"{proto}/127.0.0.1:{port}"], secure=probe_cred)
        shots, states, beats = [], [], {}
        probe.subscribe("shot", lambda t, m: shots.append(m))
        probe.subscribe("robot/state", lambda t, m: states.append(m))
        probe.subscribe("heartbeat", lambda t, m: beats.__setitem__(m["node"], m))
        assert wait_for(lambda: "monitor" in beats and beats["monitor"].get("url"), 60), "monitor node did not come up"
        url = beats["monitor"]["url"]
        sensors = node("sensors", "--scenario", SCENARIO, "--duration", str(DURATION), "--fast", *conn, log=log)
        procs.append(sensors)
        assert sensors.wait(timeout=120) == 0
        assert director.wait(timeout=120) == 0, (tmp_path / "nodes.log").read_text()[-3000:]
        # what the monitor node shows came over the bus from the director
        st = httpx.get(url + "state", timeout=5).json()
        assert st["tree"] is not None and st["statuses"] and st["shot"]["kind"] == shots[-1]["kind"]
        # and its camera preview is drawn there, from the robot's state on the bus
        if not secure:
            assert wait_for(lambda: httpx.get(url + "frame.jpg", timeout=5).status_code == 200, 30), "no preview"
            assert httpx.get(url + "frame.jpg", timeout=5).content[:2] == b"\xff\xd8"
        out, _ = ref.communicate(timeout=120)
        expected = json.loads(out.split("DECISIONS ", 1)[1])
    finally:
        if probe is not None:
            probe.close()
        stop_all(procs)
        log.close()
    got = [[m["t"], m["kind"], m["shot"]] for m in shots]
    assert [g[1:] for g in got] == [e[1:] for e in expected], f"over Zenoh {got}, in process {expected}"
    assert all(abs(g[0] - e[0]) <= TICK + 1e-6 for g, e in zip(got, expected))
    assert len(expected) >= 3  # the slice really has decisions in it (hold -> action -> ...)
    # the director's own log has the same decisions as the bus
    from stargazer.session.outputs.log import read_topics

    logged = read_topics(tmp_path / "director" / "session.mcap", ["/director/shot"])["/director/shot"]
    assert [[m["t"], m["kind"], m["shot"]] for m in logged] == got
    # the robot followed the plans at 1 kHz within every limit
    summary = json.loads((tmp_path / "robot" / "robot_metrics.json").read_text())
    assert summary["limit_violations"] == 0 and summary["gate_blocked"] == 0
    assert summary["plans"] >= 0.8 * DURATION * 10
    if secure:  # every link the robot accepted showed one of the take's certificates
        peers = summary["security"]["peers"]
        assert {"director", "sensors", "monitor"} <= set(peers) <= set(security.ROLES), peers
    q = np.array([s["q"] for s in states])
    assert len(q) > 100 and np.max(np.ptp(q, axis=0)) > 0.05, "the arm did not move"


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_robot_node_stops_when_its_director_peer_disconnects_and_resumes_when_it_returns(tmp_path):
    from stargazer.robot.kinematics import NEUTRAL_Q

    port, prefix = free_port(), f"t/back{os.getpid()}"
    log = open(tmp_path / "robot.log", "w")
    # the plan timeout is 10 plan periods: a loaded machine that delays a few 10 Hz plans is not a lost director
    robot = node("robot", "--listen", f"tcp/127.0.0.1:{port}", "--prefix", prefix, "--plan-timeout", "1.0",
                 "--out", str(tmp_path / "robot"), log=log)
    watcher = None
    q0 = np.asarray(NEUTRAL_Q, float)
    seq = [0]
    states, marks = [], []

    def director_peer(seconds):
        """A director peer: opens a Zenoh session, streams plans at 10 Hz, then disconnects."""
        bus = ZenohBus(prefix=prefix, connect=[f"tcp/127.0.0.1:{port}"])
        try:
            t0 = time.time()
            while time.time() - t0 < seconds:
                seq[0] += 1
                a = 0.4 * np.sin(seq[0] / 10.0)
                q = q0 + a * np.array([1.0, 0.4, 0.0, 0.4, 0.0, 0.4, 1.0])
                bus.publish("plan", {"t": seq[0] / 10, "seq": seq[0], "q": q.tolist(), "dq": [0.0] * 7,
                                     "status": "ok", "sent": time.time()})
                time.sleep(0.1)
            marks.append(len(states))
            # malformed payloads on the robot's topic: counted and dropped, never a command
            bus.session.put(f"{prefix}/plan", b"\x00not json")
            bus.session.put(f"{prefix}/plan", b"[1, 2, 3]")
            bus.session.put(f"{prefix}/plan", b'{"q": [1, 2, 3]}')
            time.sleep(0.2)
        finally:
            bus.close()

    try:
        watcher = ZenohBus(prefix=prefix, connect=[f"tcp/127.0.0.1:{port}"])
        watcher.subscribe("robot/state", lambda t, m: states.append(m))
        assert wait_for(lambda: len(states) > 10, 40), "robot node did not come up"
        n0 = len(states)
        director_peer(2.5)
        assert not any(s["stopped"] for s in states[n0 + 50:marks[-1]])  # following the plans
        moving = max(np.abs(np.array(s["dq"])).max() for s in states[n0:marks[-1]])
        # the peer is gone: the arm brakes to rest, jerk-limited
        assert wait_for(lambda: states[-1]["stopped"], 5.0)
        assert wait_for(lambda: np.abs(np.array(states[-1]["dq"])).max() < 1e-9, 5.0)
        n_stopped = len(states)
        director_peer(3.0)  # it comes back (a new Zenoh session)
        assert any(not s["stopped"] for s in states[n_stopped:]), "the arm did not resume"
        assert wait_for(lambda: states[-1]["stopped"], 5.0)  # and gone again: a second stop
        assert moving > 1e-3
    finally:
        if watcher is not None:
            watcher.close()
        stop_all([robot])
        log.close()
    summary = json.loads((tmp_path / "robot" / "robot_metrics.json").read_text())
    assert summary["limit_violations"] == 0 and summary["gate_blocked"] == 0
    assert summary["stops"] >= 2 and summary["resumes"] >= 1
    assert summary["bus"]["dropped_malformed"] >= 2 and summary["plans_malformed"] >= 1
    # the whole 1 kHz command stream from the robot's own log, re-checked here
    from stargazer.robot.limits_check import LimitMonitor
    from stargazer.robot.kinematics import default_kinematics
    from stargazer.session.outputs.log import read_topics

    cmds = read_topics(tmp_path / "robot" / "robot.mcap", ["/robot/command"])["/robot/command"]
    Q = np.concatenate([np.array(c["q"]) for c in cmds])
    mon = LimitMonitor(default_kinematics().limits)
    for q in Q:
        mon.observe(q)
    assert len(Q) > 3000 and sum(mon.counts.values()) == 0
    # and the arm's link frames for Foxglove (foxglove.FrameTransforms, at most 30 Hz of robot time)
    from stargazer.session.outputs.foxglove import CAMERA, read_foxglove

    tf = [m for _, _, m in read_foxglove(tmp_path / "robot" / "robot.mcap", ["/tf"])]
    assert len(Q) / 1000 * 30 * 0.5 < len(tf) <= len(Q) / 1000 * 30 + 2
    assert {"panda_link1", "panda_link8", CAMERA} <= {x.child_frame_id for x in tf[-1].transforms}
