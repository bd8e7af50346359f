"""User-facing errors: every problem a user can fix carries a ``file:line:col`` location.

The command line prints :class:`UserError` messages without a traceback and exits with
code 2.  Collect several problems in one pass with :class:`Problems`::

    problems = Problems()
    problems.add(Location("trees/a.yaml", 3, 5), "unknown node type 'sequense' (did you mean 'sequence'?)")
    problems.raise_if_any()   # raises UserError listing every problem, one per line
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Iterable


@dataclass(frozen=True, order=True)
class Location:
    """A position in a user file; ``line`` and ``col`` are 1-based."""

    file: str
    line: int = 0
    col: int = 0

    def __str__(self) -> str:
        if self.line:
            return f"{self.file}:{self.line}:{self.col}"
        return self.file


class UserError(Exception):
    """An error in user input. ``str(err)`` is the complete message to print."""

    exit_code = 2

    def __init__(self, message: str, location: Location | None = None):
        self.location = location
        self.message = message
        super().__init__(f"{location}: {message}" if location else message)


@dataclass
class Problems:
    """Accumulates located problems so one pass can report all of them."""

    items: list[tuple[Location, str]] = field(default_factory=list)

    def add(self, location: Location, message: str) -> None:
        self.items.append((location, message))

    def extend(self, other: "Problems") -> None:
        self.items.extend(other.items)

    def __bool__(self) -> bool:
        return bool(self.items)

    def lines(self) -> list[str]:
        return [f"{loc}: {msg}" for loc, msg in self.items]

    def raise_if_any(self) -> None:
        if self.items:
            raise UserError("\n".join(self.lines()))


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """Return `` (did you mean 'x'?)`` for the closest choice, or an empty string."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
