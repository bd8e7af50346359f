"""Malformed shot and modifier files: every problem, with its exact message and position."""

from __future__ import annotations

import pytest

from stargazer.errors import UserError
from stargazer.shots import DEFAULT_DIR, ShotLibrary, check_shot_files

# (file text, expected lines with {f} for the file's path)
CASES = {
    "unknown_field": ("kind: action\nsubject: hands_mid\nframming: {fraction: 0.5}\n",
                      ["{f}:3:1: unknown field 'framming' in shot (did you mean 'framing'?)"]),
    "unknown_nested_field": ("kind: action\nsubject: {point: hands_mid, sise: 0.2 m}\n",
                             ["{f}:2:29: unknown field 'sise' in subject (did you mean 'size'?)"]),
    "wrong_type": ("kind: action\nsubject: hands_mid\nmin_dwell: [1, 2]\n",
                   ["{f}:3:12: min_dwell: expected a duration such as '2 s', got a list"]),
    "bool_is_not_a_number": ("kind: action\nsubject: hands_mid\nzoom: yes\n",
                             ["{f}:3:7: zoom: expected a zoom such as '2x', got true/false"]),
    "unknown_unit": ("kind: object\nsubject: pointing_focus\nframing:\n  distance: 0.5 km\n",
                     ["{f}:4:13: framing.distance: unknown unit 'km' in '0.5 km' (a distance takes m, cm, mm)"]),
    "wrong_dimension": ("kind: object\nsubject: pointing_focus\nmin_dwell: 30 deg\n",
                        ["{f}:3:12: min_dwell: '30 deg' is an angle; expected a duration (s, ms)"]),
    "angle_without_unit": ("kind: action\nsubject: hands_mid\npitch: 45\n",
                           ["{f}:3:8: pitch: an angle needs a unit ('45 deg' or '45 rad')"]),
    "unreadable_quantity": ("kind: action\nsubject: hands_mid\nzoom: two times\n",
                            ["{f}:3:7: zoom: cannot read 'two times' as a zoom (write e.g. '2x')"]),
    "unknown_cue_point": ("kind: action\nsubject: hands_middle\n",
                          ["{f}:2:10: subject: unknown cue point 'hands_middle' (did you mean 'hands_mid'?)"]),
    "fixed_point_length": ("kind: custom\nsubject: [1.2, 0]\n",
                           ["{f}:2:10: subject: expected a fixed point [x, y, z], got 2 values"]),
    "fixed_point_item_unit": ("kind: custom\nsubject:\n  point: [1.2, 0, 5 kg]\n",
                              ["{f}:3:19: subject.point[2]: unknown unit 'kg' in '5 kg' (a distance takes m, cm, mm)"]),
    "unknown_prop": ("kind: object\nsubject: {prop: mugg}\n",
                     ["{f}:2:17: subject.prop: unknown prop 'mugg' (did you mean 'mug'?)"]),
    "point_and_prop": ("kind: object\nsubject: {point: head, prop: mug}\n",
                       ["{f}:2:24: subject: give either 'point' or 'prop', not both"]),
    "unknown_cue_value": ("kind: action\nsubject:\n  point: hands_mid\n  size: {value: hand_spread, scale: 2}\n",
                          ["{f}:4:17: subject.size.value: unknown cue value 'hand_spread' (did you mean 'hands_spread'?)"]),
    "predict_word": ("kind: action\nsubject: {point: hands_mid, predict: constnat}\n",
                     ["{f}:2:38: subject.predict: expected 'constant' or a time constant such as '0.15 s', "
                      "got 'constnat' (did you mean 'constant'?)"]),
    "predict_negative": ("kind: action\nsubject: {point: hands_mid, predict: -1 s}\n",
                         ["{f}:2:38: subject.predict: cannot be negative, got -1 s"]),
    "predict_angle": ("kind: action\nsubject: {point: hands_mid, predict: 3 deg}\n",
                      ["{f}:2:38: subject.predict: '3 deg' is an angle; expected a duration (s, ms)"]),
    "fallback_on_fixed_point": ("kind: custom\nsubject: {point: [1, 0, 0], fallback: head}\n",
                                ["{f}:2:29: subject.fallback: only a cue point subject can have fallbacks"]),
    "fraction_and_distance": ("kind: action\nsubject: hands_mid\nframing: {fraction: 0.5, distance: 0.4 m}\n",
                              ["{f}:3:26: framing: give either 'fraction' or 'distance', not both"]),
    "fraction_out_of_range": ("kind: action\nsubject: hands_mid\nframing: {fraction: 1.5}\n",
                              ["{f}:3:21: framing.fraction: must be in (0, 1] (a fraction of the frame width), got 1.5"]),
    "unknown_place": ("kind: action\nsubject: hands_mid\nframing: {place: upper_thrid}\n",
                      ["{f}:3:18: framing.place: unknown place 'upper_thrid' (did you mean 'upper_third'?)"]),
    "image_point_outside": ("kind: action\nsubject: hands_mid\nframing: {place: [0.5, 1.2]}\n",
                            ["{f}:3:24: framing.place[1]: must be in [0, 1] (0 = left/top, 1 = right/bottom), got 1.2"]),
    "unknown_orientation": ("kind: action\nsubject: hands_mid\norientation: perpendicular\n",
                            ["{f}:3:14: orientation: unknown orientation rule 'perpendicular' "
                             "(choose shoulders, finger_trace, fixed, free)"]),
    "fixed_without_direction": ("kind: action\nsubject: hands_mid\norientation: {rule: fixed}\n",
                                ["{f}:3:14: orientation: the 'fixed' rule needs a direction [x, y]"]),
    "direction_with_rule": ("kind: action\nsubject: hands_mid\norientation: {rule: shoulders, direction: [1, 0]}\n",
                            ["{f}:3:32: orientation.direction: only the 'fixed' rule takes a direction (rule is 'shoulders')"]),
    "unknown_movement": ("kind: truck\nsubject: pointing_focus\nmovement: dolly\n",
                         ["{f}:3:11: movement: unknown movement 'dolly' (choose track, truck, orbit)"]),
    "orbit_fields": ("kind: orbit\nsubject: fingertip_mid\nmovement:\n  orbit:\n    raduis: 0.6 m\n    direction: up\n",
                     ["{f}:5:5: unknown field 'raduis' in movement.orbit (did you mean 'radius'?)",
                      "{f}:6:16: movement.orbit.direction: expected 'ccw' (counter-clockwise seen from above), "
                      "'cw', 1 or -1, got 'up'"]),
    "orbit_radius_is_a_duration": ("kind: orbit\nsubject: fingertip_mid\nmovement: {orbit: {radius: 2 s}}\n",
                                   ["{f}:3:28: movement.orbit.radius: '2 s' is a duration; expected a distance (m, cm, mm)"]),
    "weights": ("kind: action\nsubject: hands_mid\nweights: {smoth: 1, distance: -0.5}\n",
                ["{f}:3:11: unknown field 'smoth' in weights (did you mean 'smooth'?)",
                 "{f}:3:31: weights.distance: a weight cannot be negative (got -0.5)"]),
    "zoom_below_one": ("kind: action\nsubject: hands_mid\nzoom: 0.5x\n",
                       ["{f}:3:7: zoom: must be between 1x and 10x, got 0.5x"]),
    "pitch_out_of_range": ("kind: action\nsubject: hands_mid\npitch: 120 deg\n",
                           ["{f}:3:8: pitch: must be between -90 deg (looking up) and 90 deg (straight down), got 120 deg"]),
    "unknown_kind": ("kind: closeup\nsubject: hands_mid\n",
                     ["{f}:1:7: kind: unknown shot kind 'closeup' (choose instructor, action, object, orbit, truck, custom)"]),
    "missing_required": ("description: nothing else\n",
                         ["{f}:1:1: missing required field 'kind' (choose one of instructor, action, object, orbit, truck, custom)",
                          "{f}:1:1: missing required field 'subject' (choose a cue point such as 'hands_mid', "
                          "a fixed point [x, y, z] or {{prop: NAME}})"]),
    "bad_name": ("name: 2nd shot\nkind: action\nsubject: hands_mid\n",
                 ["{f}:1:7: name: '2nd shot' is not a valid shot name (letters, digits, '_' and '-', starting with a letter)"]),
    "unknown_modifier_override": ("kind: action\nsubject: hands_mid\nmodifiers:\n  hihg: off\n",
                                  ["{f}:4:3: modifiers.hihg: unknown modifier 'hihg' (did you mean 'high'?)"]),
    "override_fields": ("kind: action\nsubject: hands_mid\nmodifiers:\n  tight: {axis: angle, zom: 3x}\n",
                        ["{f}:4:11: unknown field 'axis' in modifier 'tight'",
                         "{f}:4:24: unknown field 'zom' in modifier 'tight' (did you mean 'zoom'?)"]),
    "negative_keepout": ("kind: action\nsubject: hands_mid\nkeepouts: {head: -1 m}\n",
                         ["{f}:3:18: keepouts.head: a radius cannot be negative, got -1 m"]),
    "yaml_syntax": ("kind: action\nsubject: [hands_mid\n",
                    ["{f}:3:1: YAML syntax error: expected ',' or ']', but got '<stream end>'"]),
    "duplicate_key": ("kind: action\nsubject: hands_mid\nkind: object\n", ["{f}:3:1: duplicate key 'kind'"]),
    "empty_file": ("", ["{f}:1:1: file is empty"]),
    "not_a_mapping": ("- kind: action\n", ["{f}:1:1: shot file: expected a mapping, got a list"]),
    "many_problems_in_one_pass": (
        "kind: actoin\nsubject:\n  point: hands_mid\n  size: 0.5 km\npitch: 30\nzoom: 0.5x\nmin_dwell: -1 s\n",
        ["{f}:1:7: kind: unknown shot kind 'actoin' (did you mean 'action'?)",
         "{f}:4:9: subject.size: unknown unit 'km' in '0.5 km' (a distance takes m, cm, mm)",
         "{f}:5:8: pitch: an angle needs a unit ('30 deg' or '30 rad')",
         "{f}:6:7: zoom: must be between 1x and 10x, got 0.5x",
         "{f}:7:12: min_dwell: cannot be negative, got -1 s"]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_shot_file(tmp_path, name):
    text, expected = CASES[name]
    f = tmp_path / f"{name}.yaml"
    f.write_text(text)
    assert check_shot_files([f]).lines() == [e.format(f=f) for e in expected]
    # loading the same file strictly raises all of them at once
    with pytest.raises(UserError) as err:
        ShotLibrary.load(DEFAULT_DIR, f)
    assert str(err.value).splitlines() == [e.format(f=f) for e in expected]


MODIFIER_CASES = {
    "bad_modifiers": (
        "modifiers:\n  wide:\n    axis: zoom\n    distance_scale: 0\n  normal: {axis: framing}\nsafe: {max_distnce: 1 m}\n",
        ["{f}:3:11: modifiers.wide.axis: unknown modifier axis 'zoom' (choose framing, angle)",
         "{f}:4:21: modifiers.wide.distance_scale: must be greater than 0, got 0",
         "{f}:5:3: modifiers.normal: 'normal' is reserved for 'no modifier'",
         "{f}:6:8: unknown field 'max_distnce' in safe (did you mean 'max_distance'?)"]),
    "missing_axis": ("modifiers:\n  wide: {zoom: 2x}\n",
                     ["{f}:2:9: modifiers.wide: missing required field 'axis' (choose framing or angle)"]),
    "modifier_not_a_mapping": ("modifiers:\n  wide: 2x\n", ["{f}:2:9: modifiers.wide: expected a mapping, got text"]),
    "unknown_section": ("modifier:\n  wide: {axis: framing}\n",
                        ["{f}:1:1: unknown field 'modifier' in modifiers file (did you mean 'modifiers'?)"]),
}


@pytest.mark.parametrize("name", sorted(MODIFIER_CASES))
def test_malformed_modifier_file(tmp_path, name):
    text, expected = MODIFIER_CASES[name]
    f = tmp_path / f"{name}.modifiers.yaml"
    f.write_text(text)
    assert check_shot_files([f]).lines() == [e.format(f=f) for e in expected]


def test_duplicate_shot_names_in_one_folder(tmp_path):
    (tmp_path / "a.yaml").write_text("kind: action\nsubject: hands_mid\n")
    (tmp_path / "b.yaml").write_text("name: a\nkind: action\nsubject: hands_mid\n")
    assert check_shot_files([tmp_path]).lines() == [
        f"{tmp_path}/b.yaml:1:7: duplicate shot name 'a' (also defined at {tmp_path}/a.yaml:1:1)"]


def test_missing_folder(tmp_path):
    assert check_shot_files([tmp_path / "nope"]).lines() == [f"{tmp_path}/nope: no such shot folder or file"]


def test_problems_across_files_are_sorted_by_place(tmp_path):
    (tmp_path / "b.yaml").write_text("kind: action\nsubject: hands_mid\nzoom: 0\n")
    (tmp_path / "a.yaml").write_text("kind: nope\nsubject: hands_mid\n")
    lines = check_shot_files([tmp_path]).lines()
    assert [line.split(":")[0].rsplit("/", 1)[1] for line in lines] == ["a.yaml", "b.yaml"]


def test_shipped_shot_files_are_valid():
    assert check_shot_files([DEFAULT_DIR]).lines() == []
    for f in sorted(DEFAULT_DIR.glob("*.yaml")):
        assert check_shot_files([f]).lines() == [], f


def test_a_shot_may_use_the_shipped_modifiers_when_checked_alone(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("kind: action\nsubject: hands_mid\nmodifiers: {tight: {zoom: 3x}, high: off}\n")
    assert check_shot_files([f]).lines() == []
