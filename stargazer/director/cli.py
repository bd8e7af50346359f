"""``stargazer tree check|show|tick|export``: work with director trees without a robot.

::

    stargazer tree check trees/*.yaml                 # every problem as file:line:col: message
    stargazer tree show trees/stargazer.yaml --format svg -o tree.svg
    stargazer tree tick trees/stargazer.yaml --cues tests/data/cues/tour.yaml [--step]
    stargazer tree export trees/stargazer.yaml --xml -o stargazer.xml   # BehaviorTree.CPP v4 / Groot2
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import Problems, UserError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="tree_command", metavar="SUBCOMMAND", required=True)

    def shots_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument("--shots", action="append", metavar="DIR",
                       help="shot folder or file (repeatable; default: the repository's shots/)")

    p = sub.add_parser("check", help="check tree files; every problem as file:line:col: message")
    p.add_argument("files", nargs="+", metavar="FILE")
    shots_arg(p)

    p = sub.add_parser("show", help="draw a tree (unicode, dot or svg)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--format", choices=("unicode", "dot", "svg"), default="unicode")
    p.add_argument("-o", "--output", metavar="PATH", help="write to a file instead of stdout")
    shots_arg(p)

    p = sub.add_parser("tick", help="tick a tree against a scripted cue timeline, showing live statuses")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--cues", required=True, metavar="SCRIPT", help="cue script (YAML; see stargazer/director/LANGUAGE.md)")
    p.add_argument("--step", action="store_true", help="wait for Enter before each tick")
    p.add_argument("--tree", choices=("changes", "always", "never"), default="changes",
                   help="when to print the tree with statuses (default: when the shot, a modifier or the blackboard changes)")
    p.add_argument("--json", metavar="PATH", help="also write every tick's output and snapshot as JSON lines")
    p.add_argument("--no-color", action="store_true")
    shots_arg(p)

    p = sub.add_parser("export", help="export a tree as BehaviorTree.CPP v4 XML (Groot2)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--xml", action="store_true", required=True, help="XML output (the only format)")
    p.add_argument("-o", "--output", metavar="PATH")
    shots_arg(p)


def _library(args: argparse.Namespace, problems: Problems | None = None):
    from ..shots.library import ShotLibrary

    dirs = args.shots or []
    lib = ShotLibrary.load(*dirs, strict=problems is None)
    if problems is not None:
        lib.validate(problems)
    return lib


def _emit(text: str, output: str | None) -> None:
    if output:
        Path(output).write_text(text, encoding="utf-8")
        print(f"wrote {output}", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")


def cmd_check(args: argparse.Namespace) -> int:
    from .director import check_tree

    problems = Problems()
    lib = _library(args, problems)
    ok_lines = []
    for f in args.files:
        before = len(problems.items)
        doc = check_tree(f, lib, problems)
        if len(problems.items) == before:
            n = sum(1 for _ in doc.main.walk()) if doc.main is not None else 0
            what = f"{n} nodes in main" if doc.main is not None else "no main (a subtree library)"
            ok_lines.append(f"{f}: ok ({what}, {len(doc.subtrees)} subtrees, {len(doc.files) - 1} imports)")
    if problems:
        for line in problems.lines():
            print(line, file=sys.stderr)
        print(f"{len(problems.items)} problem{'s' if len(problems.items) != 1 else ''}", file=sys.stderr)
        return 2
    for line in ok_lines:
        print(line)
    return 0


def _director(args: argparse.Namespace):
    from .director import Director

    return Director.load(args.file, _library(args))


def cmd_show(args: argparse.Namespace) -> int:
    from .display import dot_tree, svg_tree, unicode_tree

    d = _director(args)
    s = d.tree_structure()
    if args.format == "unicode":
        text = unicode_tree(s)
    elif args.format == "dot":
        text = dot_tree(s, title=Path(args.file).name)
    else:
        text = svg_tree(s, title=Path(args.file).name)
    d.close()
    _emit(text, args.output)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from .bt_xml import to_string
    from .director import check_tree

    problems = Problems()
    lib = _library(args)
    doc = check_tree(args.file, lib, problems)
    problems.raise_if_any()
    _emit(to_string(doc), args.output)
    return 0


def cmd_tick(args: argparse.Namespace) -> int:
    from .cuescript import CueScript
    from .display import unicode_tree

    d = _director(args)
    script = CueScript.load(args.cues)
    color = sys.stdout.isatty() and not args.no_color
    structure = d.tree_structure()
    log = open(args.json, "w", encoding="utf-8") if args.json else None
    last_shot = None
    try:
        for t in script.times():
            if args.step:
                sys.stderr.write(f"-- t={t:.2f}s: Enter for the next tick (Ctrl-D to stop) --\n")
                sys.stderr.flush()
                if not sys.stdin.readline():
                    break
            out = d.tick(script.cues_at(t), script.feedback_at(t))
            snap = out.snapshot
            bb = {k: v for k, v in snap.blackboard_changes.items()}
            mods = f"{out.modifiers.framing}/{out.modifiers.angle}"
            extra = f"  cue: {out.cue}" if out.cue else ""
            if out.treatment:
                extra += f"  [{out.treatment}]"
            if bb:
                extra += "  bb: " + ", ".join(f"{k}={v}" for k, v in bb.items())
            mark = "*" if out.shot != last_shot else " "
            print(f"t={t:6.2f}s {mark} {out.shot:<12} {mods:<16}{extra}")
            last_shot = out.shot
            show = args.tree == "always" or args.step or (args.tree == "changes" and (out.changed or bb))
            if show and args.tree != "never":
                print(unicode_tree(structure, snap.statuses, color=color))
                print()
            if log:
                log.write(json.dumps({"t": t, "shot": out.shot, "kind": out.kind, "modifiers": out.modifiers.to_dict(),
                                      "cue": out.cue, "treatment": out.treatment, "snapshot": snap.to_dict()}, default=str) + "\n")
    finally:
        if log:
            log.close()
        d.close()
    return 0


def run(args: argparse.Namespace) -> int:
    cmd = {"check": cmd_check, "show": cmd_show, "tick": cmd_tick, "export": cmd_export}[args.tree_command]
    return cmd(args)
