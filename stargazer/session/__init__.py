"""Runs a take: cues -> director -> planner -> guarded 1 kHz stream -> robot, and its outputs.

::

    from stargazer.session import SessionConfig, build_session, ScenarioSource
    result = build_session(SessionConfig(out="out", video=False), source=ScenarioSource("smoke")).run()

Folders, in the order of the data flow: ``inputs/`` (where instructor frames come from),
the run loop (``session.py`` with ``schedule.py``, ``stages.py``, ``controls.py``,
``watchdog.py``), ``outputs/`` (log, video, timeline, metrics, cut), ``monitor/`` (the web
camera monitor), ``nodes/`` (the stages as Zenoh processes), ``faults/`` and ``bench/``.
"""

from .build import DEFAULT_TREE, build_session, resolve_tree
from .config import SessionConfig, SessionResult
from .inputs import LogSource, ScenarioSource, UdpSource, open_source
from .session import Session

__all__ = ["DEFAULT_TREE", "LogSource", "ScenarioSource", "Session", "SessionConfig", "SessionResult", "UdpSource",
           "build_session", "open_source", "resolve_tree"]
