"""YAML loading that remembers where every value came from.

Mappings load as :class:`LocDict` and sequences as :class:`LocList`; both know the
location of themselves and of each of their items, so validators can report
``file:line:col: message``::

    doc = load_yaml("shots/action.yaml")
    doc.loc_of("framing")          # Location('shots/action.yaml', 4, 1)
    doc.value_loc("framing")       # location of the value rather than the key

A YAML syntax error raises :class:`~stargazer.errors.UserError` with the parser's position.
Duplicate mapping keys are an error too (PyYAML silently keeps the last).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import Location, UserError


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


def parse_yaml(text: str, path: str = "<string>") -> Any:
    """Parse YAML text into LocDict/LocList/plain scalars, raising UserError on syntax errors."""
    loader = yaml.SafeLoader(text)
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
    finally:
        loader.dispose()


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file; missing or unreadable files raise UserError."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise UserError(f"cannot read file: {err.strerror}", Location(str(path))) from None
    except UnicodeDecodeError:
        raise UserError("file is not valid UTF-8", Location(str(path))) from None
    return parse_yaml(text, str(path))


def location_of(value: Any, default: Location) -> Location:
    """The location of a loaded container, or ``default`` for scalars."""
    return getattr(value, "location", default)
