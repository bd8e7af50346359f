"""Speech intent on paraphrases (the issue's examples), hard negatives, and ``stargazer eval speech``."""

from __future__ import annotations

import json

import pytest

from stargazer.cli import main
from stargazer.cues.speech import INTENTS, IntentClassifier, per_class_scores, read_speech_tsv
from stargazer.cues.train_speech import DEFAULT_TEST_FILES
from stargazer.errors import UserError

ISSUE_EXAMPLES = [
    ("tight", "if you look closer..."),
    ("tight", "If you look closer, you can see the little gap"),
    ("tight", "pay more attention to how I..."),
    ("tight", "Pay more attention to how I wrap the tape"),
    ("high", "take a top-down perspective"),
    ("high", "look from above"),
    ("none", "close the lid"),
    ("none", "the top piece goes on last"),
]
PARAPHRASES = [
    ("tight", "let's zoom in on the resistor"),
    ("tight", "get in close so you can see my fingers"),
    ("tight", "watch very carefully where my thumb goes"),
    ("high", "let's see the whole board from overhead"),
    ("high", "a bird's eye view of the layout"),
    ("high", "show the table from directly above"),
]
# "top", "close", "look", "zoom", "high", "above", "overhead" in other senses
HARD_NEGATIVES = [
    "put it on top of the box",
    "close the gap between the bricks",
    "it looks good",
    "we'll look at that next week",
    "set the heat to high",
    "hang it above the sink",
    "the overhead light is too bright",
    "tighten the strap",
    "lift it up high",
    "we can talk about it on zoom tomorrow",
    # the brief's other senses, phrased unlike the training and blind sentences
    "please close the lid tightly after use",
    "the very top piece is the last one we attach",
    "have a look at the instructions after the show",
    "we zoom right past the dull sanding part",
    "above all else please be patient with the glue",
    "uh so the top brick goes on at the end",
]


@pytest.fixture(scope="module")
def clf():
    return IntentClassifier.load_default()


@pytest.mark.parametrize("label, sentence", ISSUE_EXAMPLES + PARAPHRASES)
def test_paraphrases(clf, label, sentence):
    assert clf.classify(sentence) == label


@pytest.mark.parametrize("sentence", HARD_NEGATIVES)
def test_hard_negatives_are_none(clf, sentence):
    assert clf.classify(sentence) == "none"


def test_case_punctuation_and_empty_text(clf):
    assert clf.classify("LOOK FROM ABOVE!") == "high"
    assert clf.classify("take a closer look at the brick") == clf.classify("Take a closer look at the brick.")
    assert clf.classify("") == "none" and clf.classify("   ") == "none" and clf.classify("...") == "none"
    p = clf.probabilities("look from above")
    assert set(p) == set(INTENTS) and abs(sum(p.values()) - 1) < 1e-9 and p["high"] > 0.9
    assert clf.classify_batch(["look from above", "", "close the lid"]) == ["high", "none", "none"]


def test_doubtful_sentences_fall_back_to_none(clf):
    # a cue is only returned above min_confidence; below it the shot must not change
    import numpy as np

    P = np.array([[0.45, 0.30, 0.25], [0.2, 0.7, 0.1], [0.1, 0.1, 0.8]])
    clf2 = IntentClassifier(clf.W, clf.b, clf.classes, min_confidence=0.5)
    assert clf2.labels_from_probabilities(P) == ["none", "high", "none"]


@pytest.mark.parametrize("name", ["final", "blind"])
def test_unseen_files_meet_targets(clf, name):
    """'final' and 'blind' were never used for any choice (see train_speech): both intents reach
    the issue's target, precision and recall >= 0.95, on each of them."""
    rows = read_speech_tsv(DEFAULT_TEST_FILES[name])
    sc = per_class_scores([r.label for r in rows], clf.classify_batch([r.sentence for r in rows]))
    for c in ("tight", "high"):
        assert sc[c]["precision"] >= 0.95 and sc[c]["recall"] >= 0.95, (name, c, sc[c])


def test_shipped_head_report_matches_the_files(clf):
    """The figures stored in the head (printed by the bench) are the ones the head gets now."""
    for name in ("final", "blind"):
        rows = read_speech_tsv(DEFAULT_TEST_FILES[name])
        sc = per_class_scores([r.label for r in rows], clf.classify_batch([r.sentence for r in rows]))
        for c in ("tight", "high"):
            assert clf.info[name][c]["precision"] == pytest.approx(sc[c]["precision"], abs=1e-9), (name, c)
            assert clf.info[name][c]["recall"] == pytest.approx(sc[c]["recall"], abs=1e-9), (name, c)
    fcv = clf.info["family_cv"]
    assert min(fcv[c][m] for c in ("tight", "high") for m in ("precision", "recall")) >= 0.89


def test_bench_table_is_readable():
    from stargazer.cues.mlbench import table

    lines = table({"title": "speech", "rows": [
        {"metric": "tight precision, x.tsv", "baseline": 0.9, "ours": 0.976, "note": "never used"},
        {"metric": "latency [ms]", "baseline": 2400.0, "ours": 9.5, "note": ""},
        {"metric": "missing", "baseline": None, "ours": 1, "note": ""}]})
    assert lines[0] == "speech" and "baseline" in lines[1] and "ours" in lines[1]
    assert "0.900" in lines[3] and "0.976" in lines[3] and "never used" in lines[3]
    assert "2400" in lines[4] and "9.500" in lines[4]
    assert " - " in lines[5]
    skipped = table({"title": "asr", "available": False, "reason": "espeak-ng not installed", "rows": []})
    assert "skipped: espeak-ng not installed" in skipped[-1]


def test_training_sentences_are_not_in_the_test_files():
    from stargazer.cues.speech import _clean

    def norm(s):
        return _clean(s).lower()

    train = {norm(r.sentence) for r in read_speech_tsv(DEFAULT_TEST_FILES["dev"].with_name("speech_train.tsv"))}
    for path in DEFAULT_TEST_FILES.values():
        for r in read_speech_tsv(path):
            assert norm(r.sentence) not in train, (path.name, r.line)


def test_eval_speech_command(tmp_path, capsys):
    f = tmp_path / "s.tsv"
    f.write_text("sentence\tlabel\n" + "\n".join(f"{s}\t{l}" for l, s in ISSUE_EXAMPLES) + "\n")
    assert main(["eval", "speech", str(f), "--errors"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sentences"] == len(ISSUE_EXAMPLES)
    for c in ("tight", "high", "none"):
        assert out["classes"][c]["precision"] == 1.0 and out["classes"][c]["recall"] == 1.0
    assert out["errors"] == [] and out["median_latency_ms"] > 0
    assert sum(sum(v.values()) for v in out["confusion"].values()) == len(ISSUE_EXAMPLES)


@pytest.mark.parametrize("text, where, words", [
    ("label\ttext\ntight\tzoom in\n", ":1:", "missing column 'sentence'"),
    ("label,sentence\ntight,zoom in\n", ":1:", "separated by tabs"),
    ("label\tsentence\ntight\tzoom in\nhihg\tlook from above\n", ":3:", "did you mean 'high'"),
    ("label\tsentence\ntight\tzoom in\textra\n", ":2:", "expected 2 tab-separated fields, found 3"),
    ("label\tsentence\nnone\t  \n", ":2:", "empty sentence"),
    ("", ":1:", "empty file"),
    ("label\tsentence\n", ":1:", "no data rows"),
])
def test_eval_speech_malformed(tmp_path, capsys, text, where, words):
    f = tmp_path / "bad.tsv"
    f.write_text(text)
    assert main(["eval", "speech", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}{where}" in err and words in err and "Traceback" not in err


def test_read_speech_tsv_raises_located_error(tmp_path):
    f = tmp_path / "x.tsv"
    f.write_text("label\tsentence\nwide\tshow everything\n")
    with pytest.raises(UserError) as e:
        read_speech_tsv(f)
    assert e.value.location.line == 2
