"""``stargazer bench TARGET``: benchmarks that print our figures beside the baseline's.

Each target is a module with ``add_arguments(parser)`` and ``run(args) -> int``; it prints
a table and writes JSON (``--json PATH``).  Timing targets live here, never in unit tests.
"""

from __future__ import annotations

import argparse
import importlib
import sys

TARGETS: dict[str, tuple[str, str]] = {
    "planner": ("stargazer.planner.bench", "receding-horizon planner vs. the paper's SLSQP baseline"),
    "director": ("stargazer.director.bench", "tick time of the default tree on a realistic cue stream"),
    "cues": ("stargazer.cues.bench", "detector latency, false activations, classifier and speech P/R"),
    "session": ("stargazer.session.bench.session", "real-time factor, memory and scores of whole sessions"),
    "live": ("stargazer.session.bench.live", "a live UDP take at 30 Hz with video: stamps against arrival, lag, dropped frames"),
    "transport": ("stargazer.session.bench.transport", "Zenoh pub->sub latency and message rates"),
    "robot": ("stargazer.robot.bench_franky", "franky-sim tracking: streaming our Ruckig output vs. franky's own waypoints"),
    "input": ("stargazer.cues.bench_input", "live input: Kinect parse, hostile YAML, arrival stamps, UDP flood"),
    "faults": ("stargazer.session.bench.faults", "fault injection: violations, recoveries, continuity"),
    "calibration": ("stargazer.sensing.bench_calibration", "calibration errors: intrinsics on real photos, hand-eye and extrinsics in PyBullet"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for name, (module, help_text) in TARGETS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as err:
            if err.name != module:
                raise
            p.set_defaults(_bench=None, _bench_missing=module)
            continue
        mod.add_arguments(p)
        p.set_defaults(_bench=mod.run)


def run(args: argparse.Namespace) -> int:
    if args._bench is None:
        print(f"stargazer bench {args.target}: not available in this build ({args._bench_missing} is missing)", file=sys.stderr)
        return 2
    return int(args._bench(args) or 0)
