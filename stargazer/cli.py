"""The ``stargazer`` command line.

Each command lives with its stage, in a module that defines ``add_arguments(parser)`` and
``run(args) -> int``.  Those modules must import heavy libraries (torch, pybullet, casadi)
inside ``run`` so ``stargazer --help`` stays fast.  A :class:`~stargazer.errors.UserError`
anywhere prints its ``file:line:col: message`` and exits with code 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import UserError

#: command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("stargazer.session.cli_demo", "run the bundled demo session and write its outputs"),
    "run": ("stargazer.session.cli_run", "run a session: tree + scenario/cue source + backend"),
    "replay": ("stargazer.session.cli_replay", "re-run the director and planner over a recorded session"),
    "cut": ("stargazer.session.outputs.cli_cut", "cut camera transitions out of a session's video"),
    "tree": ("stargazer.director.cli", "check, show, tick and export behaviour trees"),
    "train": ("stargazer.cues.cli_train", "train the cue models (pointing, speech)"),
    "eval": ("stargazer.cues.cli_eval", "evaluate the cue models on a labelled file"),
    "listen": ("stargazer.cues.cli_listen", "hear the instructor offline (microphone or WAV), send utterances to a live session"),
    "calibrate": ("stargazer.sensing.cli_calibrate", "calibrate cameras: intrinsics, the robot camera's mount (hand-eye), the sensing camera's pose"),
    "node": ("stargazer.session.nodes.cli", "run one stage as a Zenoh node (multi-machine)"),
    "security": ("stargazer.session.nodes.security_cli", "certificates for secured nodes (stargazer node --secure DIR)"),
    "bench": ("stargazer.bench", "benchmarks: ours beside the baseline, in one run"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; with ``only``, just that command's module is imported (the others
    are listed by name and help), so ``stargazer tree check`` does not pay for pinocchio and scipy."""
    parser = argparse.ArgumentParser(prog="stargazer", description="Stargazer: a camera robot that follows an instructor's cues.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only is not None and name != only:
            continue
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as err:
            if err.name != module:
                raise
            p.set_defaults(_run=None, _missing=module)
            continue
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    first = (sys.argv[1:] if argv is None else argv)[:1]
    parser = build_parser(only=first[0] if first and first[0] in COMMANDS else "")
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    if args._run is None:
        print(f"stargazer {args.command}: not available in this build ({args._missing} is missing)", file=sys.stderr)
        return 2
    try:
        return int(args._run(args) or 0)
    except UserError as err:
        print(str(err), file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and closed
        return 0
    except OSError as err:  # a path the user gave: missing, not a directory, no permission
        where = f"{err.filename}: " if err.filename else ""
        print(f"stargazer {args.command}: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        from .robot.backend import BackendError

        if not isinstance(err, BackendError):
            raise
        print(f"stargazer {args.command}: robot: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
