"""YAML loading that remembers where every value came from.

Mappings load as :class:`LocDict` and sequences as :class:`LocList`; both know the
location of themselves and of each of their items, so validators can report
``file:line:col: message``::

    doc = load_yaml("shots/action.yaml")
    doc.loc_of("framing")          # Location('shots/action.yaml', 4, 1)
    doc.value_loc("framing")       # location of the value rather than the key

A YAML syntax error raises :class:`~stargazer.errors.UserError` with the parser's position.
Duplicate mapping keys are an error too (PyYAML silently keeps the last).

Hostile files are refused, located, before anything is built (so a bad file costs
milliseconds, never a hang or a ``RecursionError``):

* more than :data:`MAX_BYTES` of text (a file is not read past that);
* a control character (NUL, BEL, ...): YAML allows only tab, newline and carriage return;
* nesting deeper than :data:`MAX_DEPTH` (``[[[[...``, hundreds of ``- sequence:`` levels);
* more than :data:`MAX_NODES` nodes once aliases are expanded (the "billion laughs" bomb:
  ``a1: &a1 [*a0, *a0, ...]`` nested), counted in one linear pass over the parser's events.

::

    parse_yaml("a: &x [1, 2]\nb: [*x, *x]")   # fine: 9 nodes expanded
    parse_yaml("[" * 5000)                      # UserError "<string>:1:101: nesting deeper than 100 levels"
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .errors import Location, UserError

#: the largest YAML text we parse (bytes of UTF-8); our largest bundled file is ~3 KB
MAX_BYTES = 256 * 1024
#: the deepest nesting of mappings and sequences; our trees nest ~10 levels
MAX_DEPTH = 100
#: the most nodes a document may have with every alias expanded (what the loader builds)
MAX_NODES = 100_000

#: characters YAML 1.1 forbids (the same set PyYAML's reader refuses, found in one C-speed scan)
_NON_PRINTABLE = re.compile("[^\x09\x0A\x0D\x20-\x7E\x85\xA0-\uD7FF\uE000-\uFFFD\U00010000-\U0010ffff]")
_CHAR_NAMES = {0: "NUL", 7: "BEL", 8: "BS", 0x1B: "ESC", 0x7F: "DEL", 0x0B: "VT", 0x0C: "FF"}
_EventLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # the C parser when libyaml is there


class LocDict(dict):
    """A dict that knows the locations of itself, its keys and its values."""

    location: Location
    key_locs: dict
    val_locs: dict

    def loc_of(self, key: str) -> Location:
        return self.key_locs.get(key, self.location)

    def value_loc(self, key: str) -> Location:
        return self.val_locs.get(key, self.loc_of(key))


class LocList(list):
    """A list that knows the location of itself and of each item."""

    location: Location
    item_locs: list

    def loc_at(self, index: int) -> Location:
        return self.item_locs[index] if index < len(self.item_locs) else self.location


class _LocStr(str):
    location: Location


def _loc(path: str, mark: yaml.Mark) -> Location:
    return Location(path, mark.line + 1, mark.column + 1)


def _build(node: yaml.Node, path: str, loader: yaml.SafeLoader) -> Any:
    if isinstance(node, yaml.MappingNode):
        loader.flatten_mapping(node)
        out = LocDict()
        out.location = _loc(path, node.start_mark)
        out.key_locs, out.val_locs = {}, {}
        for knode, vnode in node.value:
            key = _build(knode, path, loader)
            if isinstance(key, (LocDict, LocList)):
                raise UserError("a mapping key must be a plain value", _loc(path, knode.start_mark))
            key = str(key) if isinstance(key, _LocStr) else key
            if key in out:
                raise UserError(f"duplicate key '{key}'", _loc(path, knode.start_mark))
            out[key] = _build(vnode, path, loader)
            out.key_locs[key] = _loc(path, knode.start_mark)
            out.val_locs[key] = _loc(path, vnode.start_mark)
        return out
    if isinstance(node, yaml.SequenceNode):
        out = LocList(_build(n, path, loader) for n in node.value)
        out.location = _loc(path, node.start_mark)
        out.item_locs = [_loc(path, n.start_mark) for n in node.value]
        return out
    value = loader.construct_object(node, deep=True)
    return value


def _text_loc(path: str, text: str, pos: int) -> Location:
    line = text.count("\n", 0, pos) + 1
    return Location(path, line, pos - (text.rfind("\n", 0, pos) + 1) + 1)


def check_bounds(text: str, path: str = "<string>") -> None:
    """Refuse hostile YAML text (size, control characters, depth, alias expansion) with a
    located :class:`UserError`, in time linear in the text.  :func:`parse_yaml` calls it first."""
    size = len(text.encode("utf-8", "surrogatepass")) if len(text) * 4 > MAX_BYTES else len(text)
    if size > MAX_BYTES:
        raise UserError(f"file is too large ({size} bytes; at most {MAX_BYTES} bytes of YAML)", Location(path))
    bad = _NON_PRINTABLE.search(text)
    if bad:
        c = ord(bad.group())
        name = f" ({_CHAR_NAMES[c]})" if c in _CHAR_NAMES else ""
        raise UserError(f"control character U+{c:04X}{name} is not allowed in YAML (only tab, newline and "
                        f"carriage return are)", _text_loc(path, text, bad.start()))
    # one pass over the events: nesting depth, and the node count with aliases expanded.  The
    # C parser is fast; where it stops on an error (its scanner looks ahead, and has its own
    # depth limit) the pure-Python parser, whose errors parse_yaml reports, scans up to it.
    if _scan_events(_EventLoader, text, path) and _EventLoader is not yaml.SafeLoader:
        _scan_events(yaml.SafeLoader, text, path)


def _scan_events(loader_cls, text: str, path: str) -> bool:
    """Check depth and expanded size over the event stream; True if it stopped on a YAML error."""
    sizes: dict[str, int] = {}        # anchor -> nodes it stands for
    stack: list[list] = [[0, None]]   # [nodes so far, anchor] per open collection
    total = 0
    loader = loader_cls(text)
    try:
        while True:
            try:
                if not loader.check_event():
                    return False
                ev = loader.get_event()
            except yaml.MarkedYAMLError as err:
                if "nesting depth" in str(err.problem) and err.problem_mark is not None:  # libyaml's own limit
                    raise UserError(f"nesting deeper than {MAX_DEPTH} levels", _loc(path, err.problem_mark)) from None
                return True
            except yaml.YAMLError:
                return True
            if isinstance(ev, yaml.AliasEvent):
                n = sizes.get(ev.anchor)
                if n is None:
                    return True  # an undefined alias: the composer reports it
                stack[-1][0] += n
                total += n
            elif isinstance(ev, yaml.ScalarEvent):
                stack[-1][0] += 1
                total += 1
                if ev.anchor:
                    sizes[ev.anchor] = 1
            elif isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                if len(stack) > MAX_DEPTH:
                    raise UserError(f"nesting deeper than {MAX_DEPTH} levels", _loc(path, ev.start_mark))
                stack.append([1, ev.anchor])
            elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                n, anchor = stack.pop()
                total += 1
                if anchor:
                    sizes[anchor] = n
                stack[-1][0] += n
            elif isinstance(ev, yaml.DocumentEndEvent):
                stack = [[0, None]]
            if total > MAX_NODES:
                what = f"alias *{ev.anchor}" if isinstance(ev, yaml.AliasEvent) else "this node"
                raise UserError(f"document too large: more than {MAX_NODES} nodes with aliases expanded "
                                f"(at {what}; an alias bomb?)", _loc(path, ev.start_mark))
    finally:
        loader.dispose()


def parse_yaml(text: str, path: str = "<string>") -> Any:
    """Parse YAML text into LocDict/LocList/plain scalars, raising UserError on syntax errors
    and on hostile text (:func:`check_bounds`)."""
    check_bounds(text, path)
    try:
        loader = yaml.SafeLoader(text)
    except yaml.YAMLError as err:  # the reader refused the text (check_bounds should have)
        raise UserError(f"YAML syntax error: {err}", Location(path)) from None
    try:
        node = loader.get_single_node()
        if node is None:
            raise UserError("file is empty", Location(path, 1, 1))
        return _build(node, path, loader)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = _loc(path, mark) if mark else Location(path)
        raise UserError(f"YAML syntax error: {err.problem or err.context}", where) from None
    except yaml.YAMLError as err:  # pragma: no cover - unmarked parser errors are rare
        raise UserError(f"YAML syntax error: {err}", Location(path)) from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH keeps far from the interpreter's limit
        raise UserError(f"nesting too deep (at most {MAX_DEPTH} levels)", Location(path)) from None
    finally:
        loader.dispose()


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file; missing or unreadable files raise UserError."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
        if len(raw) > MAX_BYTES:
            raise UserError(f"file is too large (more than {MAX_BYTES} bytes of YAML)", Location(str(path)))
        text = raw.decode("utf-8")
    except OSError as err:
        raise UserError(f"cannot read file: {err.strerror}", Location(str(path))) from None
    except UnicodeDecodeError:
        raise UserError("file is not valid UTF-8", Location(str(path))) from None
    return parse_yaml(text, str(path))


def location_of(value: Any, default: Location) -> Location:
    """The location of a loaded container, or ``default`` for scalars."""
    return getattr(value, "location", default)
