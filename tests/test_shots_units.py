"""Unit strings in shot files."""

from __future__ import annotations

import math

import pytest

from stargazer.shots.units import (
    UnitError, parse_angle, parse_duration, parse_length, parse_number, parse_zoom,
)


@pytest.mark.parametrize("text, metres", [
    ("0.5 m", 0.5), ("0.5m", 0.5), ("35 cm", 0.35), ("350 mm", 0.35), (0.4, 0.4), (1, 1.0),
    ("-10 cm", -0.1), (" 1e-1 m ", 0.1), (".25 m", 0.25),
])
def test_lengths(text, metres):
    assert parse_length(text, "d") == pytest.approx(metres)


@pytest.mark.parametrize("text, radians", [
    ("30 deg", math.pi / 6), ("90deg", math.pi / 2), ("0.5 rad", 0.5), ("45°", math.pi / 4), (0, 0.0), ("0", 0.0),
])
def test_angles(text, radians):
    assert parse_angle(text, "a") == pytest.approx(radians)


@pytest.mark.parametrize("text, seconds", [("2 s", 2.0), ("500 ms", 0.5), (1.5, 1.5), ("10s", 10.0)])
def test_durations(text, seconds):
    assert parse_duration(text, "t") == pytest.approx(seconds)


@pytest.mark.parametrize("text, factor", [("2x", 2.0), ("1.5 x", 1.5), (3, 3.0)])
def test_zoom(text, factor):
    assert parse_zoom(text, "z") == pytest.approx(factor)


def test_fractions_and_numbers():
    assert parse_number("1/3", "f") == pytest.approx(1 / 3)
    assert parse_length("1/2 m", "d") == pytest.approx(0.5)
    with pytest.raises(UnitError, match=r"^f: division by zero in '1/0'$"):
        parse_number("1/0", "f")
    with pytest.raises(UnitError, match=r"^f: expected a plain number, got '2 m' with unit 'm'$"):
        parse_number("2 m", "f")


@pytest.mark.parametrize("fn, value, message", [
    (parse_length, "0.5 km", "d: unknown unit 'km' in '0.5 km' (a distance takes m, cm, mm)"),
    (parse_length, "2 s", "d: '2 s' is a duration; expected a distance (m, cm, mm)"),
    (parse_duration, "2 m", "d: '2 m' is a distance; expected a duration (s, ms)"),
    (parse_angle, 30, "d: an angle needs a unit ('30 deg' or '30 rad')"),
    (parse_angle, "1.5", "d: an angle needs a unit ('1.5 deg' or '1.5 rad')"),
    (parse_zoom, "2 deg", "d: '2 deg' is an angle; expected a zoom (x)"),
    (parse_length, "half a metre", "d: cannot read 'half a metre' as a distance (write e.g. '0.5 m')"),
    (parse_length, True, "d: expected a distance such as '0.5 m', got true/false"),
    (parse_length, None, "d: expected a distance such as '0.5 m', got nothing"),
    (parse_duration, [2], "d: expected a duration such as '2 s', got a list"),
    (parse_length, float("nan"), "d: 'nan' is not a finite distance"),
    (parse_length, "1 2 m", "d: cannot read '1 2 m' as a distance (write e.g. '0.5 m')"),
])
def test_errors(fn, value, message):
    with pytest.raises(UnitError) as err:
        fn(value, "d")
    assert str(err.value) == message
