"""The contracts between the session and its stages, with no-op defaults.

The run loop calls exactly these methods and reads exactly these attributes; a stage that
derives from its contract inherits a harmless default for everything it does not do, so the
loop never probes (``getattr``, ``inspect.signature``) for optional features::

    class MySource(InstructorSource):        # poll() is the one method a source must write
        name, duration = "mine", 10.0
        def poll(self, t):
            return [InstructorState(t=t, joints={"head": (1.4, 0.0, 1.6)})]

    source = as_source(MySource())           # a class that does not derive gets the defaults too

Contracts: :class:`InstructorSource` (frames in), :class:`Detector` (frames -> cues),
:class:`DirectorStage` (cues -> shot and request), :class:`PlannerStage` (request -> joint
waypoints), :class:`~stargazer.robot.backend.Backend` (samples -> the arm) and
:class:`MonitorSink` (the live view and its controls).  ``as_*`` wraps
an object that does not derive from its contract in an adapter that fills in the defaults
(the fault injectors, test doubles and foreign stages), once, when the session is built.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

__all__ = ["InstructorSource", "Detector", "DirectorStage", "PlannerStage", "as_source", "as_detector",
           "as_director", "as_planner", "as_backend", "as_monitor", "MonitorSink", "planner_period"]


@runtime_checkable
class InstructorSource(Protocol):
    """Where the instructor's frames come from, on the session clock."""

    #: shown in the log and metrics
    name: str = "?"
    #: seconds, or None for a live source that runs until stopped
    duration: float | None = None
    #: True when the source follows the wall clock (the session then paces itself to it)
    live: bool = False
    #: True when the source hands over recorded cues (:meth:`cues_at`) instead of frames to detect
    provides_cues: bool = False
    #: counters for metrics.json (``source_stats``)
    stats: dict = {}
    #: the scenario the take follows (a Scenario, or its name), for the expected shots and modifiers
    scenario = None
    #: what stands on the bench (a :class:`~stargazer.robot.scene.Scene`: drawn, met by the pointing ray), or None
    scene = None

    def poll(self, t: float) -> list:
        """The frames (``InstructorState``) that arrived up to ``t``, oldest first."""
        ...

    def cues_at(self, t: float):
        """The recorded cues at ``t`` (sources with ``provides_cues``), else None."""
        return None

    def truth(self, t: float):
        """The noise-free instructor at ``t`` (poses the simulator's avatar), or None."""
        return None

    def expected(self, t: float) -> str | None:
        """The shot kind the scenario expects at ``t``, or None."""
        return None

    def sensor_model(self) -> dict | None:
        """The simulated sensors' settings, for the log and metrics, or None."""
        return None

    def rebase(self, t: float) -> None:
        """Session time ``t`` is now again (after a pause): a live source re-anchors its stamps."""
        return None

    def observe_camera(self, position) -> None:
        """Where the robot camera is now (a simulated instructor looks at the real lens)."""
        return None

    def preview(self):
        """The sensing camera's latest picture with what was sensed drawn on (RGB), or None."""
        return None

    def close(self) -> None:
        return None


@runtime_checkable
class Detector(Protocol):
    """Sensor frames -> :class:`~stargazer.cues.cueset.Cues` (``camera_position``: the robot camera's, for gaze)."""

    def update(self, state, camera_position=None): ...


@runtime_checkable
class DirectorStage(Protocol):
    """Cues (and the planner's last verdict) -> the shot, its request and a tick snapshot."""

    def tick(self, cues, feedback=None): ...

    def poll_reload(self, wait: float = 0.0):
        """None = no file changed (or still parsing); [] = reloaded; a list of problems = the edit was
        refused.  ``wait``: seconds to wait for a parse in flight (0 in a live take: never stall a tick)."""
        return None

    def reload(self) -> list:
        return []

    def request_reload(self) -> None:
        """Start a reload without waiting; its result comes back from :meth:`poll_reload`."""
        return None

    def tree_structure(self) -> dict | None:
        return None


@runtime_checkable
class MonitorSink(Protocol):
    """Where the take shows itself live (the web monitor, or the bus) and where its controls come from."""

    #: False when the monitor draws its own picture (the director node's bus): no preview frames are rendered for it
    wants_frames: bool = True

    def publish(self, kind: str, data) -> None: ...

    def controls(self) -> list:
        return []


@runtime_checkable
class PlannerStage(Protocol):
    """A camera request and the commanded state -> the next joint waypoints (a ``PlanResult``)."""

    #: seconds between planner updates
    period: float = 0.1
    #: True when the planner's horizon is for the smoother to follow (``PlanResult.trajectory``)
    follows_horizon: bool = True

    def reset(self, q) -> None: ...

    def update(self, inp): ...


def planner_period(planner) -> float:
    """The planner's update period: its ``period``, else its ``config.dt``, else 0.1 s."""
    p = getattr(planner, "period", None)
    if p is None:
        p = getattr(getattr(planner, "config", None), "dt", None)
    return float(p) if p else 0.1


class _Adapter:
    """Forwards everything to ``inner``; the contract's defaults fill what ``inner`` lacks."""

    def __init__(self, inner):
        object.__setattr__(self, "inner", inner)

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def __setattr__(self, name, value):
        setattr(self.inner, name, value)


def _adapt(obj, contract: str, defaults: dict[str, Any]):
    if obj is None or isinstance(obj, _Adapter):
        return obj
    missing = {k: v for k, v in defaults.items() if not hasattr(obj, k)}
    if not missing:
        return obj
    cls = type(f"{type(obj).__name__}As{contract}", (_Adapter,), missing)
    return cls(obj)


def _none(self, *a, **k):
    return None


def as_source(src):
    return _adapt(src, "InstructorSource", {"name": "?", "duration": None, "live": False, "provides_cues": False,
                                          "stats": {}, "scenario": None, "scene": None, "cues_at": _none, "observe_camera": _none, "truth": _none, "expected": _none,
                                          "sensor_model": _none, "rebase": _none, "preview": _none, "close": _none})


class _PositionlessDetector(_Adapter):
    """A detector whose ``update`` takes only the frame: the camera position is dropped."""

    def update(self, state, camera_position=None):
        return self.inner.update(state)


def as_detector(det):
    """A detector with ``update(state, camera_position=None)``, probed once here and never in the loop."""
    if det is None or isinstance(det, _Adapter):
        return det
    import inspect

    try:
        params = inspect.signature(det.update).parameters
    except (TypeError, ValueError):
        return det
    return det if "camera_position" in params else _PositionlessDetector(det)


def as_director(director):
    return _adapt(director, "DirectorStage", {"poll_reload": _none, "reload": lambda self: [],
                                              "request_reload": _none, "tree_structure": _none})


def as_planner(planner):
    return _adapt(planner, "PlannerStage", {"period": planner_period(planner), "follows_horizon": True})


def as_monitor(monitor):
    return _adapt(monitor, "MonitorSink", {"wants_frames": True, "controls": lambda self: []})


def as_backend(backend):
    return _adapt(backend, "Backend", {"name": "?", "recover": _none, "close": _none,
                                    "render": lambda self, fov_deg=60.0, width=640, height=360: None,
                                    "set_instructor": _none})
