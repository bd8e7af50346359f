"""``run --detectors FILE`` and ``run --sensor KEY=VALUE``: what a user tunes without Python."""

from __future__ import annotations

import json

import pytest

from stargazer.cli import main
from stargazer.session.outputs.log import read_topics


def _take(tmp_path, name, *extra, duration=17.5):
    out = tmp_path / name
    code = main(["run", "--scenario", "smoke", "--duration", str(duration), "--out", str(out), "--no-video",
                 "--no-timeline", "--quiet", *extra])
    assert code == 0
    return out, json.loads((out / "metrics.json").read_text())


@pytest.mark.slow
def test_a_detectors_file_changes_what_the_cues_see(tmp_path):
    # smoke raises the left hand at about 14 s: the instructor shot.  A raise-hand margin of 1 m
    # above the shoulder cannot be met, so with that file the take never cuts to the instructor.
    # The paper's tree: the default one also cuts to the instructor when they look at the camera
    det = tmp_path / "strict.yaml"
    det.write_text("raise_hand:\n  margin: 1.0\n")
    default_out, _ = _take(tmp_path, "default", "--tree", "trees/paper.yaml")
    strict_out, m = _take(tmp_path, "strict", "--tree", "trees/paper.yaml", "--detectors", str(det))
    kinds = lambda out: {s["kind"] for s in read_topics(out / "session.mcap", ["/director/shot"])["/director/shot"]}
    assert "instructor" in kinds(default_out)
    assert "instructor" not in kinds(strict_out)
    assert m["detectors"] == str(det)
    meta = read_topics(strict_out / "session.mcap", ["/session/meta"])["/session/meta"][0]
    assert meta["detectors"] == str(det)


def test_sensor_settings_reach_the_simulated_sensors(tmp_path):
    out, m = _take(tmp_path, "late", "--sensor", "latency_s=0.2", "--sensor", "occlusion=false", duration=1.0)
    assert m["sensor"]["latency_s"] == 0.2 and m["sensor"]["occlusion"] is False
    frames = read_topics(out / "session.mcap", ["/instructor"])["/instructor"]
    # the first 30 Hz frame (captured at 0) arrives 0.2 s late, the default would be 0.05 s
    assert frames[0]["t"] == pytest.approx(0.2, abs=1e-6)


@pytest.mark.parametrize("args, message", [
    (["--sensor", "latncy_s=0.1"], "unknown sensor setting 'latncy_s' (did you mean 'latency_s'?)"),
    (["--sensor", "frame_drop=1.5"], "sensor setting 'frame_drop' is a probability in [0, 1], got '1.5'"),
    (["--sensor", "latency_s"], "expected KEY=VALUE such as latency_s=0.1, got 'latency_s'"),
])
def test_bad_sensor_settings_exit_2_with_the_reason(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--scenario", "smoke", "--out", str(tmp_path / "x"), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_malformed_detectors_file_is_located_and_nothing_runs(tmp_path, capsys):
    det = tmp_path / "bad.yaml"
    det.write_text("pointing:\n  treshold: 0.9\n")
    code = main(["run", "--scenario", "smoke", "--out", str(tmp_path / "x"), "--detectors", str(det)])
    assert code == 2
    err = capsys.readouterr().err
    assert f"{det}:2:3: unknown parameter 'pointing.treshold' (did you mean 'threshold'?)" in err
    assert "Traceback" not in err and not (tmp_path / "x").exists()


@pytest.mark.parametrize("flag, value, message", [
    ("--collision-torque", "1,2", "expected one number or 7 comma-separated numbers (Nm per joint), got 2"),
    ("--collision-torque", "0", "collision thresholds must be in (0, 100]"),
    ("--collision-force", "x", "expected one number or 6 comma-separated numbers"),
])
def test_bad_collision_thresholds_exit_2(tmp_path, capsys, flag, value, message):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--scenario", "smoke", "--out", str(tmp_path / "x"), flag, value])
    assert exc.value.code == 2 and message in capsys.readouterr().err
