"""``stargazer bench transport``: pub->sub latency and message rates.

Compares, in one run and with the same payloads (an instructor-state message, ~1.5 KB, and
a joint plan, ~0.3 KB):

* **udp**: the prototype's transport, one JSON datagram per message on loopback (baseline);
* **zenoh**: two Zenoh peers over TCP on loopback (what ``stargazer node`` uses);
* **zenoh-tls**: the same over TLS with mutual authentication and the take's access rules
  (``stargazer node --secure``: the producer's and the consumer's own certificates), then the
  secured/plain ratios;
* **local**: the in-process bus (the embedded default).

Latency is measured at a paced rate (the rate the session really uses); throughput by
publishing as fast as possible for ``--seconds``.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import threading
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--messages", type=int, default=2000, help="messages per latency run (default 2000)")
    parser.add_argument("--seconds", type=float, default=2.0, help="duration of each throughput run")
    parser.add_argument("--port", type=int, default=17461, help="first loopback port to use")
    parser.add_argument("--repeat", type=int, default=3,
                        help="plain and secured Zenoh runs, alternated; each figure is their median (default 3)")


def _payloads() -> dict[str, dict]:
    from stargazer.cues.state import JOINTS

    rng = np.random.default_rng(0)
    inst = {
        "t": 0.0,
        "joints": {j: rng.uniform(-1, 2, 3).round(4).tolist() for j in JOINTS},
        "landmarks": {"left": rng.uniform(0, 1280, (21, 2)).round(1).tolist()},
        "utterances": [],
    }
    plan = {"t": 0.0, "q": rng.uniform(-1, 1, 7).tolist(), "dq": rng.uniform(-1, 1, 7).tolist(), "dt": 0.1, "status": "ok"}
    return {"instructor": inst, "plan": plan}


class _UdpPair:
    def __init__(self, port: int):
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.bind(("127.0.0.1", port))
        self.rx.settimeout(0.2)
        self.tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.addr = ("127.0.0.1", port)
        self.cb = None
        self._stop = False
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def subscribe(self, cb):
        self.cb = cb
        self.thread.start()

    def _loop(self):
        while not self._stop:
            try:
                data = self.rx.recv(65536)
            except socket.timeout:
                continue
            except OSError:
                return
            self.cb("x", json.loads(data))

    def publish(self, msg):
        self.tx.sendto(json.dumps(msg).encode(), self.addr)

    def close(self):
        self._stop = True
        self.thread.join(timeout=1)
        self.rx.close()
        self.tx.close()


#: payload -> (producer role, consumer role) under the access rules
ROLES = {"instructor": ("sensors", "director"), "plan": ("director", "robot")}


def _make(kind: str, port: int, topic: str = "x", certs: str | None = None):
    """(publish(msg), subscribe(cb), close()) for a transport (``zenoh-tls``: certificates in ``certs``)."""
    from stargazer.session.nodes import security
    from stargazer.session.nodes.transport import LocalBus, ZenohBus

    if kind == "udp":
        pair = _UdpPair(port)
        return pair.publish, pair.subscribe, pair.close
    if kind == "local":
        bus = LocalBus()
        return (lambda m: bus.publish("x", m)), (lambda cb: bus.subscribe("x", cb)), bus.close
    secured = kind == "zenoh-tls"
    producer, consumer = ROLES[topic] if secured else (None, None)
    proto = "tls" if secured else "tcp"
    a = ZenohBus(prefix="bench", listen=[f"{proto}/127.0.0.1:{port}"],
                 secure=security.load(certs, producer) if secured else None)
    b = ZenohBus(prefix="bench", connect=[f"{proto}/127.0.0.1:{port}"],
                 secure=security.load(certs, consumer) if secured else None)

    def close():
        b.close()
        a.close()

    return (lambda m: a.publish(topic, m)), (lambda cb: b.subscribe(topic, cb)), close


def _measure(kind: str, payload: dict, n: int, seconds: float, port: int, topic: str = "x",
             certs: str | None = None) -> dict:
    publish, subscribe, close = _make(kind, port, topic, certs)
    arrivals: dict[int, float] = {}
    counter = {"n": 0}

    def on_msg(_topic, msg):
        arrivals[msg["seq"]] = time.perf_counter()
        counter["n"] += 1

    subscribe(on_msg)
    time.sleep(0.5 if kind.startswith("zenoh") else 0.05)  # let peers connect
    sent: dict[int, float] = {}
    for i in range(n):
        msg = dict(payload, seq=i)
        sent[i] = time.perf_counter()
        publish(msg)
        time.sleep(0.001)
    time.sleep(0.3)
    lat = [1e6 * (arrivals[i] - sent[i]) for i in sent if i in arrivals]
    # throughput: as fast as possible
    counter["n"] = 0
    arrivals.clear()
    t0 = time.perf_counter()
    k = n
    while time.perf_counter() - t0 < seconds:
        publish(dict(payload, seq=k))
        k += 1
    sent_n = k - n
    time.sleep(0.5)
    elapsed = time.perf_counter() - t0 - 0.5
    close()
    return {
        "latency_us_p50": statistics.median(lat) if lat else float("nan"),
        "latency_us_p99": float(np.percentile(lat, 99)) if lat else float("nan"),
        "delivered_paced": len(lat) / n,
        "rate_sent_hz": sent_n / seconds,
        "rate_received_hz": counter["n"] / max(elapsed, 1e-9),
        "loss_fast": 1.0 - counter["n"] / max(sent_n, 1),
        "bytes": len(json.dumps(payload)),
    }


def run(args: argparse.Namespace) -> int:
    import tempfile

    from stargazer.session.nodes import security

    payloads = _payloads()
    results: dict[str, dict] = {}
    port = args.port
    certs = tempfile.mkdtemp(prefix="stargazer-bench-certs-")
    security.init(certs)
    repeat = max(1, int(args.repeat))
    for name, payload in payloads.items():
        runs: dict[str, list[dict]] = {}
        # plain and secured alternate, so a noisy moment of a shared machine hits both alike
        order = ["udp"] + ["zenoh", "zenoh-tls"] * repeat + ["local"]
        for i, kind in enumerate(order):
            n = sum(k == kind for k in order[:i]) + 1
            print(f"  measuring {kind:9s} {name} ({n}/{order.count(kind)}) ...", flush=True)
            runs.setdefault(kind, []).append(_measure(kind, payload, args.messages, args.seconds, port, name, certs))
            port += 1
        for kind, rs in runs.items():
            results[f"{kind}/{name}"] = {k: float(np.median([r[k] for r in rs])) if k != "bytes" else rs[0][k]
                                         for k in rs[0]}
    print()
    print(f"{'transport/payload':22s} {'bytes':>6s} {'p50 us':>9s} {'p99 us':>9s} {'delivered':>9s} {'max rx Hz':>10s} {'loss@max':>8s}")
    for key, r in results.items():
        print(
            f"{key:22s} {r['bytes']:6d} {r['latency_us_p50']:9.1f} {r['latency_us_p99']:9.1f} "
            f"{r['delivered_paced']:9.3f} {r['rate_received_hz']:10.0f} {r['loss_fast']:8.3f}"
        )
    print(f"\nsecured (TLS + mTLS + access rules) against plain Zenoh TCP, same run (medians of {repeat}):")
    for name in payloads:
        sec, plain = results[f"zenoh-tls/{name}"], results[f"zenoh/{name}"]
        print(f"  {name:10s} p50 x{sec['latency_us_p50'] / plain['latency_us_p50']:.2f}, "
              f"p99 x{sec['latency_us_p99'] / plain['latency_us_p99']:.2f}, "
              f"max rate x{sec['rate_received_hz'] / max(plain['rate_received_hz'], 1e-9):.2f}")
    print("\nsession needs: instructor 30 Hz, plan 10 Hz, robot/state 100 Hz")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0
