"""Draw a director's tree: unicode for terminals, dot/svg (graphviz) for documents.

Both take :meth:`Director.tree_structure` and, optionally, a tick's statuses::

    print(unicode_tree(director.tree_structure(), out.snapshot.statuses, color=True))
    Path("tree.svg").write_text(svg_tree(director.tree_structure()))   # needs graphviz 'dot'
"""

from __future__ import annotations

import shutil
import subprocess

from ..errors import UserError

SYMBOLS = {"SUCCESS": "✔", "FAILURE": "✕", "RUNNING": "●", "INVALID": "-", None: " "}
COLORS = {"SUCCESS": "\033[32m", "FAILURE": "\033[31m", "RUNNING": "\033[36m", "INVALID": "\033[2m", None: "\033[2m"}
RESET = "\033[0m"
TYPE_MARK = {"sequence": "→", "selector": "?", "parallel": "⇉", "subtree": "⧉"}
_DECORATORS = {"timeout", "retry", "repeat", "oneshot", "eternal_guard", "inverter", "success_is_failure",
               "success_is_running", "failure_is_success", "failure_is_running", "running_is_success",
               "running_is_failure", "pass_through"}
_CONDITIONS = {"cue", "planner", "check"}


def _status(node: dict, statuses: dict | None) -> str | None:
    if statuses is None:
        return None
    return statuses.get(node.get("status_of", node["path"]))


def unicode_tree(structure: dict, statuses: dict | None = None, color: bool = False) -> str:
    """The tree as indented unicode lines; with ``statuses`` each ticked node shows its status."""
    lines: list[str] = []

    def rec(node: dict, prefix: str, last: bool, top: bool) -> None:
        st = _status(node, statuses)
        mark = TYPE_MARK.get(node["type"], "")
        label = f"{mark} {node['label']}" if mark else node["label"]
        name = node["name"]
        if name not in node["label"] and node["type"] not in ("subtree",):
            label += f"  [{name}]"
        sym = SYMBOLS.get(st, " ") if statuses is not None else ""
        branch = "" if top else ("└─ " if last else "├─ ")
        text = f"{sym} {label}" if statuses is not None else label
        if color and statuses is not None:
            text = f"{COLORS.get(st, '')}{text}{RESET}"
        lines.append(prefix + branch + text)
        kids = node["children"]
        ext = "" if top else ("   " if last else "│  ")
        for i, c in enumerate(kids):
            rec(c, prefix + ext, i == len(kids) - 1, False)

    rec(structure, "", True, True)
    return "\n".join(lines)


def _dot_escape(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def dot_tree(structure: dict, statuses: dict | None = None, title: str | None = None) -> str:
    """Graphviz dot source: composites as boxes, conditions as ellipses, decorators as hexagons."""
    fill = {"SUCCESS": "#c8e6c9", "FAILURE": "#ffcdd2", "RUNNING": "#bbdefb", "INVALID": "#eeeeee"}
    out = ["digraph tree {", '  graph [rankdir=TB, fontname="Helvetica"' + (f', label="{_dot_escape(title)}", labelloc=t' if title else "") + "];",
           '  node [fontname="Helvetica", fontsize=11, style=filled, fillcolor=white];', "  edge [arrowsize=0.6];"]
    ids: dict[str, str] = {}

    def nid(node: dict) -> str:
        return ids.setdefault(node["path"], f"n{len(ids)}")

    def rec(node: dict) -> None:
        t = node["type"]
        mark = TYPE_MARK.get(t, "")
        label = f"{mark} {node['label']}" if mark else node["label"]
        if t in ("sequence", "selector", "parallel"):
            shape = "box"
        elif t == "subtree":
            shape = "component"
        elif t in _DECORATORS:
            shape = "hexagon"
        elif t in _CONDITIONS:
            shape = "ellipse"
        else:
            shape = "box, style=\"rounded,filled\""
        st = _status(node, statuses)
        color = fill.get(st, "white") if statuses is not None else "white"
        out.append(f'  {nid(node)} [label="{_dot_escape(label)}", shape={shape}, fillcolor="{color}"];')
        for c in node["children"]:
            rec(c)
            out.append(f"  {nid(node)} -> {nid(c)};")

    rec(structure)
    out.append("}")
    return "\n".join(out) + "\n"


def svg_tree(structure: dict, statuses: dict | None = None, title: str | None = None) -> str:
    """SVG rendered by graphviz's ``dot`` (Debian package ``graphviz``)."""
    dot = shutil.which("dot")
    if dot is None:
        raise UserError("svg output needs graphviz's 'dot' program (Debian package 'graphviz'); use --format dot or unicode")
    proc = subprocess.run([dot, "-Tsvg"], input=dot_tree(structure, statuses, title), capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        raise UserError(f"dot failed: {proc.stderr.strip()}")
    return proc.stdout
