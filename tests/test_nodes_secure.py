"""Secured nodes on loopback: only the director's identity moves the arm.

A rogue Zenoh session without a certificate, and one with the sensors' certificate, publish plans
to a secured robot node: the arm stays at rest, the robot accepts none of them, and the refusals
are counted (Zenoh refuses the certificate-less link in the robot's log; the sensors' link is
counted under its identity).  Then the director's identity moves it, so the rogues' failure is not
a robot that cannot move.  Also: the endpoint gate, and the access rules' table.
"""

import json
import os
import time

import numpy as np
import pytest

from conftest import free_port, wait_for
from test_nodes_e2e import node, stop_all
from stargazer.errors import UserError
from stargazer.session.nodes import security
from stargazer.session.nodes.transport import ZenohBus


def plans(bus_put, n, q0, period=0.05):
    """Publish ``n`` plans that would swing the arm far from ``q0``; how many were published."""
    for k in range(1, n + 1):
        q = q0 + 0.4 * np.sin(k / 5.0) * np.array([1.0, 0.4, 0.0, 0.4, 0.0, 0.4, 1.0])
        bus_put({"t": k / 10, "seq": k, "q": q.tolist(), "dq": [0.0] * 7, "status": "ok", "sent": time.time()})
        time.sleep(period)
    return n


def certless_session(ca, endpoint):
    """A Zenoh peer that trusts the take's CA but shows no certificate of its own."""
    import zenoh

    cfg = zenoh.Config()
    for k, v in {"mode": "peer", "scouting/multicast/enabled": False, "listen/endpoints": [],
                 "connect/endpoints": [endpoint], "connect/timeout_ms": -1,
                 "transport/link/tls/root_ca_certificate": str(ca),
                 "transport/link/tls/verify_name_on_connect": False}.items():
        cfg.insert_json5(k, json.dumps(v))
    return zenoh.open(cfg)


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_rogue_sessions_cannot_move_a_secured_robot_and_the_director_can(tmp_path):
    from stargazer.robot.kinematics import NEUTRAL_Q

    certs = tmp_path / "certs"
    security.init(certs)
    port, prefix = free_port(), f"t/sec{os.getpid()}"
    ep = f"tls/127.0.0.1:{port}"
    log = open(tmp_path / "robot.log", "w")
    robot = node("robot", "--secure", str(certs), "--listen", ep, "--prefix", prefix, "--plan-timeout", "1.0",
                 "--out", str(tmp_path / "robot"), log=log)
    q0 = np.asarray(NEUTRAL_Q, float)
    states, buses = [], []
    try:
        watcher = ZenohBus(prefix=prefix, connect=[ep], secure=security.load(certs, "monitor"))
        buses.append(watcher)
        watcher.subscribe("robot/state", lambda t, m: states.append(m))
        assert wait_for(lambda: len(states) > 10, 60), "secured robot node did not come up"

        # 1. no certificate: the TLS handshake is refused, the session never reaches the robot
        rogue = certless_session(certs / "ca.pem", ep)
        try:
            sent_certless = plans(lambda m: rogue.put(f"{prefix}/plan", json.dumps(m)), 20, q0)
            assert rogue.info.peers_zid() == []
        finally:
            rogue.close()
        # 2. the sensors' certificate: a peer of the take, but Zenoh's access rules drop its plans
        sensors = ZenohBus(prefix=prefix, connect=[ep], secure=security.load(certs, "sensors"))
        buses.append(sensors)
        read_by_sensors = []
        sensors.subscribe("plan", lambda t, m: read_by_sensors.append(m))  # nor may it read them
        assert wait_for(lambda: sensors.peers["robot"] >= 1, 20), "the sensors' peer did not connect"
        sent_sensors = plans(lambda m: sensors.publish("plan", m), 20, q0)
        n_rogue = len(states)
        time.sleep(0.3)
        rest = np.array([s["q"] for s in states])
        assert np.abs(rest - q0).max() < 1e-9, "a rogue plan moved the arm"
        assert np.abs(np.array([s["dq"] for s in states])).max() < 1e-9 and n_rogue > 100

        # 3. the director's identity: the same plans move it
        director = ZenohBus(prefix=prefix, connect=[ep], secure=security.load(certs, "director"))
        buses.append(director)
        assert wait_for(lambda: director.peers["robot"] >= 1, 20)
        n0 = len(states)
        read_by_sensors.clear()  # its own plans came back to it locally; the director's must not reach it
        sent_director = plans(lambda m: director.publish("plan", m), 20, q0)
        assert wait_for(lambda: np.abs(np.array(states[-1]["q"]) - q0).max() > 0.01, 10), "the director's plans did not move the arm"
        assert len(states) > n0
        assert read_by_sensors == []  # the plans went to the robot, not to the sensors' identity
    finally:
        for b in buses:
            b.close()
        stop_all([robot])
        log.close()
    summary = json.loads((tmp_path / "robot" / "robot_metrics.json").read_text())
    assert summary["plans"] == sent_director, (summary["plans"], sent_certless, sent_sensors, sent_director)
    assert summary["limit_violations"] == 0
    peers = summary["security"]["peers"]
    assert summary["security"]["identity"] == "robot"
    assert peers.get("sensors", 0) >= 1 and peers.get("director", 0) >= 1 and "plain" not in peers, peers
    refused = (tmp_path / "robot.log").read_text().count("peer sent no certificates")
    assert refused >= 1, "Zenoh did not log the certificate-less handshake it refused"


def test_plain_endpoints_off_loopback_are_refused_unless_insecure():
    assert security.check_endpoints(["tcp/127.0.0.1:7447", "tcp/localhost:1", "tcp/[::1]:7447"],
                                    secure=False, insecure=False) == []
    for eps, scouting in ((["tcp/0.0.0.0:7447"], False), (["tcp/192.168.1.20:7447"], False), ([], True)):
        with pytest.raises(UserError, match="--secure DIR"):
            security.check_endpoints(eps, secure=False, insecure=False, scouting=scouting)
        (w,) = security.check_endpoints(eps, secure=False, insecure=True, scouting=scouting)
        assert w.startswith("WARNING: --insecure")
    with pytest.raises(UserError, match="use tls/HOST:PORT"):
        security.check_endpoints(["tcp/127.0.0.1:7447"], secure=True, insecure=False)
    with pytest.raises(UserError, match="scouting"):
        security.check_endpoints(["tls/127.0.0.1:7447"], secure=True, insecure=False, scouting=True)
    assert security.default_listen(["tcp/127.0.0.1:7447"], False) == ["tcp/127.0.0.1:0"]
    assert security.default_listen(["tls/10.0.0.2:7447"], True) == ["tls/[::]:0"]


def test_node_refuses_an_exposed_endpoint_before_it_starts(tmp_path, capsys):
    from stargazer.cli import main

    assert main(["node", "robot", "--listen", "tcp/0.0.0.0:7447", "--duration", "1"]) == 2
    assert "anyone on the network could move the robot" in capsys.readouterr().err
    assert main(["node", "director", "--secure", str(tmp_path / "none"), "--connect", "tls/127.0.0.1:7447"]) == 2
    assert "stargazer security init" in capsys.readouterr().err


def test_certificates_and_the_access_rules(tmp_path):
    from cryptography import x509

    written = security.init(tmp_path)
    assert len(written) == 2 + 2 * len(security.ROLES)
    assert oct((tmp_path / "robot.key").stat().st_mode & 0o777) == "0o600"
    for role in security.ROLES:
        cred = security.load(tmp_path, role)
        cert = x509.load_pem_x509_certificate(cred.cert.read_bytes())
        assert cert.subject.rfc4514_string().startswith(f"CN={role}")
    with pytest.raises(UserError, match="already there"):
        security.init(tmp_path)
    # a certificate of another CA, or under another role's name, is refused
    other = tmp_path / "other"
    security.init(other)
    (tmp_path / "robot.pem").write_bytes((other / "robot.pem").read_bytes())
    with pytest.raises(UserError, match="not signed by"):
        security.load(tmp_path, "robot")
    (tmp_path / "robot.pem").write_bytes((tmp_path / "director.pem").read_bytes())
    with pytest.raises(UserError, match="not the role 'robot'"):
        security.load(tmp_path, "robot")
    # the rules: default deny; plan only from the director, control only from the monitor, ...
    acl = security.acl("stargazer/lab1")
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}

    def who(topic, message, flow):
        return sorted(s for p in acl["policies"] for rid in p["rules"] for s in p["subjects"]
                      if rules[rid]["messages"] == [message] and rules[rid]["flows"] == [flow]
                      and rules[rid]["key_exprs"] == [f"stargazer/lab1/{topic}"])

    assert who("plan", "put", "ingress") == ["director"]
    assert who("control", "put", "ingress") == ["monitor"]
    assert who("instructor", "put", "ingress") == who("clock", "put", "ingress") == ["sensors"]
    assert who("plan", "declare_subscriber", "ingress") == ["monitor", "robot"]
    assert {s["id"]: s["cert_common_names"] for s in acl["subjects"]} == {r: [r] for r in security.ROLES}


def test_zenoh_enforces_who_may_put_control_instructor_and_clock(tmp_path):
    """In-process peers with the take's certificates: a put from the wrong identity never arrives.

    Each sender then puts a heartbeat on the same link (allowed to all): once it has arrived,
    every earlier put of that sender has been delivered or dropped, so no sleep decides the test.
    """
    security.init(tmp_path)
    port, prefix = free_port(), f"t/acl{os.getpid()}"
    ep = f"tls/127.0.0.1:{port}"
    buses = {}
    try:
        buses["director"] = ZenohBus(prefix=prefix, listen=[ep], secure=security.load(tmp_path, "director"))
        for role in ("sensors", "monitor", "robot"):
            buses[role] = ZenohBus(prefix=prefix, connect=[ep], secure=security.load(tmp_path, role))
        got, beats = [], []
        for topic in ("control", "instructor", "clock"):
            buses["director"].subscribe(topic, lambda t, m: got.append((t, m["by"])))
        buses["director"].subscribe("heartbeat", lambda t, m: beats.append((m["node"], m["phase"])))
        # the heartbeat subscription was declared last: once a peer's heartbeat arrives, that peer
        # knows every subscription above
        def warm():
            for role in ("sensors", "monitor", "robot"):
                buses[role].publish("heartbeat", {"node": role, "phase": 0})
            return {"sensors", "monitor", "robot"} <= {n for n, _ in beats}

        assert wait_for(warm, 30, poll=0.1), beats
        for role in ("sensors", "monitor", "robot"):
            for topic in ("control", "instructor", "clock"):
                buses[role].publish(topic, {"by": role})
            buses[role].publish("heartbeat", {"node": role, "phase": 1})
        assert wait_for(lambda: {"sensors", "monitor", "robot"} <= {n for n, p in beats if p == 1}, 20), beats
    finally:
        for b in buses.values():
            b.close()
    assert sorted(got) == [("clock", "sensors"), ("control", "monitor"), ("instructor", "sensors")]


def test_the_transport_bench_measures_the_secured_bus(tmp_path):
    from stargazer.session.bench.transport import _measure, _payloads

    security.init(tmp_path)
    r = _measure("zenoh-tls", _payloads()["plan"], 50, 0.2, free_port(), "plan", str(tmp_path))
    assert r["delivered_paced"] == 1.0 and r["latency_us_p50"] > 0 and r["rate_received_hz"] > 0
