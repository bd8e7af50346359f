"""The camera problem a shot hands to the planner, and what the planner answers.

A shot never builds an optimisation problem; it fills a :class:`CameraRequest` each tick,
and the planner writes those numbers into the parameters of one NLP built once::

    req = CameraRequest(shot="action", subject=np.array([1.2, 0.0, 0.1]),
                        subject_size=0.3, frame_fraction=1/3)
    result = planner.update(PlannerInput(t=0.0, q=q, dq=dq, request=req))
    result.q, result.dq        # next joint waypoint for the smoother

Conventions: metres and radians in the robot base frame; ``pitch`` is the angle of the
optical axis below the horizontal (0 = level, pi/2 = straight down); ``look_dir`` is a
ground-plane (x, y) unit vector the optical axis should point along; the image point
``image_target`` is (u, v) in [0, 1] from the top-left corner, so (0.5, 1/3) puts the
subject on the upper third line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

BASE_FOV_DEG = 60.0  # horizontal field of view at zoom 1 (the prototype's phone)


@dataclass(frozen=True)
class Weights:
    """Cost weights; 0 switches a term off.  Defaults are the paper's."""

    smooth: float = 1.0
    distance: float = 0.2
    pitch: float = 0.0
    orientation: float = 0.5
    framing: float = 1.0


@dataclass(frozen=True)
class OrbitSpec:
    """An orbit: the reference moves along an arc around ``center``.

    ``t0`` is the session time the orbit started; the planner derives the reference on
    the arc from ``t - t0``, so the centre may move and the shot may end at any tick.
    """

    center: np.ndarray
    radius: float = 0.6
    pitch: float = math.pi / 6
    arc: float = math.pi / 4
    duration: float = 10.0
    t0: float = 0.0
    direction: int = 1  # +1 counter-clockwise seen from above, -1 clockwise


def fov_at(zoom: float) -> float:
    """Horizontal field of view (rad) of the camera at digital ``zoom`` (1 = ``BASE_FOV_DEG``)."""
    return 2.0 * math.atan(math.tan(math.radians(BASE_FOV_DEG) / 2.0) / max(zoom, 1e-6))


def fov_deg(zoom: float) -> float:
    """:func:`fov_at` in degrees, as renderers take it: ``backend.render(fov_deg=fov_deg(2.0))``."""
    return math.degrees(fov_at(zoom))


@dataclass(frozen=True)
class Sphere:
    center: np.ndarray
    radius: float


@dataclass(frozen=True)
class CameraRequest:
    shot: str
    subject: np.ndarray
    subject_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: how the planner extrapolates ``subject_velocity`` over its horizon: None = constant
    #: velocity; a time constant (s) = the velocity decays, so the subject is predicted at most
    #: that far ahead along it (0 = no prediction)
    prediction_tau: float | None = None
    #: what ``subject`` was located from (``point:hands_mid``, ``prop:mug``, ``fixed``), for scoring
    subject_source: str | None = None
    #: diameter of what must fit in the frame (m)
    subject_size: float = 0.3
    #: fraction of the frame width ``subject_size`` should span; ignored when ``distance`` is set
    frame_fraction: float | None = 1.0 / 3.0
    #: desired camera-subject distance (m); None derives it from ``frame_fraction``
    distance: float | None = None
    zoom: float = 1.0
    image_target: tuple[float, float] = (0.5, 0.5)
    pitch: float | None = None
    look_dir: np.ndarray | None = None
    weights: Weights = field(default_factory=Weights)
    movement: str = "track"  # track | orbit | truck
    orbit: OrbitSpec | None = None
    keepouts: tuple[Sphere, ...] = ()
    #: image width / height, for image-space framing
    aspect: float = 16.0 / 9.0

    @property
    def fov(self) -> float:
        """Horizontal field of view (rad) after zoom."""
        return fov_at(self.zoom)

    def desired_distance(self) -> float:
        """Distance at which ``subject_size`` spans ``frame_fraction`` of the width, or ``distance``."""
        if self.distance is not None:
            return float(self.distance)
        frac = self.frame_fraction or (1.0 / 3.0)
        return float(self.subject_size / (2.0 * frac * math.tan(self.fov / 2.0)))


@dataclass(frozen=True)
class PlannerInput:
    t: float
    q: np.ndarray
    dq: np.ndarray
    request: CameraRequest


@dataclass(frozen=True)
class PlanResult:
    #: the next joint waypoint (at ``t + dt``) and its velocity, for the smoother
    q: np.ndarray
    dq: np.ndarray
    dt: float
    #: the whole horizon, (N + 1, 7), row 0 is the current configuration
    trajectory: np.ndarray
    #: "ok", or "fallback" when the solver failed and the shifted previous plan was used
    status: str
    solve_ms: float
    cost: float = float("nan")
    #: image-plane distance of the subject from its target at the planned next pose, fraction of width
    framing_error: float = float("nan")
    camera_position: np.ndarray | None = None
    #: the planner's own verdict that the request cannot be met; None: the session judges
    #: (3 cycles running that are not "ok")
    infeasible: bool | None = None
