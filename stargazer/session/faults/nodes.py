"""The fault cases on the multi-machine path: sensors, director and robot nodes over Zenoh.

Each case of :func:`~stargazer.session.faults.injectors.fault_cases` is injected into the
stage it names, but in the node that runs that stage: a source fault in the sensors node
(the faulty frames cross the bus), a planner or director fault in the director node, a
backend fault in the robot node.  The three nodes run in this process, each on its own
Zenoh session over loopback (the robot node listens, the others connect), on the wall
clock, so a case takes as long as its take::

    row = run_node_case(FaultCase("dropout 1 s", "source", lambda s: Dropout(s, 3.0, 1.0), 4.0),
                        scenario="smoke", duration=10.0)
    row["limit_violations"], row["exceptions_escaped"], row["take_continued"]

Limit violations are counted twice, by the robot node's 1 kHz monitor (the arm's samples) and
by the director's own guarded stream (its shadow of the arm).
"""

from __future__ import annotations

import tempfile
import threading
import time
import traceback
from pathlib import Path


def run_node_case(case, scenario: str = "smoke", duration: float = 12.0, seed: int = 0,
                  tree: str = "trees/stargazer.yaml", out=None) -> dict:
    """One take of ``case`` (a FaultCase, or None for the clean take) through the three nodes."""
    from ...robot.registry import make_backend
    from ..build import resolve_tree
    from ..inputs import ScenarioSource
    from ..nodes import DirectorNode, RobotConfig, RobotNode, SensorsNode
    from ..nodes.transport import ZenohBus
    from .zenoh import _free_port

    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="stargazer-nodefault-")
        out = tmp.name
    out = Path(out)
    port, prefix = _free_port(), f"stargazer/fault{_free_port()}"
    buses = [ZenohBus(prefix=prefix, listen=[f"tcp/127.0.0.1:{port}"])]
    buses += [ZenohBus(prefix=prefix, connect=[f"tcp/127.0.0.1:{port}"]) for _ in range(2)]
    rbus, dbus, sbus = buses
    source = ScenarioSource(scenario, seed=seed)
    backend = make_backend("pybullet")
    if case is not None and case.stage == "source":
        source = case.make(source)
    robot = RobotNode(rbus, backend, config=RobotConfig(), out=out / "robot", quiet=True)
    if case is not None and case.stage == "backend":
        robot.backend = case.make(robot.backend)
        robot.backend.clock = lambda: robot.t
    director = DirectorNode(dbus, resolve_tree(tree), out=out / "director", duration=duration, quiet=True)
    session = director.build()
    if case is not None and case.stage == "planner":
        director.publisher.inner = case.make(director.publisher.inner)
    elif case is not None and case.stage == "director":
        session.director = case.make(session.director)
    sensors = SensorsNode(sbus, source, duration=duration, quiet=True)

    escaped: list[str] = []
    results: dict = {}
    stop = threading.Event()

    def guard(name, fn):
        def run():
            try:
                results[name] = fn()
            except Exception as err:  # what a fault must never do
                escaped.append(f"{name}: " + "".join(traceback.format_exception_only(type(err), err)).strip())
        return threading.Thread(target=run, name=f"node-{name}", daemon=True)

    threads = {"robot": guard("robot", lambda: robot.run(stop=stop)),
               "director": guard("director", lambda: director.run(stop=threading.Event())),
               "sensors": guard("sensors", lambda: sensors.run(stop=threading.Event()))}
    t0 = time.perf_counter()
    for name in ("robot", "director", "sensors"):
        threads[name].start()
    threads["sensors"].join(duration * 4 + 60)
    threads["director"].join(duration * 2 + 60)
    stop.set()
    threads["robot"].join(30)
    wall = time.perf_counter() - t0
    for b in buses:
        try:
            b.close()
        except Exception:
            pass

    name = "none (clean take)" if case is None else case.name
    row = {"fault": name, "path": "nodes", "exceptions_escaped": len(escaped),
           "error": "; ".join(escaped) or None, "wall_s": round(wall, 2)}
    summary = results.get("robot")
    result = results.get("director")
    if summary is None or result is None:
        row.update({"limit_violations": None, "take_continued": False})
    else:
        m = result.metrics
        after = 0.0 if case is None else case.after
        ok_after = sum(1 for p in session.records["/planner"] if p["t"] > after + 0.5 and p["status"] == "ok")
        events = summary["events"]
        last_stop = max((e["t"] for e in events if e["kind"] == "stop"), default=None)
        resumed = last_stop is None or any(e["kind"] == "resume" and e["t"] >= last_stop for e in events)
        row.update({
            "limit_violations": int(summary["limit_violations"]) + int(sum(m["limits"].values())),
            "exceptions_caught": m.get("exceptions_caught", 0) + summary.get("backend_errors", 0),
            "recoveries": summary["stops"],
            "agreement": m.get("agreement"),
            "take_continued": bool(result.completed and ok_after > 0 and resumed),
        })
    if tmp is not None:
        tmp.cleanup()
    return row
