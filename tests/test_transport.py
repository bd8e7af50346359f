"""Buses: JSON delivery, malformed payloads counted and dropped, a Zenoh peer that comes back."""


import numpy as np
import pytest

from conftest import free_port, wait_for
from stargazer.session.nodes.transport import LocalBus, ZenohBus, decode, encode


def test_encode_handles_numpy_and_decode_rejects_non_objects():
    msg = decode(encode({"q": np.arange(3.0), "n": np.int64(2), "ok": np.bool_(True)}))
    assert msg == {"q": [0.0, 1.0, 2.0], "n": 2, "ok": True}
    assert decode(b"[1, 2]") is None and decode(b"\xff{") is None and decode(b'{"a":') is None


def test_local_bus_delivers_synchronously():
    bus = LocalBus()
    got = []
    bus.subscribe("plan", lambda t, m: got.append((t, m["seq"])))
    bus.publish("plan", {"seq": 1})
    bus.publish("other", {"seq": 2})
    assert got == [("plan", 1)]


def test_zenoh_delivers_in_order_and_drops_malformed():
    port = free_port()
    a = ZenohBus(prefix="t/order", listen=[f"tcp/127.0.0.1:{port}"])
    b = ZenohBus(prefix="t/order", connect=[f"tcp/127.0.0.1:{port}"])
    try:
        got = []
        b.subscribe("plan", lambda t, m: got.append(m["seq"]))
        # wait until the subscription is known to the publisher
        assert wait_for(lambda: (a.publish("plan", {"seq": -1}), bool(got))[1])
        for i in range(300):
            a.publish("plan", {"seq": i})
        a.session.put("t/order/plan", b"not json")
        a.session.put("t/order/plan", b"[1,2,3]")
        real = lambda: [s for s in got if s >= 0]  # noqa: E731  (probes were seq -1)
        assert wait_for(lambda: len(real()) == 300 and b.stats["dropped_malformed"] == 2)
        assert real() == list(range(300))
    finally:
        b.close()
        a.close()


@pytest.mark.slow
def test_zenoh_peer_disconnects_and_comes_back():
    port = free_port()
    b = ZenohBus(prefix="t/back", connect=[f"tcp/127.0.0.1:{port}"])
    got = []
    b.subscribe("robot/state", lambda t, m: got.append(m["n"]))
    try:
        for round_ in range(2):
            a = ZenohBus(prefix="t/back", listen=[f"tcp/127.0.0.1:{port}"])
            n0 = len(got)
            assert wait_for(lambda: (a.publish("robot/state", {"n": round_}), len(got) > n0)[1], timeout=15)
            a.close()
        assert set(got) == {0, 1}
    finally:
        b.close()
