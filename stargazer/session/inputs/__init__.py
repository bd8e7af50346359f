"""Where a session's instructor frames come from: a scenario, UDP sensors, or a recorded log.

Every source is an :class:`~stargazer.session.stages.InstructorSource` on the session clock::

    src = ScenarioSource("lego", seed=0)     # or UdpSource(), or LogSource("out/session.mcap")
    src.poll(t)        # sensor frames (InstructorState) that arrived up to t, oldest first
    src.truth(t)       # the noise-free instructor at t (poses the simulator's avatar), or None
    src.expected(t)    # the shot kind the scenario expects at t, or None
    src.duration       # seconds, or None for a live source that runs until stopped

A :class:`LogSource` in ``"cues"`` mode also hands back the recorded :class:`~stargazer.cues.
cueset.Cues` (``src.cues_at(t)``), so a replay feeds the director exactly the cues of the take.
"""

from __future__ import annotations

from ...errors import UserError
from ..stages import InstructorSource
from .recorded import LogSource
from .scenario import ScenarioSource
from .udp import UdpSource

__all__ = ["InstructorSource", "LogSource", "ScenarioSource", "UdpSource", "open_camera", "open_source"]


def open_camera(src: str, calibration: str | None = None, depth: str | None = None,
                duration: float | None = None) -> InstructorSource:
    """A camera seen through MediaPipe (:class:`~stargazer.sensing.source.CameraInstructorSource`).

    ``src``: a device index, a stream URL or a video file (with ``depth="realsense"``: a serial
    number, or a digit for the first RealSense); ``calibration``: a ``stargazer calibrate`` file
    with the camera's pose in the robot base frame (None: an uncalibrated guess, with a warning).
    """
    import sys

    from ...sensing.source import CameraInstructorSource

    if depth not in (None, "realsense"):
        raise UserError(f"unknown depth camera '{depth}' (use realsense, or none for a plain webcam)")
    cam = None
    if calibration:
        from ...sensing.calibration import load_camera_model

        cam = load_camera_model(calibration)
    else:
        print("warning: no --calibration: the camera's pose is a guess (run stargazer calibrate extrinsics)",
              file=sys.stderr)
    return CameraInstructorSource(src, cam, depth=depth, duration=duration)


def open_source(spec: str | None, scenario: str | None, seed: int = 0, duration: float | None = None, sensor=None,
                calibration: str | None = None, depth: str | None = None, **udp) -> InstructorSource:
    """The source a ``--source`` argument names: ``scenario`` (default), ``udp``, ``camera:SRC``, ``log:PATH``."""
    spec = spec or "scenario"
    if spec == "scenario":
        if not scenario:
            raise UserError("a scenario is needed (--scenario NAME|FILE), or pick --source udp|log:PATH")
        return ScenarioSource(scenario, seed=seed, sensor=sensor)
    if spec == "udp":
        return UdpSource(duration=duration, **udp)
    if spec.startswith("log:"):
        return LogSource(spec[4:], mode="instructor")
    if spec.startswith("camera:"):
        return open_camera(spec[len("camera:"):], calibration=calibration, depth=depth, duration=duration)
    raise UserError(f"unknown cue source '{spec}' (use scenario, udp, camera:SRC or log:PATH)")
