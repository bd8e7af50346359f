"""Quantities with units in shot files: ``"0.5 m"``, ``"30 deg"``, ``"2 s"``, ``"2x"``.

Every parser returns SI (metres, radians, seconds, a plain zoom factor) or raises
:class:`UnitError`, whose message names the field and says what would have been accepted::

    parse_length("35 cm", "framing.distance")     # 0.35
    parse_angle("30 deg", "pitch")                 # 0.5235987755982988
    parse_duration("500 ms", "min_dwell")          # 0.5
    parse_zoom("2x", "zoom")                       # 2.0
    parse_angle(30, "pitch")                       # UnitError: pitch: an angle needs a unit ...

Bare numbers are accepted for lengths (metres), durations (seconds), zoom factors and
plain numbers; an angle must carry ``deg`` or ``rad`` (a bare ``30`` is too easy to misread),
except ``0``.  Plain numbers may be written as a fraction such as ``1/3``.
"""

from __future__ import annotations

import math
import re
from typing import Any

#: dimension -> {unit: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "distance": {"m": 1.0, "cm": 0.01, "mm": 0.001},
    "angle": {"deg": math.pi / 180.0, "rad": 1.0},
    "duration": {"s": 1.0, "ms": 0.001},
    "zoom": {"x": 1.0},
}

#: an example of each dimension, used in messages
EXAMPLES: dict[str, str] = {
    "distance": "0.5 m",
    "angle": "30 deg",
    "duration": "2 s",
    "zoom": "2x",
    "number": "0.5",
}

_QUANTITY = re.compile(
    r"^\s*(?P<num>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?(?:\s*/\s*(?:\d+(?:\.\d*)?|\.\d+))?)"
    r"\s*(?P<unit>[A-Za-z°]+)?\s*$"
)


class UnitError(ValueError):
    """A value that is not a valid quantity; ``str(err)`` is the complete message."""


def _unit_list(dim: str) -> str:
    return ", ".join(UNITS[dim])


def _dimension_of(unit: str) -> str | None:
    for dim, units in UNITS.items():
        if unit in units:
            return dim
    return None


def _number(text: str) -> float:
    if "/" in text:
        a, b = (float(x) for x in text.split("/"))
        if b == 0:
            raise ZeroDivisionError
        return a / b
    return float(text)


def parse_quantity(value: Any, dim: str, field: str) -> float:
    """Parse ``value`` as a quantity of dimension ``dim`` (a key of :data:`UNITS` or ``"number"``)."""
    if isinstance(value, bool) or value is None or not isinstance(value, (int, float, str)):
        got = "nothing" if value is None else _type_name(value)
        raise UnitError(f"{field}: expected {_a(dim)} such as '{EXAMPLES[dim]}', got {got}")
    if isinstance(value, (int, float)):
        number, unit, text = float(value), None, repr(value)
    else:
        text = value.strip()
        m = _QUANTITY.match(text)
        if not m:
            raise UnitError(f"{field}: cannot read '{value}' as {_a(dim)} (write e.g. '{EXAMPLES[dim]}')")
        try:
            number = _number(m.group("num").replace(" ", ""))
        except ZeroDivisionError:
            raise UnitError(f"{field}: division by zero in '{value}'") from None
        unit = m.group("unit")
        if unit == "°":
            unit = "deg"
    if not math.isfinite(number):
        raise UnitError(f"{field}: '{text}' is not a finite {dim}")
    if dim == "number":
        if unit is not None:
            raise UnitError(f"{field}: expected a plain number, got '{value}' with unit '{unit}'")
        return number
    if unit is None:
        if dim == "angle" and number != 0.0:
            raise UnitError(f"{field}: an angle needs a unit ('{_fmt(number)} deg' or '{_fmt(number)} rad')")
        return number
    units = UNITS[dim]
    if unit in units:
        return number * units[unit]
    other = _dimension_of(unit)
    if other is not None:
        raise UnitError(f"{field}: '{value}' is {_a(other)}; expected {_a(dim)} ({_unit_list(dim)})")
    raise UnitError(f"{field}: unknown unit '{unit}' in '{value}' ({_a(dim)} takes {_unit_list(dim)})")


def _a(word: str) -> str:
    return ("an " if word[0] in "aeiou" else "a ") + word


def _fmt(x: float) -> str:
    return f"{x:g}"


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, str):
        return "text"
    if isinstance(value, (int, float)):
        return "a number"
    return type(value).__name__


def parse_length(value: Any, field: str) -> float:
    """Metres from ``"35 cm"``, ``"0.35 m"``, ``"350 mm"`` or a bare number of metres."""
    return parse_quantity(value, "distance", field)


def parse_angle(value: Any, field: str) -> float:
    """Radians from ``"30 deg"`` or ``"0.52 rad"`` (a bare number is refused unless it is 0)."""
    return parse_quantity(value, "angle", field)


def parse_duration(value: Any, field: str) -> float:
    """Seconds from ``"2 s"``, ``"500 ms"`` or a bare number of seconds."""
    return parse_quantity(value, "duration", field)


def parse_zoom(value: Any, field: str) -> float:
    """A zoom factor from ``"2x"`` or a bare number."""
    return parse_quantity(value, "zoom", field)


def parse_number(value: Any, field: str) -> float:
    """A plain number; ``"1/3"`` is accepted."""
    return parse_quantity(value, "number", field)


type_name = _type_name
