"""The planners ``--planner`` can name, in one table (the command line reads its choices here)::

    from stargazer.planner.registry import PLANNERS, make_planner
    planner = make_planner("mpc", kin)                  # ours: the receding-horizon camera problem
    planner = make_planner("baseline", kin)             # the paper's single-step SLSQP
    planner = make_planner("mpc", kin, realtime=False)  # off the wall clock: no solve time-out

Off the wall clock a slow solve is not a time-out: the take then depends only on its inputs
(replays are exact, load does not matter).
"""

from __future__ import annotations

from typing import Callable

from ..errors import UserError


def _mpc(kin, realtime: bool = True):
    from .mpc import CameraPlanner, PlannerConfig

    return CameraPlanner(kin=kin, config=PlannerConfig() if realtime else PlannerConfig(time_limit=10.0))


def _baseline(kin, realtime: bool = True):
    from .baseline import BaselinePlanner

    return BaselinePlanner(kin=kin)


#: name -> (factory(kin, realtime), one-line help)
PLANNERS: dict[str, tuple[Callable, str]] = {
    "mpc": (_mpc, "ours: CasADi receding-horizon camera problem, horizon followed by Ruckig"),
    "baseline": (_baseline, "the paper's single-step SLSQP with a DLS IK step"),
}
ALIASES = {"ours": "mpc"}


def make_planner(name: str, kin, realtime: bool = True):
    try:
        factory, _ = PLANNERS[ALIASES.get(name, name)]
    except KeyError:
        raise UserError(f"unknown planner '{name}' (use {' or '.join(sorted(PLANNERS))})") from None
    return factory(kin, realtime=realtime)
