"""Build a take from its configuration: the real stages, or any of them passed in.

::

    session = build_session(SessionConfig(tree="trees/stargazer.yaml", out="out"), source=ScenarioSource("lego"))
    session = build_session(cfg, planner=my_planner)        # swap one stage (benches, fault injection)

Backends and planners come from their registries (:mod:`stargazer.robot.registry`,
:mod:`stargazer.planner.registry`), trees from :func:`resolve_tree`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import UserError
from ..planner.registry import make_planner
from ..robot.kinematics import default_kinematics
from ..robot.registry import make_backend
from .config import SessionConfig
from .inputs import ScenarioSource
from .session import Session
from .stages import as_source
from .trees import DEFAULT_TREE, resolve_tree  # noqa: F401  (part of this module's API)

def backend_settings(cfg: SessionConfig) -> dict:
    """What the backend registry's factories need from a take's configuration."""
    # with the render worker (or no video) a PyBullet instance never draws: no GL context needed
    draws = cfg.video and cfg.render_process is False and cfg.camera is None
    return {"render_size": tuple(cfg.size), "egl": draws, "host": cfg.robot_host, "yes": cfg.yes,
            "allow_no_realtime": cfg.allow_no_realtime, "dynamics_factor": cfg.dynamics_factor,
            "torque_thresholds": cfg.collision_torque, "force_thresholds": cfg.collision_force}


def build_session(cfg: SessionConfig, source=None, *, backend=None, planner=None, director=None, detector=None,
                  monitor=None) -> Session:
    """A :class:`Session` with the real stages; any of them may be passed in instead."""
    kin = default_kinematics()
    if not Path(cfg.tree).exists():
        cfg.tree = str(resolve_tree(str(cfg.tree)))
    if source is None:
        source = ScenarioSource(cfg.scenario_name or "smoke", seed=cfg.seed)
    source = as_source(source)
    if cfg.scenario_name is None:
        cfg.scenario_name = source.scenario if isinstance(source.scenario, str) else source.name
    shots = None
    if director is None:
        from ..director.director import Director
        from ..shots.library import ShotLibrary

        shots = ShotLibrary.load()
        director = Director.load(cfg.tree, shots)
        try:
            director.watch()
        except Exception:  # no hot reload then; the take goes on
            pass
    if detector is None and not source.provides_cues:
        from ..cues.detectors import CueDetector

        intent = None
        try:  # load the speech model now, not at the first utterance in the middle of the take
            from ..cues.speech import IntentClassifier

            intent = IntentClassifier.load_default()
            intent.classify("take a closer look")
        except Exception as err:
            print(f"warning: speech intent model not preloaded ({type(err).__name__}: {err})", file=sys.stderr)
            intent = None
        detector = CueDetector(cfg.detectors, intent_classifier=intent, scene=source.scene)
    if planner is None:
        live = cfg.realtime or source.live or cfg.backend == "franka"
        planner = make_planner(cfg.planner, kin, realtime=live)
    if backend is None:
        backend = make_backend(cfg.backend, scene=source.scene, **backend_settings(cfg))
    return Session(cfg, source=source, detector=detector, director=director, planner=planner, backend=backend,
                   kin=kin, monitor=monitor, shots=shots)
