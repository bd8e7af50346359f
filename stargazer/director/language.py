"""The tree language: YAML files in ``trees/`` parsed into a checked tree description.

See ``stargazer/director/LANGUAGE.md`` for the user's reference.  This module turns a tree
file (and the files it imports) into a :class:`TreeDoc` and reports *every* problem it
finds, each with its ``file:line:col``::

    problems = Problems()
    doc = load_tree("trees/stargazer.yaml", problems, shot_names={"action", "object"})
    problems.raise_if_any()           # UserError listing all problems, one per line
    doc.main                          # the main tree as Node(type, params, children, ...)

Nothing here knows py_trees; :mod:`stargazer.director.xml` lowers a TreeDoc to
BehaviorTree.CPP v4 XML, which :mod:`stargazer.director.build` instantiates with py_trees'
own XML parser.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from ..cues.cueset import FLAGS
from ..errors import Location, Problems, UserError, did_you_mean
from ..yamlsrc import LocDict, LocList, load_yaml

# ---------------------------------------------------------------------------------------
# values


@dataclass(frozen=True)
class Ref:
    """A ``{key}`` reference: a subtree parameter or a blackboard variable."""

    key: str

    def __str__(self) -> str:
        return "{" + self.key + "}"


_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")
_REF = re.compile(r"^\{([A-Za-z_][A-Za-z0-9_]*)\}$")
_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(ms|s)?\s*$")


def parse_duration(value: Any) -> float:
    """``1.5``, ``"1.5s"``, ``"1.5 s"``, ``"500ms"`` -> seconds; ValueError with a message otherwise."""
    if isinstance(value, bool):
        raise ValueError(f"expected a duration like 1.0s or 500ms, got {value!r}".replace("True", "true").replace("False", "false"))
    if isinstance(value, (int, float)):
        seconds = float(value)
    elif isinstance(value, str):
        text = value.strip()
        if text.startswith("-"):
            raise ValueError(f"duration must not be negative, got '{value}'")
        m = _DURATION.match(text)
        if not m:
            m2 = re.match(r"^\s*[0-9]*\.?[0-9]+\s*([A-Za-z]+)\s*$", text)
            if m2:
                raise ValueError(f"bad duration unit '{m2.group(1)}' in '{value}' (use s or ms, e.g. 1.5s or 500ms)")
            raise ValueError(f"bad duration '{value}' (use seconds like 1.5s or milliseconds like 500ms)")
        seconds = float(m.group(1)) * (0.001 if m.group(2) == "ms" else 1.0)
    else:
        raise ValueError(f"expected a duration like 1.0s or 500ms, got a {_kind(value)}")
    if seconds < 0:
        raise ValueError(f"duration must not be negative, got '{value}'")
    return seconds


def parse_condition(text: str) -> tuple[bool, str, float, float]:
    """Parse the compact cue condition ``"[not] CUE [for DURATION] [debounce DURATION]"``.

    Returns ``(negate, cue, hold, debounce)``; raises ValueError with a user message.
    The cue may be a ``{key}`` reference (returned as ``"{key}"``).
    """
    tokens = str(text).split()
    if not tokens:
        raise ValueError("empty cue condition")
    negate = False
    if tokens[0] == "not":
        negate = True
        tokens = tokens[1:]
    elif tokens[0].startswith("!"):
        negate = True
        tokens[0] = tokens[0][1:]
    if not tokens or not tokens[0]:
        raise ValueError(f"cue condition '{text}' names no cue")
    cue, rest = tokens[0], tokens[1:]
    hold = debounce = 0.0
    seen: set[str] = set()
    i = 0
    while i < len(rest):
        word = rest[i]
        if word not in ("for", "debounce"):
            raise ValueError(f"unexpected '{word}' in cue condition '{text}' (expected 'for' or 'debounce')")
        if word in seen:
            raise ValueError(f"'{word}' given twice in cue condition '{text}'")
        seen.add(word)
        if i + 1 >= len(rest):
            raise ValueError(f"'{word}' needs a duration in cue condition '{text}'")
        dur = rest[i + 1]
        i += 2
        if i < len(rest) and rest[i] in ("s", "ms"):
            dur += rest[i]
            i += 1
        seconds = parse_duration(dur)
        if word == "for":
            hold = seconds
        else:
            debounce = seconds
    return negate, cue, hold, debounce


def format_condition(negate: bool, cue: str, hold: float, debounce: float) -> str:
    """The compact string for a cue condition (inverse of :func:`parse_condition`)."""
    text = ("not " if negate else "") + cue
    if hold:
        text += f" for {hold:g}s"
    if debounce:
        text += f" debounce {debounce:g}s"
    return text


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "mapping"
    if isinstance(value, list):
        return "list"
    if value is None:
        return "empty value"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, (int, float)):
        return "number"
    return "string"


# ---------------------------------------------------------------------------------------
# the description a file turns into


@dataclass
class Node:
    """One node of a tree description (before py_trees)."""

    type: str
    loc: Location
    name: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    param_locs: dict[str, Location] = field(default_factory=dict)
    children: list["Node"] = field(default_factory=list)

    def walk(self) -> Iterator["Node"]:
        yield self
        for c in self.children:
            yield from c.walk()


@dataclass
class ParamDecl:
    name: str
    type: str
    loc: Location
    default: Any = None
    has_default: bool = False


@dataclass
class SubtreeDef:
    name: str
    loc: Location
    params: dict[str, ParamDecl] = field(default_factory=dict)
    root: Node | None = None
    description: str = ""


@dataclass
class TreeDoc:
    path: str
    main: Node | None
    subtrees: dict[str, SubtreeDef] = field(default_factory=dict)
    blackboard: dict[str, tuple[str, Any, Location]] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    description: str = ""


# ---------------------------------------------------------------------------------------
# the vocabulary

#: parameter value types
TYPES = ("bool", "int", "float", "str", "duration", "cue", "shot", "framing", "angle")
FRAMINGS = ("normal", "tight")
ANGLES = ("standard", "high")
PLANNER_STATES = ("infeasible", "fallback")
PARALLEL_POLICIES = ("success_on_all", "success_on_one", "success_on_selected")
ONESHOT_POLICIES = {"on_success": "ON_SUCCESSFUL_COMPLETION", "on_completion": "ON_COMPLETION"}
#: blackboard variables the director owns (readable by trees; shot is read-only)
RESERVED = {"shot": "str", "framing": "framing", "angle": "angle"}


@dataclass(frozen=True)
class NodeType:
    kind: str  # composite | decorator | leaf | subtree
    help: str
    #: what the type key's value is: "children" | "child" | a parameter name | None (bare)
    primary: str | None = None
    #: parameter -> (type, default); default REQUIRED means the parameter must be given
    params: dict = field(default_factory=dict)
    #: parameters that may be {key} references (leaf ports)
    refs: tuple[str, ...] = ()


REQUIRED = object()

_COND_PARAMS = {"for": ("duration", 0.0), "debounce": ("duration", 0.0), "not": ("bool", False)}

NODE_TYPES: dict[str, NodeType] = {
    # composites
    "sequence": NodeType("composite", "run children in order until one fails", "children", {"memory": ("bool", False)}),
    "selector": NodeType("composite", "run the first child that does not fail (priority order)", "children", {"memory": ("bool", False)}),
    "parallel": NodeType("composite", "tick all children every tick", "children",
                         {"policy": ("policy", "success_on_all"), "synchronise": ("bool", True), "selected": ("names", None)}),
    # decorators
    "timeout": NodeType("decorator", "fail the child once it has run for this long", "duration", {"do": ("node", REQUIRED)}, refs=("duration",)),
    "retry": NodeType("decorator", "re-run a failing child up to N times", "num_failures", {"do": ("node", REQUIRED)}, refs=("num_failures",)),
    "repeat": NodeType("decorator", "re-run a succeeding child N times (-1: forever)", "num_success", {"do": ("node", REQUIRED)}, refs=("num_success",)),
    "oneshot": NodeType("decorator", "run the child to completion once, then repeat its result", "child", {"policy": ("oneshot", "on_success")}),
    "eternal_guard": NodeType("decorator", "run the child only while a cue condition holds (checked every tick)", "condition",
                              {"do": ("node", REQUIRED)}, refs=("condition",)),
    "inverter": NodeType("decorator", "swap success and failure", "child"),
    "success_is_failure": NodeType("decorator", "report success as failure", "child"),
    "success_is_running": NodeType("decorator", "report success as running", "child"),
    "failure_is_success": NodeType("decorator", "report failure as success", "child"),
    "failure_is_running": NodeType("decorator", "report failure as running", "child"),
    "running_is_success": NodeType("decorator", "report running as success", "child"),
    "running_is_failure": NodeType("decorator", "report running as failure", "child"),
    "pass_through": NodeType("decorator", "report the child's status unchanged", "child"),
    # leaves
    "cue": NodeType("leaf", "succeed while a cue is on: 'raise_hand for 1.0s'", "cue", dict(_COND_PARAMS), refs=("cue", "for", "debounce", "not")),
    "planner": NodeType("leaf", "succeed while the planner reports infeasible | fallback", "status", dict(_COND_PARAMS), refs=("for", "debounce", "not")),
    "shot": NodeType("leaf", "run a shot from shots/*.yaml (running while its subject is tracked)", "shot",
                     {"preempt": ("bool", False), "dwell": ("duration", None)}, refs=("shot", "preempt", "dwell")),
    "framing": NodeType("leaf", "set the framing modifier: normal | tight", "framing", refs=("framing",)),
    "angle": NodeType("leaf", "set the angle modifier: standard | high", "angle", refs=("angle",)),
    "reset": NodeType("leaf", "framing back to normal, angle back to standard"),
    "set": NodeType("leaf", "write a blackboard variable: set: {locked: true}", "assignment", refs=("value",)),
    "check": NodeType("leaf", "succeed when a blackboard variable has a value: check: {locked: true}", "assignment", refs=("value",)),
    "wait": NodeType("leaf", "running for a duration, then success", "duration", refs=("duration",)),
    "hold": NodeType("leaf", "keep the camera on the last framed subject (running)"),
    "widen": NodeType("leaf", "hold, widened to the nearest safe framing (running)"),
    "safe_framing": NodeType("leaf", "replace this tick's request by the library's nearest safe framing"),
    "success": NodeType("leaf", "always succeed"),
    "failure": NodeType("leaf", "always fail"),
    "running": NodeType("leaf", "always running"),
    # subtrees
    "subtree": NodeType("subtree", "instantiate a subtree: subtree: NAME plus its parameters", "subtree"),
}

BARE_TYPES = tuple(k for k, v in NODE_TYPES.items() if v.primary is None)
TOP_LEVEL = ("main", "subtrees", "blackboard", "import", "description")


# ---------------------------------------------------------------------------------------
# the reader


class _Reader:
    def __init__(self, problems: Problems, shot_names: Iterable[str] | None, framings=FRAMINGS, angles=ANGLES):
        self.problems = problems
        self.shot_names = set(shot_names) if shot_names is not None else None
        self.framings = tuple(framings)
        self.angles = tuple(angles)
        self.doc: TreeDoc | None = None
        self.sub_files: dict[str, str] = {}

    def err(self, loc: Location, msg: str) -> None:
        self.problems.add(loc, msg)

    # ------------------------------------------------------------------ files
    def load(self, path: str) -> TreeDoc:
        doc = TreeDoc(path=str(path), main=None)
        self.doc = doc
        self._file(Path(path), is_main=True, seen=set(), at=None)
        return doc

    def _file(self, path: Path, is_main: bool, seen: set, at: Location | None) -> None:
        key = str(path.resolve())
        if key in seen:
            return
        seen.add(key)
        assert self.doc is not None
        if not path.exists() and at is not None:
            self.err(at, f"cannot import '{path.name}': file not found")
            return
        try:
            data = load_yaml(path)
        except UserError as e:
            self.err(e.location or Location(str(path)), e.message)
            return
        self.doc.files.append(str(path))
        file_loc = Location(str(path), 1, 1)
        if not isinstance(data, LocDict):
            self.err(getattr(data, "location", file_loc), f"a tree file is a mapping with 'main:' (and 'subtrees:', 'blackboard:', 'import:'), got a {_kind(data)}")
            return
        for k in data:
            if k not in TOP_LEVEL:
                self.err(data.loc_of(k), f"unknown top-level key '{k}'{did_you_mean(str(k), TOP_LEVEL) or ' (expected main, subtrees, blackboard, import, description)'}")
        if "import" in data:
            imports = data["import"]
            items = [(imports, data.value_loc("import"))] if isinstance(imports, str) else (
                [(v, imports.loc_at(i)) for i, v in enumerate(imports)] if isinstance(imports, LocList) else None)
            if items is None:
                self.err(data.value_loc("import"), "import: expected a file name or a list of file names")
                items = []
            for value, loc in items:
                if not isinstance(value, str):
                    self.err(loc, f"import: expected a file name, got a {_kind(value)}")
                    continue
                self._file(path.parent / value, is_main=False, seen=seen, at=loc)
        if is_main and isinstance(data.get("description"), str):
            self.doc.description = data["description"]
        if "subtrees" in data:
            self._subtrees(data["subtrees"], data.value_loc("subtrees"))
        if is_main:
            if "blackboard" in data:
                self._blackboard(data["blackboard"], data.value_loc("blackboard"))
            if "main" not in data:
                if "subtrees" not in data:
                    self.err(file_loc, "missing 'main:' (the tree to run) or 'subtrees:' (a library of subtrees)")
            else:
                self.doc.main = self.node(data["main"], data.value_loc("main"))

    def _blackboard(self, value: Any, loc: Location) -> None:
        assert self.doc is not None
        if not isinstance(value, LocDict):
            self.err(loc, f"blackboard: expected a mapping of variable: initial value, got a {_kind(value)}")
            return
        for k, v in value.items():
            kl = value.loc_of(k)
            if not isinstance(k, str) or not _NAME.match(k):
                self.err(kl, f"bad variable name '{k}' (letters, digits, _ and -)")
                continue
            if k in RESERVED:
                self.err(kl, f"'{k}' is reserved: the director writes it")
                continue
            if isinstance(v, bool):
                t = "bool"
            elif isinstance(v, int):
                t = "int"
            elif isinstance(v, float):
                t = "float"
            elif isinstance(v, str):
                t = "str"
            else:
                self.err(value.value_loc(k), f"blackboard variable '{k}' needs an initial value (true/false, a number or a string), got a {_kind(v)}")
                continue
            self.doc.blackboard[k] = (t, v, kl)

    def _subtrees(self, value: Any, loc: Location) -> None:
        assert self.doc is not None
        if not isinstance(value, LocDict):
            self.err(loc, f"subtrees: expected a mapping of name: definition, got a {_kind(value)}")
            return
        for name, body in value.items():
            nloc = value.loc_of(name)
            if not isinstance(name, str) or not _NAME.match(name):
                self.err(nloc, f"bad subtree name '{name}' (letters, digits, _ and -)")
                continue
            if name == "main":
                self.err(nloc, "'main' is reserved for the main tree")
                continue
            if name in self.doc.subtrees:
                first = self.doc.subtrees[name].loc
                self.err(nloc, f"subtree '{name}' is defined twice (first at {first})")
                continue
            sd = SubtreeDef(name=name, loc=nloc)
            self.doc.subtrees[name] = sd
            if not isinstance(body, LocDict):
                self.err(value.value_loc(name), f"subtree '{name}': expected a mapping with 'do:' (and 'params:'), got a {_kind(body)}")
                continue
            for k in body:
                if k not in ("params", "do", "description"):
                    self.err(body.loc_of(k), f"unknown key '{k}' in subtree '{name}'{did_you_mean(str(k), ('params', 'do', 'description')) or ' (expected params, do, description)'}")
            if isinstance(body.get("description"), str):
                sd.description = body["description"]
            if "params" in body:
                self._params(sd, body["params"], body.value_loc("params"))
            if "do" not in body:
                self.err(nloc, f"subtree '{name}' needs 'do:' (its tree)")
            else:
                sd.root = self.node(body["do"], body.value_loc("do"))

    def _params(self, sd: SubtreeDef, value: Any, loc: Location) -> None:
        if not isinstance(value, LocDict):
            self.err(loc, f"params: expected a mapping of name: type, got a {_kind(value)}")
            return
        for k, v in value.items():
            kl = value.loc_of(k)
            if not isinstance(k, str) or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", k):
                self.err(kl, f"bad parameter name '{k}' (letters, digits and _)")
                continue
            if k in ("name", "subtree"):
                self.err(kl, f"'{k}' cannot be a parameter name")
                continue
            decl = ParamDecl(k, "str", kl)
            if isinstance(v, str):
                decl.type = v
                tloc = value.value_loc(k)
            elif isinstance(v, LocDict):
                for kk in v:
                    if kk not in ("type", "default"):
                        self.err(v.loc_of(kk), f"unknown key '{kk}' in parameter '{k}' (expected type, default)")
                if "type" not in v:
                    self.err(kl, f"parameter '{k}' needs a type ({', '.join(TYPES)})")
                    continue
                decl.type = v["type"]
                tloc = v.value_loc("type")
            else:
                self.err(value.value_loc(k), f"parameter '{k}': expected a type name ({', '.join(TYPES)}) or {{type: ..., default: ...}}")
                continue
            if decl.type not in TYPES:
                self.err(tloc, f"unknown type '{decl.type}' for parameter '{k}'{did_you_mean(str(decl.type), TYPES) or ' (types: ' + ', '.join(TYPES) + ')'}")
                continue
            if isinstance(v, LocDict) and "default" in v:
                ok, val = self.value(v["default"], decl.type, v.value_loc("default"), f"default of '{k}'")
                if ok:
                    decl.default, decl.has_default = val, True
            sd.params[k] = decl

    # ------------------------------------------------------------------ values
    def ref(self, value: Any, loc: Location) -> Ref | None | bool:
        """Ref for '{key}', False for a malformed reference (reported), None for no reference."""
        if isinstance(value, str) and ("{" in value or "}" in value):
            m = _REF.match(value.strip())
            if m:
                return Ref(m.group(1))
            self.err(loc, f"malformed key reference '{value}' (write '{{key}}' as the whole value)")
            return False
        return None

    def value(self, value: Any, type_: str, loc: Location, what: str) -> tuple[bool, Any]:
        """Check a literal of ``type_``; returns (ok, converted value)."""
        if type_ == "bool":
            if isinstance(value, bool):
                return True, value
            self.err(loc, f"{what}: expected true or false, got {_show(value)}")
        elif type_ == "int":
            if isinstance(value, int) and not isinstance(value, bool):
                return True, value
            self.err(loc, f"{what}: expected a whole number, got {_show(value)}")
        elif type_ == "float":
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                return True, float(value)
            self.err(loc, f"{what}: expected a number, got {_show(value)}")
        elif type_ == "duration":
            try:
                return True, parse_duration(value)
            except ValueError as e:
                self.err(loc, f"{what}: {e}")
        elif type_ in ("str", "cue", "shot", "framing", "angle"):
            if not isinstance(value, str):
                self.err(loc, f"{what}: expected a name, got {_show(value)}")
                return False, None
            if type_ == "cue" and value not in FLAGS:
                self.err(loc, f"unknown cue '{value}'{did_you_mean(value, FLAGS)}")
                return False, None
            if type_ == "shot" and self.shot_names is not None and value not in self.shot_names:
                self.err(loc, f"unknown shot '{value}'{did_you_mean(value, self.shot_names) or ' (shots: ' + ', '.join(sorted(self.shot_names)) + ')'}")
                return False, None
            if type_ == "framing" and value not in self.framings:
                self.err(loc, f"unknown framing '{value}'{did_you_mean(value, self.framings) or ' (framings: ' + ', '.join(self.framings) + ')'}")
                return False, None
            if type_ == "angle" and value not in self.angles:
                self.err(loc, f"unknown angle '{value}'{did_you_mean(value, self.angles) or ' (angles: ' + ', '.join(self.angles) + ')'}")
                return False, None
            return True, value
        else:  # pragma: no cover - table error
            raise AssertionError(type_)
        return False, None

    def param(self, node: Node, pname: str, type_: str, value: Any, loc: Location, may_ref: bool) -> None:
        r = self.ref(value, loc)
        if r is False:
            return
        if r is not None:
            if not may_ref:
                self.err(loc, f"'{value}' cannot be used here: {node.type} {pname} must be a literal value")
                return
            node.params[pname] = r
            node.param_locs[pname] = loc
            return
        what = f"{node.type} {pname}" if pname != node.type else node.type
        ok, v = self.value(value, type_, loc, what)
        if ok:
            node.params[pname] = v
            node.param_locs[pname] = loc

    # ------------------------------------------------------------------ nodes
    def node(self, value: Any, loc: Location) -> Node | None:
        if isinstance(value, str):
            if value in BARE_TYPES:
                return Node(type=value, loc=loc)
            if value in NODE_TYPES:
                self.err(loc, f"'{value}' needs a value: write '{value}: ...'")
                return None
            self.err(loc, f"unknown node type '{value}'{did_you_mean(value, NODE_TYPES)}")
            return None
        if not isinstance(value, LocDict):
            self.err(loc, f"expected a node (a mapping like 'shot: action' or a name like 'reset'), got a {_kind(value)}")
            return None
        # a subtree call's parameters may share names with node types (hold, wait ...)
        types = ["subtree"] if "subtree" in value else [k for k in value if k in NODE_TYPES]
        if not types:
            others = [k for k in value if k != "name"]
            if not others:
                self.err(value.location, "node has only a name: add its type (e.g. 'sequence: [...]')")
                return None
            k = others[0]
            self.err(value.loc_of(k), f"unknown node type '{k}'{did_you_mean(str(k), NODE_TYPES)}")
            return None
        if len(types) > 1:
            self.err(value.loc_of(types[1]), f"a node has one type, found '{types[0]}' and '{types[1]}' (put them in a sequence)")
            return None
        t = types[0]
        spec = NODE_TYPES[t]
        node = Node(type=t, loc=value.loc_of(t))
        # name
        if "name" in value:
            n = value["name"]
            if not isinstance(n, str) or not _NAME.match(n):
                self.err(value.value_loc("name"), f"bad name {_show(n)} (letters, digits, _ and -; no dots or spaces)")
            else:
                node.name = n
        # other parameters
        if spec.kind == "subtree":
            for k in value:
                if k not in (t, "name"):
                    r = self.ref(value[k], value.value_loc(k))
                    if r is not False:
                        node.params[k] = value[k] if r is None else r
                        node.param_locs[k] = value.value_loc(k)
            sub = value[t]
            if not isinstance(sub, str) or not _NAME.match(sub):
                self.err(value.value_loc(t), f"subtree: expected a subtree name, got {_show(sub)}")
                return None
            node.params["subtree"] = sub
            node.param_locs["subtree"] = value.value_loc(t)
            return node
        allowed = set(spec.params) | {t, "name"}
        for k in value:
            if k not in allowed:
                takes = [p for p in spec.params]
                hint = did_you_mean(str(k), takes) or (f" (it takes: {', '.join(takes + ['name'])})" if takes else " (it takes only 'name')")
                self.err(value.loc_of(k), f"unknown parameter '{k}' for {t}{hint}")
        primary = value[t]
        ploc = value.value_loc(t)
        self._primary(node, spec, primary, ploc, value)
        for pname, (ptype, default) in spec.params.items():
            if pname == "do" or pname == "selected" or (t == "cue" and pname in _COND_PARAMS):
                continue
            if pname in value:
                self.param(node, pname, _ptype(ptype), value[pname], value.value_loc(pname), pname in spec.refs)
        if spec.kind == "decorator" and "do" in spec.params:
            if "do" not in value:
                self.err(node.loc, f"{t} needs 'do:' (the child to run)")
            else:
                child = self.node(value["do"], value.value_loc("do"))
                if child is not None:
                    node.children.append(child)
        self._post(node, value)
        return node

    def _primary(self, node: Node, spec: NodeType, v: Any, loc: Location, whole: LocDict) -> None:
        t = node.type
        if spec.primary is None:
            if v is not None:
                self.err(loc, f"{t} takes no value (write just '{t}')")
            return
        if spec.primary == "children":
            if not isinstance(v, LocList):
                self.err(loc, f"{t}: expected a list of children, got a {_kind(v)}")
                return
            if not v:
                self.err(loc, f"{t} has no children")
            for i, item in enumerate(v):
                c = self.node(item, v.loc_at(i))
                if c is not None:
                    node.children.append(c)
            return
        if spec.primary == "child":
            c = self.node(v, loc)
            if c is not None:
                node.children.append(c)
            return
        if t == "cue" or t == "eternal_guard":
            self._condition(node, v, loc, whole, t == "eternal_guard")
            return
        if t == "planner":
            if isinstance(v, str) and v in PLANNER_STATES:
                node.params["status"] = v
                node.param_locs["status"] = loc
            else:
                self.err(loc, f"planner: expected infeasible or fallback, got {_show(v)}")
            return
        if spec.primary == "assignment":
            if not isinstance(v, LocDict) or len(v) != 1:
                self.err(loc, f"{t}: expected one 'variable: value' pair, e.g. {t}: {{locked: true}}")
                return
            (key, val), = v.items()
            if not isinstance(key, str) or not _NAME.match(key):
                self.err(v.loc_of(key), f"{t}: bad variable name {_show(key)}")
                return
            if _REF.match(key.join("{}")) is None:
                self.err(v.loc_of(key), f"{t}: bad variable name {_show(key)}")
                return
            node.params["key"] = key
            node.param_locs["key"] = v.loc_of(key)
            r = self.ref(val, v.value_loc(key))
            if r is False:
                return
            if val is None or isinstance(val, (dict, list)):
                self.err(v.value_loc(key), f"{t} {key}: expected true/false, a number or a string, got a {_kind(val)}")
                return
            node.params["value"] = val if r is None else r
            node.param_locs["value"] = v.value_loc(key)
            return
        typemap = {"shot": "shot", "framing": "framing", "angle": "angle", "duration": "duration",
                   "num_failures": "int", "num_success": "int", "subtree": "str"}
        ptype = typemap[spec.primary]
        if spec.primary in ("num_failures", "num_success") and v == "forever" and t == "repeat":
            v = -1
        self.param(node, spec.primary, ptype, v, loc, spec.primary in spec.refs)

    def _condition(self, node: Node, v: Any, loc: Location, whole: LocDict, guard: bool) -> None:
        params: dict[str, Any] = {}
        locs: dict[str, Location] = {}
        src = whole
        if guard and isinstance(v, LocDict):
            # eternal_guard: {cue: point, for: 0.5s}
            if "cue" not in v:
                self.err(loc, "eternal_guard: expected a cue condition like 'point for 0.5s' or {cue: point, for: 0.5s}")
                return
            for k in v:
                if k not in ("cue", "for", "debounce", "not"):
                    self.err(v.loc_of(k), f"unknown parameter '{k}' for a cue condition{did_you_mean(str(k), ('for', 'debounce', 'not'))}")
            src, v, loc = v, v["cue"], v.value_loc("cue")
        if not isinstance(v, str):
            self.err(loc, f"{node.type}: expected a cue name or condition like 'raise_hand for 1.0s', got {_show(v)}")
            return
        r = self.ref(v, loc)
        if r is False:
            return
        if isinstance(r, Ref):
            params["cue"] = r
        else:
            try:
                negate, cue, hold, debounce = parse_condition(v)
            except ValueError as e:
                self.err(loc, str(e))
                return
            rr = self.ref(cue, loc)
            if rr is False:
                return
            if isinstance(rr, Ref):
                params["cue"] = rr
            elif cue not in FLAGS:
                self.err(loc, f"unknown cue '{cue}'{did_you_mean(cue, FLAGS)}")
                return
            else:
                params["cue"] = cue
            if hold:
                params["for"] = hold
            if debounce:
                params["debounce"] = debounce
            if negate:
                params["not"] = True
        locs = {k: loc for k in params}
        for k, (ptype, _d) in _COND_PARAMS.items():
            if k not in src or (src is whole and guard):
                continue
            if k in params:
                self.err(src.loc_of(k), f"'{k}' given twice (in the condition text and as a parameter)")
                continue
            tmp = Node(type=node.type, loc=loc)
            self.param(tmp, k, ptype, src[k], src.value_loc(k), not guard)
            if k in tmp.params:
                params[k] = tmp.params[k]
                locs[k] = tmp.param_locs[k]
        if guard and isinstance(params.get("cue"), Ref) and len(params) > 1:
            self.err(loc, "eternal_guard: a {key} condition cannot add for/debounce/not (pass the whole condition)")
            return
        node.params.update(params)
        node.param_locs.update(locs)

    def _post(self, node: Node, value: LocDict) -> None:
        t = node.type
        if t == "parallel":
            policy = node.params.get("policy", "success_on_all")
            sel = value.get("selected")
            if policy == "success_on_selected":
                if "selected" not in value:
                    self.err(node.loc, "parallel with policy success_on_selected needs 'selected:' (child names)")
                    return
                names = {c.name for c in node.children if c.name}
                items = sel if isinstance(sel, LocList) else None
                if items is None:
                    self.err(value.value_loc("selected"), "selected: expected a list of child names")
                    return
                for i, s in enumerate(items):
                    if s not in names:
                        self.err(items.loc_at(i), f"selected: no child named {_show(s)}{did_you_mean(str(s), names)}")
                node.params["selected"] = [str(s) for s in items]
            elif "selected" in value:
                self.err(value.loc_of("selected"), f"'selected' only applies to policy success_on_selected (policy is {policy})")
        if t == "timeout" and node.params.get("duration") == 0.0:
            self.err(node.param_locs["duration"], "timeout: duration must be positive")
        if t == "retry" and isinstance(node.params.get("num_failures"), int) and node.params["num_failures"] < 1:
            self.err(node.param_locs["num_failures"], "retry: expected at least 1")
        if t == "repeat" and isinstance(node.params.get("num_success"), int) and (node.params["num_success"] == 0 or node.params["num_success"] < -1):
            self.err(node.param_locs["num_success"], "repeat: expected a positive count or -1 (forever)")


def _ptype(t: str) -> str:
    return {"policy": "str", "oneshot": "str", "names": "str", "node": "str"}.get(t, t)


def _a(type_name: str) -> str:
    return ("an " if type_name[0] in "aeiou" else "a ") + type_name


def _show(value: Any) -> str:
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    return f"a {_kind(value)}"


# ---------------------------------------------------------------------------------------
# checks across the whole document


_PARAM_TYPES = {  # node type -> param -> value type (for {key} type checks)
    "cue": {"cue": "cue", "for": "duration", "debounce": "duration", "not": "bool"},
    "eternal_guard": {"cue": "cue"},
    "planner": {"for": "duration", "debounce": "duration", "not": "bool"},
    "shot": {"shot": "shot", "preempt": "bool", "dwell": "duration"},
    "framing": {"framing": "framing"},
    "angle": {"angle": "angle"},
    "wait": {"duration": "duration"},
    "timeout": {"duration": "duration"},
    "retry": {"num_failures": "int"},
    "repeat": {"num_success": "int"},
}
#: decorator parameters py_trees needs when the tree is built: a {key} there must be a
#: subtree parameter that every call gives a value
_BUILD_TIME = {"timeout", "retry", "repeat"}

_STRINGY = {"str", "cue", "shot", "framing", "angle"}
_NUMBERY = {"float", "int", "duration"}


def compatible(declared: str, expected: str) -> bool:
    if declared == expected:
        return True
    if expected in _STRINGY and declared == "str":
        return True
    if expected == "str" and declared in _STRINGY:
        return True
    if expected in ("duration", "float") and declared in _NUMBERY:
        return True
    return False


def _check_doc(doc: TreeDoc, r: _Reader) -> None:
    # policies and enums are checked here (they need no scope)
    bodies: list[tuple[str, SubtreeDef | None, Node]] = []
    if doc.main is not None:
        bodies.append(("main", None, doc.main))
    for sd in doc.subtrees.values():
        if sd.root is not None:
            bodies.append((sd.name, sd, sd.root))
    written: dict[str, dict[str, Location]] = {}
    for label, sd, root in bodies:
        names: dict[str, Location] = {}
        w = written.setdefault(label, {})
        for node in root.walk():
            if node.name:
                if node.name in names:
                    first = names[node.name]
                    self_loc = first
                    r.err(node.loc, f"duplicate name '{node.name}' (first used at line {self_loc.line}:{self_loc.col})")
                else:
                    names[node.name] = node.loc
            _enum_checks(node, r)
            _scope_checks(node, sd, doc, r, w)
    _subtree_calls(doc, r, written)


def _enum_checks(node: Node, r: _Reader) -> None:
    t = node.type
    if t == "parallel" and "policy" in node.params and node.params["policy"] not in PARALLEL_POLICIES:
        p = node.params["policy"]
        r.err(node.param_locs["policy"], f"unknown parallel policy '{p}'{did_you_mean(str(p), PARALLEL_POLICIES) or ' (policies: ' + ', '.join(PARALLEL_POLICIES) + ')'}")
    if t == "oneshot" and "policy" in node.params and node.params["policy"] not in ONESHOT_POLICIES:
        p = node.params["policy"]
        r.err(node.param_locs["policy"], f"unknown oneshot policy '{p}'{did_you_mean(str(p), ONESHOT_POLICIES) or ' (policies: on_success, on_completion)'}")


def _scope(sd: SubtreeDef | None, doc: TreeDoc) -> dict[str, str]:
    if sd is not None:
        return {k: p.type for k, p in sd.params.items()}
    scope = {k: t for k, (t, _v, _l) in doc.blackboard.items()}
    scope.update(RESERVED)
    return scope


def _scope_checks(node: Node, sd: SubtreeDef | None, doc: TreeDoc, r: _Reader, written: dict) -> None:
    scope = _scope(sd, doc)
    where = f"subtree '{sd.name}' has no parameter" if sd is not None else "no blackboard variable"

    def resolve(key: str, loc: Location, expected: str | None, what: str) -> str | None:
        if key not in scope:
            hint = did_you_mean(key, scope)
            fix = "" if hint else (" (add it under 'params:')" if sd is not None else " (declare it under 'blackboard:')")
            r.err(loc, f"unresolved key '{{{key}}}': {where} '{key}'{hint}{fix}")
            return None
        declared = scope[key]
        if expected is not None and not compatible(declared, expected):
            r.err(loc, f"key '{{{key}}}' is {_a(declared)} but {what} needs {_a(expected)}")
        return declared

    types = _PARAM_TYPES.get(node.type, {})
    for p, v in node.params.items():
        if isinstance(v, Ref) and node.type not in ("set", "check", "subtree"):
            if node.type in _BUILD_TIME:
                if sd is None:
                    r.err(node.param_locs[p], f"'{v}' cannot be used here: in the main tree a {node.type} needs a literal value (decorators are built when the tree loads)")
                    continue
                written.setdefault("@const", {}).setdefault(v.key, node.param_locs[p])
            resolve(v.key, node.param_locs[p], types.get(p), node.type if p == node.type else f"{node.type} {p}")
    if node.type in ("set", "check") and "key" in node.params:
        key = node.params["key"]
        kloc = node.param_locs["key"]
        declared = resolve(key, kloc, None, node.type)
        if declared is None:
            return
        if node.type == "set" and sd is None and key == "shot":
            r.err(kloc, "'shot' is read-only: use a shot node to change the shot")
            return
        if node.type == "set":
            written.setdefault(key, kloc)
        v = node.params.get("value")
        vloc = node.param_locs.get("value", kloc)
        if isinstance(v, Ref):
            resolve(v.key, vloc, declared, f"{node.type} {key}")
        elif v is not None:
            ok, conv = r.value(v, declared, vloc, f"{node.type} {key}")
            if ok:
                node.params["value"] = conv
        node.params["type"] = {"duration": "float", "cue": "str", "shot": "str", "framing": "str", "angle": "str"}.get(declared, declared)


def _subtree_calls(doc: TreeDoc, r: _Reader, written: dict[str, dict[str, Location]]) -> None:
    # parameters passed at each call, and cycles
    bodies: list[tuple[SubtreeDef | None, Node]] = []
    if doc.main is not None:
        bodies.append((None, doc.main))
    bodies += [(sd, sd.root) for sd in doc.subtrees.values() if sd.root is not None]
    for caller, root in bodies:
        scope = _scope(caller, doc)
        for node in root.walk():
            if node.type != "subtree" or "subtree" not in node.params:
                continue
            name = node.params["subtree"]
            sd = doc.subtrees.get(name)
            if sd is None:
                r.err(node.param_locs["subtree"], f"unknown subtree '{name}'{did_you_mean(name, doc.subtrees)}")
                continue
            for k, v in list(node.params.items()):
                if k == "subtree":
                    continue
                loc = node.param_locs[k]
                if k not in sd.params:
                    hint = did_you_mean(k, sd.params) or (f" (parameters: {', '.join(sd.params)})" if sd.params else " (it has no parameters)")
                    r.err(loc, f"unknown parameter '{k}' for subtree '{name}'{hint}")
                    continue
                decl = sd.params[k]
                if isinstance(v, Ref):
                    if k in written.get(name, {}).get("@const", {}):
                        r.err(loc, f"parameter '{k}' of subtree '{name}' configures a decorator: pass a value, not a key")
                        continue
                    if v.key not in scope:
                        hint = did_you_mean(v.key, scope)
                        where = f"subtree '{caller.name}' has no parameter" if caller is not None else "no blackboard variable"
                        r.err(loc, f"unresolved key '{{{v.key}}}': {where} '{v.key}'{hint}")
                    elif not compatible(scope[v.key], decl.type):
                        r.err(loc, f"key '{{{v.key}}}' is {_a(scope[v.key])} but parameter '{k}' of subtree '{name}' needs {_a(decl.type)}")
                else:
                    if k in written.get(name, {}) and k != "@const":
                        r.err(loc, f"subtree '{name}' writes parameter '{k}': pass a blackboard key like '{{{k}}}', not a value")
                        continue
                    ok, conv = r.value(v, decl.type, loc, f"parameter '{k}' of subtree '{name}'")
                    if ok:
                        node.params[k] = conv
            for k, decl in sd.params.items():
                if k not in node.params and not decl.has_default:
                    r.err(node.loc, f"subtree '{name}' needs parameter '{k}' ({decl.type})")
    # cycles
    calls: dict[str, list[tuple[str, Location]]] = {}
    for sd in doc.subtrees.values():
        if sd.root is not None:
            calls[sd.name] = [(n.params["subtree"], n.param_locs["subtree"]) for n in sd.root.walk()
                              if n.type == "subtree" and "subtree" in n.params]
    reported: set[tuple] = set()

    def visit(name: str, stack: list[str]) -> None:
        for callee, loc in calls.get(name, []):
            if callee in stack:
                cycle = stack[stack.index(callee):] + [callee]
                key = frozenset(cycle)
                if key not in reported:
                    reported.add(key)
                    r.err(loc, "subtree cycle: " + " -> ".join(cycle))
                continue
            if callee in calls:
                visit(callee, stack + [callee])

    for name in calls:
        visit(name, [name])


def load_tree(path: str | Path, problems: Problems, shot_names: Iterable[str] | None = None,
              framings: Iterable[str] = FRAMINGS, angles: Iterable[str] = ANGLES) -> TreeDoc:
    """Read a tree file (and its imports) into a :class:`TreeDoc`, adding every problem found."""
    r = _Reader(problems, shot_names, framings, angles)
    doc = r.load(str(path))
    _check_doc(doc, r)
    return doc
