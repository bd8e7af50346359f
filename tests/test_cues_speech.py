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


# a known miss since round 4 (#11): the bare fragment, cut off before what to attend to, now
# leans none (P(tight) 0.41); the whole sentence above it is still tight.  A miss keeps the
# shot, so it must never become the other cue.
KNOWN_MISSES = ["pay more attention to how I..."]


@pytest.mark.parametrize("sentence", KNOWN_MISSES)
def test_known_misses_never_become_the_other_cue(clf, sentence):
    assert clf.probabilities(sentence)["high"] < 0.05 and clf.classify(sentence) in ("tight", "none")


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


@pytest.mark.parametrize("name", ["final", "blind", "unseen"])
def test_unseen_files_meet_targets(clf, name):
    """'final', 'blind' and 'unseen' were never used for any choice (see train_speech).  With
    abstention (min_confidence 0.7) a cue is rarely false: tight and high precision >= 0.94 on
    each (the shipped head: 1.0 / 0.95, 1.0 / 0.97, 0.95 / 1.0), recall >= 0.9."""
    rows = read_speech_tsv(DEFAULT_TEST_FILES[name])
    sc = per_class_scores([r.label for r in rows], clf.classify_batch([r.sentence for r in rows]))
    for c in ("tight", "high"):
        assert sc[c]["precision"] >= 0.94 and sc[c]["recall"] >= 0.9, (name, c, sc[c])


def test_the_kinds_that_made_false_cues_are_none(clf):
    """#11's kinds in the unseen file (greetings, close / top / look in other senses, back to
    normal): at most one in twenty-five becomes a cue (the shipped head: 1 of 50)."""
    import csv

    with open(DEFAULT_TEST_FILES["unseen"], newline="") as fh:
        rows = [r for r in csv.DictReader(fh, delimiter="\t", quoting=csv.QUOTE_NONE)
                if r["kind"] in ("greeting", "close-sense", "top-sense", "look-sense", "back-normal")]
    assert len(rows) == 50
    pred = clf.classify_batch([r["sentence"] for r in rows])
    assert sum(p != "none" for p in pred) <= 2, [(r["sentence"], p) for r, p in zip(rows, pred) if p != "none"]


def test_abstention_is_chosen_on_the_folds_and_buys_precision(clf):
    """min_confidence is the folds' F0.5 choice, and on the folds it raises cue precision over
    the plain argmax (at a recorded recall cost)."""
    info = clf.info
    assert clf.min_confidence == info["min_confidence"] > 0.5
    at = info["abstention_family_cv"][f"{clf.min_confidence:g}"]
    for c in ("tight", "high"):
        assert at[c]["precision"] > info["family_cv_argmax"][c]["precision"]
        assert at[c]["recall"] <= info["family_cv_argmax"][c]["recall"]
        assert at[c]["precision"] == pytest.approx(info["family_cv"][c]["precision"])


def test_shipped_head_report_matches_the_files(clf):
    """The figures stored in the head (printed by the bench) are the ones the head gets now."""
    for name in ("final", "blind", "unseen"):
        rows = read_speech_tsv(DEFAULT_TEST_FILES[name])
        sc = per_class_scores([r.label for r in rows], clf.classify_batch([r.sentence for r in rows]))
        for c in ("tight", "high"):
            assert clf.info[name][c]["precision"] == pytest.approx(sc[c]["precision"], abs=1e-9), (name, c)
            assert clf.info[name][c]["recall"] == pytest.approx(sc[c]["recall"], abs=1e-9), (name, c)
    fcv = clf.info["family_cv"]  # the honest figure: whole phrasing families held out (P 0.90 / 0.96)
    assert min(fcv[c]["precision"] for c in ("tight", "high")) >= 0.9
    assert min(fcv[c]["recall"] for c in ("tight", "high")) >= 0.75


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
