"""``stargazer bench input``: the live input path under hostile and ordinary load (issue #12).

Four figures, ours beside the baseline in the same run::

    stargazer bench input                  # about 15 s
    stargazer bench input --json input.json

* **Kinect parse** of text without ``=`` (``b"A" * n``): our token scan beside the old regex.
* **Hostile YAML** (NUL, 300 nested ``- sequence:``, 5,000 ``[``, an alias bomb): the time to
  our located error, beside what plain PyYAML ``safe_load`` does with the same text.
* **Arrival stamps**: a sender at 30 Hz over loopback; each frame's stamp minus its send time
  (p50/p99/max) and the share of distinct stamps, our reader thread beside the old way (one
  stamp per 100 ms poll for every frame of the poll).
* **Flood**: 65,000-byte datagrams and valid states blasted from another process for 2 s while
  a 100 Hz control loop polls: the longest ``poll()`` and the longest loop period, our reader
  thread beside parsing in the loop (the old ``poll``), and ours with no flood (the machine's
  own noise).  Every datagram sent is counted: read, or dropped by the kernel.
"""

from __future__ import annotations

import argparse
import json
import re
import socket
import subprocess
import sys
import threading
import time

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=2.0, help="length of the stamp and flood runs (default 2 s)")


_OLD_TOKEN = re.compile(r"([A-Za-z][A-Za-z0-9_]*)=([^\s=/;,|]*)")  # before #12: quadratic without '='


def _timed(fn) -> tuple[float, str]:
    t = time.perf_counter()
    try:
        fn()
        what = "accepted"
    except Exception as err:  # noqa: BLE001 - the error class is the figure
        what = type(err).__name__
    return time.perf_counter() - t, what


def bench_kinect() -> list[dict]:
    from .formats import parse_kinect

    rows = []
    for n in (4000, 8000, 16000, 32000, 64000):
        data = b"A" * n
        ours, _ = _timed(lambda: parse_kinect(data))
        base = _timed(lambda: _OLD_TOKEN.findall(data.decode()))[0] if n <= 16000 else None
        rows.append({"bytes": n, "ours_s": ours, "baseline_s": base})
    return rows


def bench_yaml() -> list[dict]:
    import yaml

    from ..yamlsrc import parse_yaml

    bomb = "\n".join(['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
                     + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 8)] + ["main: *a7", ""])
    cases = {"NUL byte": "main:\n  - sequence:\x00\n",
             "300 '- sequence:'": "main:\n" + "".join("  " * (i + 1) + "- sequence:\n" for i in range(300)),
             "5,000 '['": "main: " + "[" * 5000 + "]" * 5000 + "\n",
             "alias bomb 9^7": bomb}
    rows = []
    for name, text in cases.items():
        ours, what = _timed(lambda: parse_yaml(text, "f.yaml"))
        base, bwhat = _timed(lambda: yaml.safe_load(text))
        rows.append({"case": name, "ours_s": ours, "ours": what, "baseline_s": base, "baseline": bwhat})
    return rows


def _state_bytes(state, seq: int) -> bytes:
    d = {k: v for k, v in state.to_dict().items() if v not in (None, [], {})}
    d.pop("t", None)
    return json.dumps({**d, "type": "state", "seq": seq}).encode()


def bench_stamps(seconds: float) -> dict:
    from .udp import UdpInstructorSource
    from ..sim.instructor import SimulatedInstructor
    from ..sim.scenario import Scenario

    sim = SimulatedInstructor(Scenario.load("smoke"), seed=0)
    sent: list[float] = []
    with UdpInstructorSource(json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None) as src:
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        n = int(seconds * 30)
        frames = []
        t0 = time.monotonic()
        packets = [_state_bytes(sim.truth(k / 30), k) for k in range(n)]
        for k in range(n):
            time.sleep(max(0.0, t0 + k / 30 - time.monotonic()))
            sent.append(src.now())
            tx.sendto(packets[k], ("127.0.0.1", src.ports["json"]))
            if k % 3 == 2:
                frames += src.poll()
        deadline = time.monotonic() + 2.0
        while len(frames) < n and time.monotonic() < deadline:
            frames += src.poll(timeout=0.1)
        tx.close()
    stamps = np.array([f.t for f in frames])
    sent_a = np.array(sent[:len(stamps)])
    ours = (stamps - sent_a) * 1000
    base_stamps = np.ceil(sent_a / 0.1) * 0.1  # one stamp per 100 ms poll, for all of the poll's frames
    base = (base_stamps - sent_a) * 1000
    pct = lambda a: {"p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max())}
    return {"frames": len(stamps), "sent": n, "ours": pct(ours), "baseline": pct(base),
            "distinct_ours": len(set(stamps.round(6))), "distinct_baseline": len(set(base_stamps.round(6)))}


_BLASTER = """
import socket, sys, time, json
port, seconds = int(sys.argv[1]), float(sys.argv[2])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
big = b"A" * 65000
good = json.dumps({"type": "state", "joints": {"head": [1.7, 0.0, 0.6]}}).encode()
end = time.monotonic() + seconds
k = 0
while time.monotonic() < end:
    try:
        s.sendto(big if k % 2 else good, ("127.0.0.1", port))
    except OSError:
        pass
    k += 1
print(k)
"""


def bench_flood(seconds: float) -> dict:
    from .udp import UdpInstructorSource

    out = {}
    for mode in ("quiet", "ours", "baseline"):  # quiet: ours with no flood, the machine's own noise
        # baseline: the datagrams are read and parsed inside the loop's poll, as before #12
        rx = None
        if mode in ("quiet", "ours"):
            src = UdpInstructorSource(json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None)
            port = src.ports["json"]
        else:
            src = UdpInstructorSource(bind=False, max_packet=65536)
            rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            rx.bind(("127.0.0.1", 0))
            rx.setblocking(False)
            port = rx.getsockname()[1]
        blaster = subprocess.Popen([sys.executable, "-c", _BLASTER, str(port), str(seconds if mode != "quiet" else 0)],
                                   stdout=subprocess.PIPE, text=True)
        polls, periods = [], []
        last = time.perf_counter()
        end = last + seconds + 0.5
        frames = 0
        while time.perf_counter() < end:
            a = time.perf_counter()
            if rx is None:
                frames += len(src.poll())
            else:
                for _ in range(100000):
                    try:
                        data = rx.recv(65536)
                    except BlockingIOError:
                        break
                    src.feed("json", data)
                frames += len(src.take())
            b = time.perf_counter()
            polls.append(b - a)
            periods.append(b - last)
            last = b
            time.sleep(max(0.0, 0.01 - (time.perf_counter() - a)))
        sent = int(blaster.communicate(timeout=30)[0] or 0)
        st = src.stats
        src.close()
        if rx is not None:
            rx.close()
        out[mode] = {"sent": sent, "received": st["received"], "kernel_dropped": st["kernel_dropped"], "frames": frames, "oversize": st["oversize"],
                     "flood": st["flood"], "poll_max_ms": 1000 * max(polls), "poll_p99_ms": 1000 * float(np.percentile(polls, 99)),
                     "period_max_ms": 1000 * max(periods)}
    return out


def run(args) -> int:
    print("stargazer bench input: the live input path (issue #12)", flush=True)
    res = {}
    print("\nKinect parse of text without '=' (b'A' * n)")
    print(f"{'bytes':>8s}{'ours':>12s}{'old regex':>12s}")
    res["kinect"] = bench_kinect()
    for r in res["kinect"]:
        b = "not run" if r["baseline_s"] is None else f"{r['baseline_s'] * 1000:.1f} ms"
        print(f"{r['bytes']:>8d}{r['ours_s'] * 1000:>9.2f} ms{b:>12s}", flush=True)
    print("\nHostile YAML: time to the answer")
    print(f"{'case':22s}{'ours':>10s}  {'answer':18s}{'PyYAML safe_load':>18s}  answer")
    res["yaml"] = bench_yaml()
    for r in res["yaml"]:
        print(f"{r['case']:22s}{r['ours_s'] * 1000:>7.1f} ms  {r['ours']:18s}{r['baseline_s'] * 1000:>15.1f} ms  {r['baseline']}", flush=True)
    print(f"\nArrival stamps: 30 Hz sender for {args.seconds:g} s, stamp - send time")
    res["stamps"] = s = bench_stamps(args.seconds)
    for k in ("ours", "baseline"):
        d = s[k]
        print(f"  {k:9s} p50 {d['p50_ms']:6.2f} ms  p99 {d['p99_ms']:6.2f} ms  max {d['max_ms']:6.2f} ms  "
              f"distinct stamps {s['distinct_' + k]}/{s['frames']}", flush=True)
    print(f"\nFlood: 65,000-byte and valid datagrams for {args.seconds:g} s against a 100 Hz loop")
    res["flood"] = f = bench_flood(args.seconds)
    for k in ("quiet", "ours", "baseline"):
        d = f[k]
        print(f"  {k:9s} longest poll {d['poll_max_ms']:7.2f} ms (p99 {d['poll_p99_ms']:6.2f})  longest loop period "
              f"{d['period_max_ms']:7.2f} ms  sent {d['sent']}  read {d['received']}  kernel-dropped {d['kernel_dropped']}  "
              f"oversize {d['oversize']}  "
              f"flood {d['flood']}  frames {d['frames']}", flush=True)
    if getattr(args, "json", None):
        from pathlib import Path

        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0
