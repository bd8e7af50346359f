"""Modifier agreement: framing and angle of a take against the scenario's expected modifiers."""

from __future__ import annotations

import numpy as np
import pytest

from stargazer.session.outputs.metrics import compute_metrics, modifier_agreement, scenario_expected_modifiers


def _shot(t, framing="normal", angle="standard"):
    return {"t": t, "shot": "action", "kind": "action", "modifiers": {"framing": framing, "angle": angle}, "cue": None}


EXPECTED = [(0.0, 10.0, ("normal", "standard")), (10.0, 20.0, ("tight", "standard")),
            (20.0, 30.0, ("normal", "high")), (30.0, 60.0, ("normal", "standard"))]


def test_a_take_that_follows_the_script_agrees_fully():
    shots = [_shot(0.0), _shot(10.0, "tight"), _shot(20.0, angle="high"), _shot(30.0)]
    m = modifier_agreement(shots, EXPECTED, 60.0)
    assert m["framing"] == m["angle"] == m["combined"] == pytest.approx(1.0)
    assert m["false_activations"] == 0 and m["false_activations_per_min"] == 0


def test_late_switches_cost_agreement_but_are_not_false_activations():
    # tight 0.5 s late and held 0.5 s long; high 1 s late
    shots = [_shot(0.0), _shot(10.5, "tight"), _shot(20.5), _shot(21.0, angle="high"), _shot(30.0)]
    m = modifier_agreement(shots, EXPECTED, 60.0)
    assert m["framing"] == pytest.approx(1 - 1.0 / 60, abs=1e-3)
    assert m["angle"] == pytest.approx(1 - 1.0 / 60, abs=1e-3)
    assert m["combined"] == pytest.approx(1 - 1.5 / 60, abs=1e-3)  # 20-20.5 s is wrong in both
    assert m["false_activations"] == 0


def test_a_zoom_nobody_asked_for_is_a_false_activation_to_the_end():
    # a greeting zoomed in at 40 s and it stayed until the end; the high angle never came
    shots = [_shot(0.0), _shot(10.0, "tight"), _shot(20.0), _shot(40.0, "tight")]
    m = modifier_agreement(shots, EXPECTED, 60.0)
    assert m["framing"] == pytest.approx(40 / 60, abs=1e-3)
    assert m["angle"] == pytest.approx(50 / 60, abs=1e-3)
    assert m["false_activations"] == 1 and m["false_activations_per_min"] == pytest.approx(1.0)
    assert m["false"] == [{"t": 40.0, "modifier": "framing", "value": "tight", "duration_s": 20.0}]


def test_compute_metrics_reports_modifiers_only_when_expected_ones_are_known():
    recs = {"/director/shot": [_shot(0.0), _shot(20.0, angle="high"), _shot(30.0)]}
    m = compute_metrics(recs, duration=60.0, expected_modifiers=EXPECTED)
    assert m["modifier_agreement"]["framing"] == pytest.approx(50 / 60, abs=1e-3)
    assert m["modifier_agreement"]["angle"] == pytest.approx(1.0)
    assert m["false_modifier_activations"] == 0
    assert "modifier_agreement" not in compute_metrics(recs, duration=60.0)


def test_expected_modifiers_of_a_bundled_scenario():
    ivs = scenario_expected_modifiers("lego")
    assert ivs and ivs[0][0] == 0.0
    assert {v[0] for *_, v in ivs} >= {"normal", "tight"} and {v[1] for *_, v in ivs} >= {"standard", "high"}
    assert scenario_expected_modifiers("no-such-scenario") is None and scenario_expected_modifiers(None) is None


def test_timeline_draws_the_expected_modifiers(tmp_path):
    import cv2

    from stargazer.session.outputs.timeline import ANGLE_COLORS, FRAMING_COLORS, render_timeline

    recs = {"/director/shot": [_shot(0.0), _shot(30.0)], "/expected": [{"t": 0.0, "shot": "action"}]}
    plain = cv2.imread(str(render_timeline(recs, tmp_path / "a.png")))
    drawn = cv2.imread(str(render_timeline(recs, tmp_path / "b.png", expected_modifiers=EXPECTED)))
    assert drawn.shape[0] > plain.shape[0]  # two more rows

    def pixels(img, hex_color):
        bgr = np.array([int(hex_color[i:i + 2], 16) for i in (5, 3, 1)])
        return int(np.sum(np.all(np.abs(img.astype(int) - bgr) <= 3, axis=2)))

    # the take never went tight or high: only the expected rows (and the legend) carry the colours
    assert pixels(drawn, FRAMING_COLORS["tight"]) > pixels(plain, FRAMING_COLORS["tight"]) + 500
    assert pixels(drawn, ANGLE_COLORS["high"]) > pixels(plain, ANGLE_COLORS["high"]) + 500


def test_bench_session_scores_modifiers_from_the_take_log(tmp_path):
    """bench session: a take whose metrics lack the modifier figures gets them from its log."""
    from test_session_media_log import write_session_mcap

    from stargazer.session.bench.session import add_modifier_scores

    expected = scenario_expected_modifiers("smoke")
    assert expected[-1][2] == ("normal", "standard")  # smoke ends on the normal view
    follows = [_shot(t0, *v) for t0, _, v in expected]  # the take does exactly what smoke expects
    log = write_session_mcap(tmp_path / "session.mcap", {"/director/shot": follows + [_shot(expected[-1][1] - 2.0, "tight")]})
    m = {"duration_s": expected[-1][1]}
    add_modifier_scores(m, log, "smoke")
    assert m["modifier_agreement"]["combined"] == pytest.approx(1 - 2.0 / m["duration_s"], abs=2e-3)
    assert m["false_modifier_activations"] == 1  # the zoom in the last 2 s nobody asked for
    untouched = {"duration_s": 10.0}
    add_modifier_scores(untouched, tmp_path / "missing.mcap", "smoke")
    assert untouched == {"duration_s": 10.0}
