"""``stargazer replay LOG --tree OTHER.yaml --out DIR2``: the director and planner re-run on a recorded take.

The recorded ``/cues`` (default) or ``/instructor`` frames (``--stream instructor``, the cue
detectors run again) drive a new director and planner; the new outputs go to ``--out``, and
the two takes' scores are printed side by side::

    stargazer run --scenario lego --out take1
    stargazer replay take1/session.mcap --tree trees/object-lock.yaml --out take1-lock
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .cli_run import add_session_arguments, config_from_args, execute


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="a recorded session.mcap (or its directory)")
    parser.add_argument("--stream", choices=["cues", "instructor"], default="cues",
                        help="replay the recorded cues (default) or re-detect cues from the instructor frames")
    add_session_arguments(parser, tree_default=None)


def run(args) -> int:
    from .inputs import LogSource

    source = LogSource(args.log, mode=args.stream)
    if args.tree is None:
        args.tree = source.meta.get("tree") or "trees/stargazer.yaml"
    cfg = config_from_args(args)
    cfg.scenario_name = source.scenario
    if args.seed == 0 and source.meta.get("seed") is not None:
        cfg.seed = int(source.meta["seed"])
    print(f"replaying {source.path} ({source.duration:.1f} s, stream {args.stream}) with tree {cfg.tree}", flush=True)
    code = execute(cfg, source)
    before = source.path.parent / "metrics.json"
    after = Path(cfg.out) / "metrics.json"
    if before.exists() and after.exists():
        a, b = json.loads(before.read_text()), json.loads(after.read_text())
        print(f"{'':24s}{'recorded':>12s}{'replay':>12s}")
        for label, get in (("agreement", lambda m: m.get("agreement")),
                           ("shot changes", lambda m: len(m.get("transitions", []))),
                           ("planner failures", lambda m: m.get("planner", {}).get("failures")),
                           ("recoveries", lambda m: m.get("recoveries"))):
            print(f"{label:24s}{_fmt(get(a)):>12s}{_fmt(get(b)):>12s}")
    return code


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    return f"{v:.3f}" if isinstance(v, float) else str(v)
