"""Cue sources other than a scenario plug into the same session: live UDP sensors."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from stargazer.session.outputs.log import read_topics

pytestmark = pytest.mark.slow


def test_udp_sensors_drive_a_live_session(tmp_path):
    from stargazer.cues.udp import send_state
    from stargazer.session import resolve_tree
    from stargazer.session import SessionConfig, build_session
    from stargazer.session.inputs import UdpSource
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario

    duration = 8.0
    src = UdpSource(duration=duration, json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None)
    port = src.udp.ports["json"]
    cfg = SessionConfig(tree=str(resolve_tree("trees/stargazer.yaml")), out=tmp_path, video=False, timeline=False,
                        progress=False, realtime=True, scenario_name=None)
    session = build_session(cfg, source=src)
    sim = SimulatedInstructor(Scenario.load("smoke"), seed=0)
    stop = threading.Event()

    def sensor():  # a sensor workstation streaming the smoke scenario at 30 Hz, on its own clock
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            while session.t_now <= 0.0 and not stop.is_set():
                time.sleep(0.005)
            t0 = time.monotonic() - session.t_now
            k = 0
            while not stop.is_set():
                t = time.monotonic() - t0
                send_state(sock, ("127.0.0.1", port), sim.truth(t), seq=k)
                k += 1
                time.sleep(max(0.0, t0 + k / 30 - time.monotonic()))

    thread = threading.Thread(target=sensor, daemon=True)
    thread.start()
    try:
        result = session.run()
    finally:
        stop.set()
        thread.join(5)
    assert result.completed
    rec = read_topics(tmp_path / "session.mcap")
    assert len(rec["/instructor"]) >= 0.7 * duration * 30  # the frames arrived and were logged
    assert rec["/session/meta"][0]["source"] == "udp"
    kinds = [d["kind"] for d in rec["/director/shot"]]
    assert "action" in kinds and "object" in kinds  # the smoke script points at about 6 s
    m = result.metrics
    assert sum(m["limits"].values()) == 0 and m["agreement"] is None  # a live source has no script to score
    assert 0.7 < m["realtime_factor"] <= 1.05
