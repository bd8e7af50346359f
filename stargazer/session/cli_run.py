"""``stargazer run``: one take with a tree, a cue source and a backend, into an output directory.

::

    stargazer run --tree trees/stargazer.yaml --scenario lego --backend pybullet --out out/
    stargazer run --scenario smoke --no-video --fast --out /tmp/smoke
    stargazer run --source udp --realtime --duration 120 --out live/      # real sensors
    stargazer run --source log:out/session.mcap --tree trees/object-lock.yaml --out out2/

Outputs in ``--out``: ``session.mcap``, ``metrics.json``, ``video.mp4`` and
``video_overlay.mp4`` (unless ``--no-video``), ``timeline.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..planner.registry import PLANNERS
from ..robot.registry import BACKENDS
from .trees import DEFAULT_TREE, resolve_tree  # noqa: F401  (the tree arguments resolve here)


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = text.lower().split("x")
        w, h = int(w), int(h)
        if w < 16 or h < 16 or w > 4096 or h > 4096:
            raise ValueError
        return w, h
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 640x360, got '{text}'") from None


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got '{text}'") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got '{text}'")
    return v


def _sensor_setting(text: str) -> tuple[str, str]:
    from ..sim.sensor import SensorModel

    key, eq, value = text.partition("=")
    if not eq or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE such as latency_s=0.1, got '{text}'")
    try:
        SensorModel().replaced(**{key.strip(): value})
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return key.strip(), value


def _udp_port(text: str) -> tuple[str, int | None]:
    streams = ("json", "kinect", "mediapipe", "speech")
    name, _, port = text.partition("=")
    if name not in streams or not port:
        raise argparse.ArgumentTypeError(f"expected STREAM=PORT with STREAM one of {', '.join(streams)}, got '{text}'")
    if port == "off":
        return name, None
    try:
        value = int(port)
        if not 0 <= value <= 65535:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{port}' is not a port number (0-65535 or off)") from None
    return name, value


def _thresholds(n: int, what: str):
    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected one number or {n} comma-separated numbers ({what}), "
                                             f"got '{text}'") from None
        if len(vals) not in (1, n):
            raise argparse.ArgumentTypeError(f"expected one number or {n} comma-separated numbers ({what}), "
                                             f"got {len(vals)}")
        if not all(0 < v <= 100 for v in vals):
            raise argparse.ArgumentTypeError(f"collision thresholds must be in (0, 100] ({what}), got '{text}'")
        return vals * n if len(vals) == 1 else vals
    return parse


def add_franka_arguments(parser: argparse.ArgumentParser) -> None:
    """The real arm's settings (``--backend franka``), for run/demo/replay and the robot node."""
    from ..robot.backend import DEFAULT_FORCE_THRESHOLDS, DEFAULT_TORQUE_THRESHOLDS

    parser.add_argument("--robot-host", help="Franka controller address (with --backend franka)")
    parser.add_argument("--yes", action="store_true", help="skip the confirmation before moving a real robot")
    parser.add_argument("--ignore-realtime-kernel", action="store_true",
                        help="let libfranka run without a real-time kernel (franky-sim, testing only)")
    parser.add_argument("--dynamics-factor", type=_positive, default=0.1,
                        help="speed fraction of the Franka's slow start-up move (default 0.1)")
    parser.add_argument("--collision-torque", type=_thresholds(7, "Nm per joint"), metavar="NM[,NM...]",
                        default=DEFAULT_TORQUE_THRESHOLDS,
                        help="Franka joint torque collision thresholds, one for all or 7 (default "
                             + ",".join(f"{v:g}" for v in DEFAULT_TORQUE_THRESHOLDS) + ")")
    parser.add_argument("--collision-force", type=_thresholds(6, "N and Nm, x y z then about x y z"),
                        metavar="N[,N...]", default=DEFAULT_FORCE_THRESHOLDS,
                        help="Franka Cartesian force/torque collision thresholds, one for all or 6 (default "
                             + ",".join(f"{v:g}" for v in DEFAULT_FORCE_THRESHOLDS) + ")")


def franka_settings(args) -> dict:
    """SessionConfig fields from :func:`add_franka_arguments`."""
    return {"robot_host": getattr(args, "robot_host", None), "yes": bool(getattr(args, "yes", False)),
            "allow_no_realtime": bool(getattr(args, "ignore_realtime_kernel", False)),
            "dynamics_factor": float(getattr(args, "dynamics_factor", 0.1)),
            "collision_torque": tuple(getattr(args, "collision_torque", None) or ()) or None,
            "collision_force": tuple(getattr(args, "collision_force", None) or ()) or None}


def add_session_arguments(parser: argparse.ArgumentParser, *, tree_default: str | None = DEFAULT_TREE,
                          out_default: str | None = None) -> None:
    """Arguments shared by run, demo and replay."""
    parser.add_argument("--tree", default=tree_default, help=f"behaviour tree YAML (default {tree_default})")
    parser.add_argument("--out", default=out_default, required=out_default is None, metavar="DIR",
                        help="output directory" + (f" (default {out_default})" if out_default else ""))
    parser.add_argument("--backend", default="pybullet", choices=sorted(BACKENDS), help="robot backend")
    add_franka_arguments(parser)
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--realtime", action="store_true",
                      help="pace the session to the wall clock (default with --monitor or --source udp)")
    pace.add_argument("--fast", action="store_true", help="run as fast as possible (default)")
    parser.add_argument("--video", action=argparse.BooleanOptionalAction, default=True,
                        help="write video.mp4 from the robot camera (default on)")
    parser.add_argument("--overlay", action=argparse.BooleanOptionalAction, default=True,
                        help="also write video_overlay.mp4 with the camera-monitor overlay")
    parser.add_argument("--fps", type=_positive, default=15.0, help="video frame rate (default 15)")
    parser.add_argument("--size", type=_size, default=(640, 360), help="video size WxH (default 640x360)")
    parser.add_argument("--camera", metavar="SRC",
                        help="take the video from a real camera instead of the render: a device index (0), "
                             "a stream URL (a phone's camera app) or a video file; a live camera implies --realtime")
    parser.add_argument("--monitor", nargs="?", type=int, const=0, default=None, metavar="PORT",
                        help="serve the camera monitor on 127.0.0.1 (free port unless PORT)")
    parser.add_argument("--planner", default="mpc", choices=sorted(PLANNERS),
                        help="our receding-horizon planner (default) or the paper's baseline")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the simulated sensors (default 0)")
    parser.add_argument("--detectors", metavar="FILE",
                        help="YAML overriding cue detector parameters (see stargazer/cues/detectors.yaml)")
    parser.add_argument("--duration", type=_positive, help="stop after this many seconds")
    parser.add_argument("--watchdog", type=_positive, default=0.5, metavar="S",
                        help="stop the arm when cues, director or planner stall this long (default 0.5 s)")
    parser.add_argument("--timeline", action=argparse.BooleanOptionalAction, default=True, help="draw timeline.png")
    parser.add_argument("--foxglove", action=argparse.BooleanOptionalAction, default=True,
                        help="write the foxglove.* channels in session.mcap: the take opens in Foxglove as a 3D scene "
                             "(default on)")
    parser.add_argument("--log-images", type=float, default=5.0, metavar="FPS",
                        help="robot camera frames kept in session.mcap for Foxglove, per second, 320 px wide "
                             "(default 5; 0 = none)")
    parser.add_argument("--sensing-camera", metavar="FILE",
                        help="a calibration file with the sensing camera's pose (stargazer calibrate extrinsics), "
                             "drawn as a frame in Foxglove")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", help="bundled scenario name (lego, smoke, ...) or a scenario YAML")
    parser.add_argument("--source", default="scenario", metavar="SOURCE",
                        help="cue source: scenario (default), udp, camera:SRC (a webcam index, stream URL or video "
                             "file seen through MediaPipe), or log:PATH (a recorded session.mcap)")
    parser.add_argument("--depth", choices=["realsense"], help="with --source camera:SRC: an RGB-D camera (SRC is its "
                        "serial number, or 0 for the first one found)")
    parser.add_argument("--calibration", metavar="FILE",
                        help="with --source camera:SRC: the sensing camera's calibration (stargazer calibrate extrinsics)")
    parser.add_argument("--udp-host", default="127.0.0.1", help="address the UDP inputs bind to (default 127.0.0.1)")
    parser.add_argument("--sensor", action="append", default=[], metavar="KEY=VALUE", type=_sensor_setting,
                        help="simulated sensor setting for a scenario, e.g. latency_s=0.1, jitter_m=0.01, "
                             "frame_drop=0.05, occlusion=false (see SensorModel in stargazer/sim/sensor.py)")
    parser.add_argument("--udp-port", action="append", default=[], metavar="STREAM=PORT", type=_udp_port,
                        help="port of a UDP stream (json, kinect, mediapipe, speech; 0 = any free, off = disabled); "
                             "default: the prototype's ports")
    add_session_arguments(parser)


def config_from_args(args, **overrides):
    from .config import SessionConfig
    from .watchdog import WatchdogConfig

    # a live monitor is watched in real time unless --fast is asked for
    realtime = bool(args.realtime) or (args.monitor is not None and not args.fast)
    cfg = SessionConfig(
        tree=str(resolve_tree(args.tree)), out=Path(args.out), backend=args.backend, realtime=realtime,
        video=bool(args.video), overlay=bool(args.overlay), fps=float(args.fps), size=tuple(args.size),
        seed=int(args.seed), planner=args.planner, duration=args.duration,
        watchdog=WatchdogConfig(cues=args.watchdog, director=args.watchdog, planner=args.watchdog),
        timeline=bool(args.timeline), progress=not args.quiet, monitor_port=args.monitor,
        detectors=getattr(args, "detectors", None), **franka_settings(args),
    )
    from .outputs.foxglove import FoxgloveOptions

    cfg.foxglove = FoxgloveOptions(enabled=bool(getattr(args, "foxglove", True)),
                                   image_fps=max(0.0, float(getattr(args, "log_images", 5.0))))
    cfg.sensing_camera = getattr(args, "sensing_camera", None)
    if cfg.sensing_camera is not None:  # a located error now, not in the middle of the take
        from ..sensing.calibration import load_camera_model

        load_camera_model(cfg.sensing_camera)
    if cfg.detectors is not None:  # check it now: a bad file is a located error before anything starts
        from ..cues.params import DetectorParams

        DetectorParams.load(cfg.detectors)
    camera = getattr(args, "camera", None)
    if camera is not None:
        cfg.camera = camera
        if not Path(camera).is_file() and not args.fast:
            cfg.realtime = True  # a live camera delivers frames on the wall clock
    if cfg.backend == "franka":
        if not cfg.robot_host:
            from ..errors import UserError

            raise UserError("--backend franka needs --robot-host HOST")
        cfg.realtime = True  # a real arm runs on its own clock
    for k, v in overrides.items():
        setattr(cfg, k, v)
    return cfg


def start_monitor(cfg):
    if cfg.monitor_port is None:
        return None
    from .monitor.server import MonitorServer

    mon = MonitorServer(port=cfg.monitor_port)
    mon.start()
    print(f"camera monitor: {mon.url}", file=sys.stderr)
    return mon


def execute(cfg, source, quiet: bool = False) -> int:
    """Build and run the session, print where the outputs went; exit code."""
    from .build import build_session

    monitor = start_monitor(cfg)
    try:
        session = build_session(cfg, source=source, monitor=monitor)
        result = session.run()
    finally:
        if monitor is not None:
            monitor.stop()
    report(result, quiet=quiet)
    return 0 if result.completed else 130


def report(result, quiet: bool = False, stream=None) -> None:
    stream = stream or sys.stdout
    m = result.metrics
    print(f"session written to {result.out}/", file=stream)
    for name, path in result.outputs.items():
        if Path(path).exists():
            print(f"  {name:14s} {path}", file=stream)
    if quiet:
        return
    lim = sum(m["limits"].values())
    agree = "n/a" if m.get("agreement") is None else f"{m['agreement']:.3f}"
    rtf = m.get("realtime_factor")
    print(f"  {m['duration_s']:.1f} s of session in {m['wall_s']:.1f} s ({rtf:.1f}x real time), "
          f"agreement {agree}, {len(m['transitions'])} shot changes, {lim} limit violations, "
          f"{m['recoveries']} recoveries, planner p99 {m['planner']['solve_ms_p99'] or 0:.1f} ms, "
          f"peak RSS {m['peak_rss_mb']:.0f} MB", file=stream)


def run(args) -> int:
    from .inputs import open_source

    cfg = config_from_args(args)
    if args.source in (None, "scenario") and not args.scenario:
        from ..errors import UserError

        raise UserError("stargazer run: give --scenario NAME|FILE (bundled: see stargazer/sim/scenarios), "
                        "or --source udp|log:PATH")
    if args.source == "udp" or args.source.startswith("camera:"):
        cfg.realtime = True
    if (args.depth or args.calibration) and not args.source.startswith("camera:"):
        from ..errors import UserError

        raise UserError("--depth and --calibration go with --source camera:SRC")
    if args.source == "udp":
        ports = {f"{name}_port": port for name, port in args.udp_port}
        from ..cues.params import DetectorParams

        gate = DetectorParams.load(args.detectors).plausibility  # the --detectors file's plausibility section
        source = open_source("udp", None, duration=args.duration, host=args.udp_host, plausibility=gate, **ports)
        listening = ", ".join(f"{k} {args.udp_host}:{p}" for k, p in source.udp.ports.items())
        print(f"listening for sensors over UDP: {listening}", file=sys.stderr, flush=True)
    else:
        sensor = None
        if args.sensor:
            if args.source not in (None, "scenario"):
                from ..errors import UserError

                raise UserError("--sensor sets the simulated sensors of a scenario; it does not apply to "
                                f"--source {args.source}")
            from ..sim.sensor import SensorModel

            sensor = SensorModel().replaced(**dict(args.sensor))
        source = open_source(args.source, args.scenario, seed=cfg.seed, sensor=sensor, duration=args.duration,
                             calibration=args.calibration, depth=args.depth)
    cfg.scenario_name = args.scenario if args.source in (None, "scenario") else getattr(source, "scenario", None)
    return execute(cfg, source)
