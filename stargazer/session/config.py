"""What a take is asked to do (:class:`SessionConfig`) and what it gave (:class:`SessionResult`)::

    cfg = SessionConfig(tree="trees/stargazer.yaml", out="out", video=False, duration=20.0)
    result = build_session(cfg).run()
    result.metrics["agreement"], result.outputs["log"]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .monitor.preview import ZOOM_TAU
from .outputs.foxglove import FoxgloveOptions
from .watchdog import WatchdogConfig


@dataclass
class SessionConfig:
    tree: str | Path = "trees/stargazer.yaml"
    out: str | Path = "stargazer-out"
    backend: str = "pybullet"
    realtime: bool = False
    video: bool = True
    #: also write video_overlay.mp4 with the camera-monitor overlay
    overlay: bool = True
    fps: float = 15.0
    size: tuple[int, int] = (640, 360)
    seed: int = 0
    #: "mpc" (ours) or "baseline" (the paper's single-step SLSQP)
    planner: str = "mpc"
    #: stop after this many seconds (default: the source's duration)
    duration: float | None = None
    director_rate: float = 30.0
    #: a live (or --realtime) take further behind the wall clock than this (s) goes on from now:
    #: the backlog of session time is skipped, counted in metrics.live.clock_skips / skipped_s
    max_lag: float = 0.25
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    keepout_head: float = 0.25
    keepout_hands: float = 0.08
    settle_tolerance: float = 0.05
    #: time constant (s) of the eased digital zoom
    zoom_tau: float = ZOOM_TAU
    timeline: bool = True
    progress: bool = True
    monitor_port: int | None = None
    q0: Any = None
    robot_host: str | None = None
    yes: bool = False
    #: run libfranka without a real-time kernel (RealtimeConfig.Ignore; simulators, tests)
    allow_no_realtime: bool = False
    #: fraction of the arm's dynamics the Franka's own start-up move may use
    dynamics_factor: float = 0.1
    #: Franka collision thresholds (7 joint torques in Nm, 6 Cartesian force/torque values); None = the backend's defaults
    collision_torque: tuple[float, ...] | None = None
    collision_force: tuple[float, ...] | None = None
    #: log every 1 kHz command sample (batched per planner period)
    log_commands: bool = True
    #: render video in a second process (default: yes for the PyBullet backend)
    render_process: bool | None = None
    scenario_name: str | None = None
    #: a real camera for the video instead of the backend's render: a device index, a stream URL
    #: or a video file (OpenCV capture; zoom is a digital crop, eased over ``camera_zoom_time`` s)
    camera: str | int | None = None
    #: a YAML file overriding ``stargazer/cues/detectors.yaml`` (only the parameters it names)
    detectors: str | None = None
    camera_zoom_time: float = 0.6
    #: the foxglove.* channels of session.mcap (the take as a Foxglove scene); FoxgloveOptions(enabled=False): none
    foxglove: FoxgloveOptions = field(default_factory=FoxgloveOptions)
    #: a calibration file with the sensing camera's pose (``stargazer calibrate extrinsics``), drawn on /tf
    sensing_camera: str | None = None


@dataclass
class SessionResult:
    out: Path
    metrics: dict
    outputs: dict[str, Path]
    events: list[dict]
    completed: bool
    exceptions: int = 0
    #: the small topics kept in memory for the metrics ({topic: [message, ...]})
    records: dict = field(default_factory=dict)
