"""The multi-machine fault: Zenoh peers that disconnect and come back, on a live four-node take.

:func:`zenoh_fault_figures` starts the robot, director and sensors nodes on loopback Zenoh
(live mode, sensors paced to the wall clock), lets the take run, then

1. SIGKILLs the director node and restarts it ``down_s`` later (the robot sees ``plan`` stall);
2. SIGKILLs the sensors node and restarts it (the director's cue watchdog holds the arm);

and reports what the robot did: limit violations over every 1 kHz sample, stops and resumes,
seconds from the kill to the arm at rest, whether plans and motion came back after each fault,
and the sensors -> robot command latency.  ``stargazer bench faults`` adds it as its last row::

    figs = zenoh_fault_figures(scenario="lego")
    figs["limit_violations"], figs["take_continued"], figs["latency_ms"]
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(pred, timeout: float) -> bool:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.05)
    return False


def zenoh_fault_figures(scenario: str = "lego", tree: str = "trees/stargazer.yaml", down_s: float = 1.5,
                        run_s: float = 4.0, out: str | Path | None = None, progress=None) -> dict:
    """Run the live take with both peer faults; returns the figures (see the module docstring)."""
    from ..nodes.transport import ZenohBus

    say = progress or (lambda msg: None)
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="stargazer-zenoh-fault-")
        out = tmp.name
    out = Path(out)
    port, prefix = _free_port(), f"stargazer/fault{os.getpid()}"
    conn = ["--connect", f"tcp/127.0.0.1:{port}", "--prefix", prefix, "--quiet"]
    log = open(out / "nodes.log", "w")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs: dict[str, subprocess.Popen] = {}
    exits: dict[str, list[int]] = {}
    lock = threading.Lock()
    states: list[dict] = []
    plans: list[float] = []

    def start(role: str, *args: str) -> None:
        procs[role] = subprocess.Popen([sys.executable, "-m", "stargazer", "node", role, *args], stdout=log,
                                       stderr=subprocess.STDOUT, env=env)

    def kill(role: str) -> float:
        p = procs[role]
        p.send_signal(signal.SIGKILL)
        exits.setdefault(role, []).append(p.wait())
        return time.time()

    def on_state(topic, msg):
        with lock:
            states.append(dict(msg, received=time.time()))

    def on_plan(topic, msg):
        with lock:
            plans.append(time.time())

    def moving_since(t0: float) -> bool:
        with lock:
            return any(s["received"] > t0 and not s["stopped"] and np.abs(np.array(s["dq"])).max() > 1e-4 for s in states)

    def at_rest_since(t0: float) -> float | None:
        with lock:
            for s in states:
                if s["received"] > t0 and s["stopped"] and np.abs(np.array(s["dq"])).max() < 1e-9:
                    return s["received"]
        return None

    figs: dict = {"scenario": scenario, "down_s": down_s, "faults": []}
    probe = None
    try:
        start("robot", "--listen", f"tcp/127.0.0.1:{port}", "--prefix", prefix, "--out", str(out / "robot"), "--quiet")
        probe = ZenohBus(prefix=prefix, connect=[f"tcp/127.0.0.1:{port}"])
        probe.subscribe("robot/state", on_state)
        probe.subscribe("plan", on_plan)
        start("director", "--live", "--tree", tree, *conn)
        start("sensors", "--scenario", scenario, *conn)
        say("waiting for the first plans ...")
        if not _wait(lambda: len(plans) > 10 and moving_since(0.0), 120):
            raise RuntimeError("the take did not start (no plans / no motion within 120 s)")
        time.sleep(run_s)
        for role, extra in (("director", ["--live", "--tree", tree]), ("sensors", ["--scenario", scenario])):
            say(f"SIGKILL the {role} node, back in {down_s:g} s")
            t_kill = kill(role)
            time.sleep(down_s)
            rest = at_rest_since(t_kill)
            start(role, *extra, *conn)
            t_back = time.time()
            back = _wait(lambda: moving_since(t_back) and sum(1 for p in plans if p > t_back) > 5, 120)
            resumed_at = time.time() if back else None
            if rest is None:  # it may still have been braking when the peer returned
                rest = at_rest_since(t_kill)
            figs["faults"].append({"peer": role, "arm_at_rest_after_s": None if rest is None else round(rest - t_kill, 3),
                                   "resumed": back,
                                   "resumed_after_restart_s": None if resumed_at is None else round(resumed_at - t_back, 2)})
            time.sleep(run_s / 2)
    finally:
        if probe is not None:
            probe.close()
        for role, p in procs.items():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for role, p in procs.items():
            try:
                exits.setdefault(role, []).append(p.wait(timeout=20))
            except subprocess.TimeoutExpired:
                p.kill()
                exits.setdefault(role, []).append(p.wait())
        log.close()
    summary_path = out / "robot" / "robot_metrics.json"
    robot = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    text = (out / "nodes.log").read_text(errors="replace")
    escaped = text.count("Traceback (most recent call last)")
    figs.update({
        "limit_violations": robot.get("limit_violations"), "limits": robot.get("limits"),
        "gate_blocked": robot.get("gate_blocked"), "stops": robot.get("stops"), "resumes": robot.get("resumes"),
        "plans": robot.get("plans"), "latency_ms": robot.get("latency_ms"), "exit_codes": exits,
        "exceptions_escaped": escaped,
        "take_continued": bool(figs["faults"]) and all(f["resumed"] for f in figs["faults"]),
    })
    if tmp is not None:
        tmp.cleanup()
    return figs


def zenoh_fault_row(scenario: str = "lego", **kwargs) -> dict:
    """:func:`zenoh_fault_figures` as a ``stargazer bench faults`` row."""
    t0 = time.perf_counter()
    try:
        f = zenoh_fault_figures(scenario=scenario, **kwargs)
    except Exception as err:
        return {"fault": "zenoh peer disconnect", "exceptions_escaped": 1, "error": f"{type(err).__name__}: {err}",
                "limit_violations": None, "take_continued": False}
    return {"fault": "zenoh peer disconnect", "exceptions_escaped": f["exceptions_escaped"], "error": None,
            "wall_s": round(time.perf_counter() - t0, 2), "limit_violations": f["limit_violations"],
            "limits": f["limits"], "exceptions_caught": 0, "recoveries": f["stops"], "gate_blocked": f["gate_blocked"],
            "agreement": None, "take_continued": f["take_continued"], "zenoh": f}


def print_row(row: dict) -> None:
    """The row in ``stargazer bench faults``' table, with the per-peer figures under it."""
    v = row.get("limit_violations")
    print(f"{row['fault']:28s}{'nodes':>9s}{'n/a' if v is None else v:>11}{row['exceptions_escaped']:>9d}{0:>8d}"
          f"{row.get('recoveries') if row.get('recoveries') is not None else 'n/a':>7}"
          f"{'yes' if row['take_continued'] else 'NO':>11s}{'n/a':>11s}", flush=True)
    z = row.get("zenoh")
    if z:
        for f in z["faults"]:
            print(f"    {f['peer']} SIGKILLed for {z['down_s']:g} s: arm at rest after {f['arm_at_rest_after_s']} s, "
                  f"moving again {f['resumed_after_restart_s']} s after the restart", flush=True)
        lat = z.get("latency_ms") or {}
        print(f"    sensors -> robot command p50 {lat.get('sensors_to_command_p50')} ms, director -> robot plan "
              f"p50 {lat.get('plan_p50')} ms (p95 {lat.get('plan_p95')} ms)", flush=True)
    if row.get("error"):
        print(f"    escaped: {row['error']}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(zenoh_fault_figures(progress=lambda m: print(m, file=sys.stderr)), indent=2))
