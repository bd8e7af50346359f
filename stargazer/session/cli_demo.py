"""``stargazer demo``: the bundled default tree on a bundled scenario, into ``./stargazer-demo/``.

::

    stargazer demo                      # lego scenario, video on, progress bar, prints the outputs
    stargazer demo --scenario smoke --no-video --out /tmp/demo
"""

from __future__ import annotations

import argparse

from .cli_run import DEFAULT_TREE, add_session_arguments, config_from_args, execute


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="lego", help="bundled scenario (default lego) or a scenario YAML")
    add_session_arguments(parser, tree_default=DEFAULT_TREE, out_default="stargazer-demo")


def run(args) -> int:
    from .inputs import ScenarioSource

    cfg = config_from_args(args)
    cfg.scenario_name = args.scenario
    print(f"stargazer demo: tree {cfg.tree}, scenario {args.scenario}, backend {cfg.backend}, "
          f"writing to {cfg.out}/", flush=True)
    return execute(cfg, ScenarioSource(args.scenario, seed=cfg.seed))
