"""``stargazer node sensors|director|robot|monitor``: one stage as a Zenoh node.

::

    stargazer security init certs              # once: a CA and one certificate per role
    # robot machine (listens; the others connect to it)
    stargazer node robot --backend pybullet --secure certs --listen tls/0.0.0.0:7447
    # workstation
    stargazer node director --tree trees/stargazer.yaml --secure certs --connect tls/robot-pc:7447 --out director-out
    stargazer node sensors --scenario lego --secure certs --connect tls/robot-pc:7447
    stargazer node monitor --port 8080 --secure certs --connect tls/robot-pc:7447

A plain ``tcp/`` endpoint off loopback is refused unless ``--insecure`` (then it warns).
Key expressions, payloads and a two-machine example: ``stargazer/session/nodes/NODES.md``.
Every node ends cleanly on Ctrl-C or SIGTERM; the robot brakes to rest first.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def _endpoint(text: str) -> str:
    proto, sep, rest = text.partition("/")
    if not sep or proto not in ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream") or not rest:
        raise argparse.ArgumentTypeError(f"expected a Zenoh endpoint like tcp/127.0.0.1:7447, got '{text}'")
    return text


from ...planner.registry import PLANNERS  # noqa: E402
from ...robot.registry import BACKENDS  # noqa: E402
from ..cli_run import _positive, _size, add_franka_arguments, franka_settings  # noqa: E402  (shared parsers)


def _common(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Zenoh")
    g.add_argument("--prefix", default="stargazer/default", help="key-expression prefix shared by the nodes of one take")
    g.add_argument("--listen", action="append", type=_endpoint, default=[], metavar="ENDPOINT",
                   help="listen on a Zenoh endpoint, e.g. tls/0.0.0.0:7447 with --secure (repeatable)")
    g.add_argument("--connect", action="append", type=_endpoint, default=[], metavar="ENDPOINT",
                   help="connect to a peer, e.g. tls/192.168.1.20:7447 (repeatable; retried until it is up)")
    g.add_argument("--scouting", action="store_true", help="also find peers by multicast scouting (trusted LAN only)")
    g.add_argument("--secure", metavar="DIR",
                   help="Zenoh TLS with mutual authentication and the take's access rules, with this node's "
                        "certificate from DIR (make it with: stargazer security init DIR); endpoints are tls/HOST:PORT")
    g.add_argument("--insecure", action="store_true",
                   help="allow plain Zenoh on a non-loopback endpoint (anyone who reaches it can move the robot)")
    p.add_argument("--out", metavar="DIR", help="write this node's own log / summary here")
    p.add_argument("--duration", type=_positive, help="stop after this many seconds")
    p.add_argument("--quiet", action="store_true", help="less output on stderr")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="role", metavar="ROLE", required=True)

    s = sub.add_parser("sensors", help="publish instructor frames (scenario or UDP sensors) on 'instructor'")
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", help="bundled scenario name (smoke, lego, ...) or a scenario YAML")
    src.add_argument("--udp", action="store_true", help="forward the prototype's UDP sensor streams (live)")
    src.add_argument("--camera", metavar="SRC", help="a camera seen through MediaPipe: device index, stream URL or "
                     "video file (live)")
    s.add_argument("--depth", choices=["realsense"], help="with --camera: an RGB-D camera (SRC: serial, or 0)")
    s.add_argument("--calibration", metavar="FILE", help="with --camera: the sensing camera's calibration file")
    s.add_argument("--sensing-fps", type=float, default=5.0, metavar="FPS",
                   help="with --camera: send the camera's picture, what it sensed drawn on, to the monitor node this "
                   "often (default 5; 0: never)")
    s.add_argument("--udp-host", default="127.0.0.1", help="address the UDP inputs bind to")
    s.add_argument("--seed", type=int, default=0, help="seed of the simulated sensors")
    pace = s.add_mutually_exclusive_group()
    pace.add_argument("--fast", action="store_true", help="publish scenario time as fast as the director takes it")
    pace.add_argument("--speed", type=_positive, default=1.0, help="scenario seconds per wall second (default 1)")
    s.add_argument("--no-wait", action="store_true", help="do not wait for a ready director before publishing")
    _common(s)

    d = sub.add_parser("director", help="cues + director + planner: 'instructor' -> 'cues', 'tick', 'shot', 'plan'")
    d.add_argument("--tree", default="trees/stargazer.yaml", help="behaviour tree YAML")
    d.add_argument("--planner", default="mpc", choices=sorted(PLANNERS))
    d.add_argument("--live", action="store_true",
                   help="follow the wall clock and take frames as they come (default: lockstep on the sensors' clock)")
    d.add_argument("--watchdog", type=_positive, default=0.5, metavar="S", help="session watchdog timeout (default 0.5 s)")
    d.add_argument("--wait", type=_positive, default=5.0, metavar="S",
                   help="lockstep: how long a tick waits for the sensors' clock before going on without frames")
    _common(d)

    r = sub.add_parser("robot", help="1 kHz smoother + safety gate + backend toward the latest 'plan'")
    r.add_argument("--backend", default="pybullet", choices=sorted(BACKENDS))
    add_franka_arguments(r)
    r.add_argument("--plan-timeout", type=_positive, default=0.5, metavar="S",
                   help="brake to a stop when no plan arrives for this long (default 0.5 s)")
    r.add_argument("--resume-after", type=_positive, default=0.2, metavar="S",
                   help="plans must be back this long before the arm resumes (default 0.2 s)")
    _common(r)

    m = sub.add_parser("monitor", help="serve the web camera monitor from the bus; publish its controls")
    m.add_argument("--port", type=int, default=0, help="HTTP port on 127.0.0.1 (default: a free one)")
    m.add_argument("--host", default="127.0.0.1", help="HTTP address (default 127.0.0.1)")
    m.add_argument("--preview", action=argparse.BooleanOptionalAction, default=True,
                   help="draw the camera preview here: a simulated workcell posed from robot/state and the "
                        "sensed instructor (default on)")
    m.add_argument("--camera", metavar="SRC",
                   help="preview a real camera instead: a device index (0), a stream URL or a video file")
    m.add_argument("--preview-fps", type=_positive, default=5.0, metavar="FPS",
                   help="preview frames per second at most (default 5)")
    m.add_argument("--size", type=_size, default=(640, 360), help="preview size WxH (default 640x360)")
    m.add_argument("--token", default=os.environ.get("STARGAZER_MONITOR_TOKEN"), metavar="SECRET",
                   help="the secret the page's requests must show (default: $STARGAZER_MONITOR_TOKEN; made and "
                        "printed at start when --host is not loopback)")
    m.add_argument("--https", action="store_true",
                   help="serve HTTPS: with --tls-cert/--tls-key, else --secure DIR's monitor certificate, else a "
                        "self-signed one made at start")
    m.add_argument("--tls-cert", metavar="PEM", help="HTTPS certificate (with --tls-key)")
    m.add_argument("--tls-key", metavar="PEM", help="HTTPS private key")
    _common(m)


def check_security(args):
    """``(credentials or None, warnings)``: ``--secure DIR`` checked; plain only on loopback unless ``--insecure``."""
    from ...errors import UserError
    from . import security

    if args.secure and args.insecure:
        raise UserError("--secure and --insecure: give one of them")
    cred = security.load(args.secure, args.role) if args.secure else None
    warnings = security.check_endpoints(list(args.listen) + list(args.connect), secure=cred is not None,
                                        insecure=bool(args.insecure), scouting=bool(args.scouting))
    return cred, warnings


def open_bus(args, checked=None):
    """The node's Zenoh session (``checked`` = :func:`check_security`'s result, else it is checked here)."""
    import time

    from ...errors import UserError
    from .transport import ZenohBus

    cred, warnings = checked or check_security(args)
    if cred is not None:
        import zenoh

        # Zenoh's own warnings (a peer refused for showing no or a wrong certificate) go to the node's output
        zenoh.init_log_from_env_or("warn,zenoh_link_tls::utils=error")
    for w in warnings:
        print(f"{args.role}: {w}", file=sys.stderr, flush=True)
    if warnings and args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "security.log", "a") as f:
            for w in warnings:
                f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {args.role}: {w}\n")
    try:
        bus = ZenohBus(prefix=args.prefix, listen=args.listen or None, connect=args.connect or None,
                       scouting=bool(args.scouting), secure=cred)
    except Exception as err:  # zenoh raises its own error type for a bad endpoint / busy port
        raise UserError(f"cannot open the Zenoh session: {err}") from None
    bus.warnings = warnings
    return bus


def _monitor_tls(args) -> tuple[str, str] | None:
    """The monitor's HTTPS (certificate, key), or None for plain HTTP."""
    import tempfile

    from ...errors import UserError
    from . import security

    if args.token is not None and len(args.token) < 16:
        raise UserError("--token: use at least 16 characters (or leave it out to have one made)")
    if bool(args.tls_cert) != bool(args.tls_key):
        raise UserError("--tls-cert and --tls-key go together")
    if args.tls_cert:
        return args.tls_cert, args.tls_key
    if not args.https:
        return None
    if args.secure:
        cred = security.load(args.secure, "monitor")
        return str(cred.cert), str(cred.key)
    d = tempfile.mkdtemp(prefix="stargazer-monitor-tls-")
    cert, key = security.self_signed(d, hosts=(args.host,) if args.host not in ("0.0.0.0", "::") else ())
    if not args.quiet:
        print(f"monitor: HTTPS with a self-signed certificate ({cert}): the browser asks you to accept it",
              file=sys.stderr)
    return str(cert), str(key)


def run(args) -> int:
    from .. import nodes
    from ..build import resolve_tree

    role = args.role
    checked = check_security(args)  # an exposed endpoint or bad certificate fails before anything starts
    tls = _monitor_tls(args) if role == "monitor" else None
    if role == "director":
        tree = resolve_tree(args.tree)  # a bad tree fails before any network is opened
    if role == "robot":
        from ...robot.kinematics import default_kinematics
        from ...robot.registry import make_backend
        from ..build import backend_settings
        from ..config import SessionConfig

        cfg = SessionConfig(backend=args.backend, video=False, **franka_settings(args))
        backend = make_backend(args.backend, **backend_settings(cfg))
    if role == "sensors":
        from ..inputs import ScenarioSource, UdpSource, open_camera

        if args.udp:
            source = UdpSource(duration=args.duration, host=args.udp_host)
        elif args.camera is not None:
            source = open_camera(args.camera, calibration=args.calibration, depth=args.depth, duration=args.duration)
        else:
            source = ScenarioSource(args.scenario, seed=args.seed)
    bus = open_bus(args, checked)
    try:
        if role == "sensors":
            node = nodes.SensorsNode(bus, source, pace=0.0 if args.fast else float(args.speed),
                                     wait_director=not args.no_wait, duration=args.duration, quiet=args.quiet,
                                     preview_fps=args.sensing_fps)
            stats = node.run()
            print(f"sensors: published {stats.get('frames', 0)} frames in {stats.get('ticks', 0)} ticks", file=sys.stderr)
            return 0
        if role == "director":
            from ..watchdog import WatchdogConfig

            node = nodes.DirectorNode(bus, tree, out=args.out, lockstep=not args.live, duration=args.duration,
                                      planner=args.planner, wait_s=args.wait, quiet=args.quiet,
                                      watchdog=WatchdogConfig(cues=args.watchdog, director=args.watchdog,
                                                              planner=args.watchdog))
            result = node.run()
            if result is None:
                return 130
            shots = result.records.get("/director/shot", [])
            print(f"director: {result.metrics.get('duration_s', 0):.2f} s, {len(shots)} shot decisions, "
                  f"{node.planner_seq()} plans published, frames {dict(node.source.stats)}, sensors->director "
                  f"latency {node.source.latency_ms()} ms", file=sys.stderr)
            if args.out:
                print(f"director: log in {Path(args.out) / 'session.mcap'}", file=sys.stderr)
            return 0 if result.completed or args.live else 130  # a live take ends with Ctrl-C / SIGTERM
        if role == "robot":
            node = nodes.RobotNode(bus, backend, config=nodes.RobotConfig(plan_timeout=args.plan_timeout,
                                                                          resume_after=args.resume_after),
                                   out=args.out, quiet=args.quiet)
            summary = node.run(duration=args.duration)
            lat = summary["latency_ms"]
            print(f"robot: {summary['duration_s']:.2f} s, {summary['plans']} plans, {summary['limit_violations']} limit "
                  f"violations, {summary['stops']} stops / {summary['resumes']} resumes, plan latency p50 "
                  f"{lat['plan_p50']} ms, sensors->command p50 {lat['sensors_to_command_p50']} ms", file=sys.stderr)
            if not args.out and not args.quiet:
                print(json.dumps({k: v for k, v in summary.items() if k != "events"}), file=sys.stderr)
            return 0 if summary["limit_violations"] == 0 else 1
        if role == "monitor":
            node = nodes.MonitorNode(bus, port=args.port, host=args.host, quiet=args.quiet, preview=args.preview,
                                     camera=args.camera, preview_fps=args.preview_fps, size=args.size,
                                     token=args.token, tls=tls)
            node.run(duration=args.duration)
            return 0
    finally:
        bus.close()
    return 2
