"""``stargazer eval pointing``: JSON figures on valid input, located errors (exit 2) on bad files."""

from __future__ import annotations

import json

import pytest

from stargazer.cues.train_pointing import DEFAULT_CSV
from stargazer.cli import main

CSV = DEFAULT_CSV  # bundled in the package (no ../shared at test time)
HEADER = "label," + ",".join(f"x{i},y{i}" for i in range(21))


def _row(label, value="0.5"):
    return ",".join([str(label)] + ["0", "0"] + [value] * 40)


def test_eval_pointing_on_dataset(capsys):
    assert main(["eval", "pointing", str(CSV)]) == 0
    out = json.loads(capsys.readouterr().out)
    c = out["confusion"]
    assert c["tp"] + c["fp"] + c["fn"] + c["tn"] == out["rows"] == 4101
    assert c["tp"] + c["fn"] == 1356
    assert out["precision"] == pytest.approx(c["tp"] / (c["tp"] + c["fp"]))
    assert out["recall"] == pytest.approx(c["tp"] / (c["tp"] + c["fn"]))
    p, r = out["precision"], out["recall"]
    assert out["f1"] == pytest.approx(2 * p * r / (p + r))
    assert p >= 0.97 and r >= 0.95


def test_eval_pointing_small_file_and_threshold(tmp_path, capsys):
    lines = CSV.read_text().splitlines()
    f = tmp_path / "few.csv"
    f.write_text("\n".join(lines[:21]) + "\n")
    assert main(["eval", "pointing", str(f), "--errors"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rows"] == 20
    assert main(["eval", "pointing", str(f), "--threshold", "0.0"]) == 0
    out0 = json.loads(capsys.readouterr().out)
    assert out0["recall"] == 1.0 and out0["confusion"]["fn"] == 0 and out0["confusion"]["tn"] == 0


@pytest.mark.parametrize("text, where, words", [
    ("label,x0,y0\n1,0,0\n", ":1:", "missing column"),
    (HEADER + "\n" + _row(1) + "\n" + _row(2) + "\n", ":3:", "label must be 0 or 1"),
    (HEADER + "\n" + _row(0, "abc") + "\n", ":2:", "is not a number"),
    (HEADER + "\n" + _row(0) + ",0.1\n", ":2:", "expected 43 fields, found 44"),
    (HEADER + "\n" + _row(0)[:-4] + "\n", ":2:", "expected 43 fields"),
    (HEADER + "\n" + _row(1, "nan") + "\n", ":2:", "not a finite number"),
    ("", ":1:", "empty file"),
    (HEADER + "\n", ":1:", "no data rows"),
    (HEADER + ",extra\n" + _row(0) + ",1\n", ":1:", "unexpected column 'extra'"),
])
def test_eval_pointing_malformed(tmp_path, capsys, text, where, words):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    assert main(["eval", "pointing", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}{where}" in err and words in err
    assert "Traceback" not in err


def test_eval_pointing_missing_file(tmp_path, capsys):
    assert main(["eval", "pointing", str(tmp_path / "nope.csv")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_train_pointing_command_on_a_subset(tmp_path, capsys):
    out = tmp_path / "w.npz"
    rc = main(["train", "pointing", "--csv", str(CSV), "--out", str(out), "--rows", "200", "--folds", "2",
               "--epochs", "2", "--no-clustered", "--json", str(tmp_path / "r.json")])
    assert rc == 0 and out.exists()
    cap = capsys.readouterr()
    report = json.loads(cap.out)
    assert report == json.loads((tmp_path / "r.json").read_text())
    assert report["folds"] == 2 and "shuffled" in report["cv"] and "clustered" not in report["cv"]
    assert "fold 2/2" in cap.err and "wrote" in cap.err
    # the written weights evaluate through the same command
    assert main(["eval", "pointing", str(CSV), "--weights", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["rows"] == 4101


def test_train_pointing_rejects_bad_options(capsys):
    assert main(["train", "pointing", "--folds", "1"]) == 2
    assert "--folds must be at least 2" in capsys.readouterr().err
