"""Runs a take: cues -> director -> planner -> guarded 1 kHz stream -> robot, and its outputs.

::

    from stargazer.session import SessionConfig, build_session, ScenarioSource
    result = build_session(SessionConfig(out="out", video=False), source=ScenarioSource("smoke")).run()

Folders, in the order of the data flow: ``inputs/`` (where instructor frames come from),
the run loop (``session.py`` with ``schedule.py``, ``stages.py``, ``controls.py``,
``watchdog.py``), ``outputs/`` (log, video, timeline, metrics, cut), ``monitor/`` (the web
camera monitor), ``nodes/`` (the stages as Zenoh processes), ``faults/`` and ``bench/``.
"""

import importlib

#: name -> the module that defines it, imported on first use (PEP 562): the command line imports
#: ``stargazer.session.cli_run`` without loading the planner, the robot and scipy
_WHERE = {
    "build_session": "build", "DEFAULT_TREE": "trees", "resolve_tree": "trees",
    "SessionConfig": "config", "SessionResult": "config",
    "LogSource": "inputs", "ScenarioSource": "inputs", "UdpSource": "inputs", "open_source": "inputs",
    "Session": "session",
}

__all__ = ["DEFAULT_TREE", "LogSource", "ScenarioSource", "Session", "SessionConfig", "SessionResult", "UdpSource",
           "build_session", "open_source", "resolve_tree"]


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
