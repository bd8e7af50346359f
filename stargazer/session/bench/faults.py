"""``stargazer bench faults``: each injected fault on a short take, and what it did to the take.

For every case of :func:`~stargazer.session.faults.injectors.fault_cases` (sensor dropouts of 0.1-5 s,
NaN and out-of-range joints, reordered and duplicated packets; through the real UDP input
path an oversize datagram, a sender restart, the tracker's ``0`` (nobody in view), a still
instructor and a 3 m skeleton jump; a solver failing N cycles, a planner raising or returning
NaN, a backend raising, a director raising, a hostile YAML file hot-reloaded, the instructor
walking into the camera's keep-out) it runs the same scenario with the real stages, one of them
wrapped, on both paths: the in-process session, and the sensors, director and robot nodes over
Zenoh on loopback (:mod:`~stargazer.session.faults.nodes`), and reports limit violations (1 kHz),
exceptions escaping the session (must be 0), exceptions caught, arm stops, and whether the
take went on after the fault.  The clean take is the first row, for comparison::

    stargazer bench faults                    # smoke scenario, table on stdout
    stargazer bench faults --json faults.json --only dropout
    stargazer bench faults --path session     # only the in-process session (fast: no wall clock)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from pathlib import Path


def run_case(case, scenario: str = "smoke", duration: float | None = None, seed: int = 0, out=None,
             tree: str = "trees/stargazer.yaml") -> dict:
    """One take with ``case`` injected (a FaultCase, a list of them applied together, or None for
    the clean take); returns its row.  The session itself is ``row["session"]``."""
    from ..build import build_session, resolve_tree
    from ..config import SessionConfig
    from ..inputs import ScenarioSource

    cases = [] if case is None else list(case) if isinstance(case, (list, tuple)) else [case]
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="stargazer-fault-")
        out = tmp.name
    cfg = SessionConfig(tree=str(resolve_tree(tree)), out=Path(out), video=False, timeline=False, progress=False,
                        scenario_name=scenario, duration=duration, seed=seed)
    source = ScenarioSource(scenario, seed=seed)
    for c in cases:
        if c.stage == "source":
            source = c.make(source)
    session = build_session(cfg, source=source)
    for c in cases:
        if c.stage == "planner":
            session.planner = c.make(session.planner)
        elif c.stage == "backend":
            session.backend = c.make(session.backend)
            session.backend.clock = lambda: session.t_now
        elif c.stage == "director":
            session.director = c.make(session.director)
    escaped, error = 0, None
    t0 = time.perf_counter()
    result = None
    try:
        result = session.run()
    except Exception as err:  # what a fault must never do
        escaped, error = 1, "".join(traceback.format_exception_only(type(err), err)).strip()
    wall = time.perf_counter() - t0
    name = " + ".join(c.name for c in cases) if cases else "none (clean take)"
    row = {"fault": name, "exceptions_escaped": escaped, "error": error, "wall_s": round(wall, 2)}
    if result is not None:
        m = result.metrics
        after = max((c.after for c in cases), default=0.0)
        ok_after = sum(1 for p in session.records["/planner"] if p["t"] > after + 0.5 and p["status"] == "ok")
        ticks_after = sum(1 for c in session.records["/cues"] if c["t"] > after + 0.5)
        row.update({
            "limit_violations": sum(m["limits"].values()),
            "limits": m["limits"],
            "exceptions_caught": m.get("exceptions_caught", 0),
            "errors_by_stage": m.get("errors_by_stage", {}),
            "recoveries": m["recoveries"],
            "recoveries_by_reason": m["recoveries_by_reason"],
            "gate_blocked": m.get("gate_blocked", 0),
            "dropped_joints": m.get("dropped_joints", 0),
            "agreement": m.get("agreement"),
            "take_continued": bool(result.completed and not m.get("arm_stopped_at_end")
                                   and ok_after > 0 and ticks_after > 0),
        })
    else:
        row.update({"limit_violations": None, "take_continued": False})
    row["session"] = session
    if tmp is not None:
        tmp.cleanup()
    return row


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="smoke", help="scenario to inject faults into (default smoke)")
    parser.add_argument("--duration", type=float, default=None, help="seconds of each take (default: the scenario's)")
    parser.add_argument("--at", type=float, default=3.0, help="session time the faults start (default 3 s)")
    parser.add_argument("--only", help="run only the cases whose name contains this text")
    parser.add_argument("--tree", default="trees/stargazer.yaml")
    parser.add_argument("--path", choices=["both", "session", "nodes"], default="both",
                        help="the in-process session, the three nodes over Zenoh on loopback, or both (default)")
    parser.add_argument("--node-duration", type=float, default=12.0,
                        help="seconds of each take on the node path (wall clock; default 12)")


def run(args) -> int:
    from ..faults.injectors import fault_cases

    cases = [None] + [c for c in fault_cases(args.at) if not args.only or args.only in c.name]
    rows = []
    head = f"{'fault':28s}{'path':>9s}{'violations':>11s}{'escaped':>9s}{'caught':>8s}{'stops':>7s}{'continued':>11s}{'agreement':>11s}"
    print(f"stargazer bench faults: scenario {args.scenario}, faults from t = {args.at:g} s", flush=True)
    print(head)
    print("-" * len(head))
    paths = ["session", "nodes"] if args.path == "both" else [args.path]
    for case in cases:
        for path in paths:
            if path == "session":
                row = run_case(case, scenario=args.scenario, duration=args.duration, tree=args.tree)
                row.pop("session", None)
                row["path"] = "session"
            else:
                from ..faults.nodes import run_node_case

                row = run_node_case(case, scenario=args.scenario, duration=args.node_duration, tree=args.tree)
            rows.append(row)
            agree = row.get("agreement")
            print(f"{row['fault']:28s}{path:>9s}{_s(row.get('limit_violations')):>11s}{row['exceptions_escaped']:>9d}"
                  f"{_s(row.get('exceptions_caught')):>8s}{_s(row.get('recoveries')):>7s}"
                  f"{'yes' if row['take_continued'] else 'NO':>11s}{'n/a' if agree is None else f'{agree:.3f}':>11s}",
                  flush=True)
            if row.get("error"):
                print(f"    escaped: {row['error']}", file=sys.stderr)
    if "nodes" in paths and (not args.only or args.only in "zenoh peer disconnect"):
        # the multi-machine fault: SIGKILLed director and sensors node processes, restarted
        from ..faults.zenoh import print_row, zenoh_fault_row

        rows.append(zenoh_fault_row())
        print_row(rows[-1])
    bad = [r for r in rows if r["exceptions_escaped"] or r.get("limit_violations") or not r["take_continued"]]
    print(f"\n{len(rows) - len(bad)}/{len(rows)} takes with zero violations, no escaped exception, and the take going on")
    if getattr(args, "json", None):
        Path(args.json).write_text(json.dumps({"scenario": args.scenario, "at": args.at, "rows": rows}, indent=2) + "\n")
    return 0 if not bad else 1


def _s(v) -> str:
    return "n/a" if v is None else str(v)
