"""Speech intent on paraphrases (the issue's examples), hard negatives, and ``stargazer eval speech``."""

from __future__ import annotations

import json

import numpy as np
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


# floors per file for (tight P, tight R, high P, high R), one or two sentences below what the
# shipped model gets (round 6: final 1.0/1.0 1.0/1.0, blind 0.976/1.0 0.976/1.0, unseen 0.95/0.95
# 1.0/1.0, fresh 0.935/0.86 1.0/0.98); the round-5 head got blind 0.974/0.95 0.975/0.975, unseen
# 0.946/0.875 1.0/1.0, fresh 0.952/0.80 1.0/0.98; the head before round 5 0.947/0.90 1.0/0.975 on
# unseen and 0.930/0.80 1.0/0.94 on fresh
FLOORS = {"final": (0.94, 0.9, 0.94, 0.95), "blind": (0.94, 0.95, 0.95, 0.95),
          "unseen": (0.92, 0.9, 0.95, 0.95), "fresh": (0.92, 0.82, 0.95, 0.96)}


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_unseen_files_meet_targets(clf, name):
    """'final', 'blind', 'unseen' and 'fresh' were never used for any choice (see train_speech).
    With abstention a cue is rarely false; what it costs is tight recall."""
    rows = read_speech_tsv(DEFAULT_TEST_FILES[name])
    sc = per_class_scores([r.label for r in rows], clf.classify_batch([r.sentence for r in rows]))
    tp, tr, hp, hr = FLOORS[name]
    assert sc["tight"]["precision"] >= tp and sc["tight"]["recall"] >= tr, (name, sc["tight"])
    assert sc["high"]["precision"] >= hp and sc["high"]["recall"] >= hr, (name, sc["high"])


@pytest.mark.parametrize("name, most", [("unseen", 2), ("fresh", 2)])
def test_the_kinds_that_made_false_cues_are_none(clf, name, most):
    """#11's kinds (greetings, close / top / look in other senses, back to normal), 50 in each
    file: at most `most` become a cue (the shipped model, round 6: 1 and 2; round 5: 1 and 1; before
    round 5: 1 and 2)."""
    import csv

    with open(DEFAULT_TEST_FILES[name], newline="") as fh:
        rows = [r for r in csv.DictReader(fh, delimiter="\t", quoting=csv.QUOTE_NONE)
                if r["kind"] in ("greeting", "close-sense", "top-sense", "look-sense", "back-normal")]
    assert len(rows) == 50
    pred = clf.classify_batch([r["sentence"] for r in rows])
    assert sum(p != "none" for p in pred) <= most, [(r["sentence"], p) for r, p in zip(rows, pred) if p != "none"]


def test_abstention_is_chosen_on_the_folds_and_buys_precision(clf):
    """min_confidence is the folds' F0.5 choice, and on the folds it raises cue precision over
    the plain argmax (at a recorded recall cost)."""
    from stargazer.cues.train_speech import CONFIDENCE_GRID, PRECISION_TARGET

    info = clf.info
    assert clf.min_confidence == info["min_confidence"] > 0.5
    assert clf.thresholds == info["thresholds"]
    table = info["abstention_family_cv"]
    for c in ("tight", "high"):
        floor = clf.thresholds.get(c, clf.min_confidence)
        at = table[f"{floor:g}"]
        argmax = info["family_cv_argmax"][c]
        if floor > CONFIDENCE_GRID[0]:
            assert at[c]["precision"] > argmax["precision"]
        else:   # answered without abstention only when the plain argmax already keeps the target
            assert argmax["precision"] >= PRECISION_TARGET and at[c] == argmax
        assert at[c]["recall"] <= argmax["recall"]
        assert at[c]["precision"] == pytest.approx(info["family_cv"][c]["precision"])
        assert at[c]["recall"] == pytest.approx(info["family_cv"][c]["recall"])
        # a floor below min_confidence keeps the target precision, and the next one down would not
        assert floor <= clf.min_confidence
        if floor < clf.min_confidence:
            assert at[c]["precision"] >= PRECISION_TARGET
        lower = [g for g in CONFIDENCE_GRID if g < floor]
        if lower:
            assert table[f"{max(lower):g}"][c]["precision"] < PRECISION_TARGET or floor == clf.min_confidence


def test_shipped_head_report_matches_the_files(clf):
    """The figures stored in the head (printed by the bench) are the ones the head gets now."""
    for name in ("final", "blind", "unseen", "fresh"):
        rows = read_speech_tsv(DEFAULT_TEST_FILES[name])
        sc = per_class_scores([r.label for r in rows], clf.classify_batch([r.sentence for r in rows]))
        for c in ("tight", "high"):
            assert clf.info[name][c]["precision"] == pytest.approx(sc[c]["precision"], abs=1e-9), (name, c)
            assert clf.info[name][c]["recall"] == pytest.approx(sc[c]["recall"], abs=1e-9), (name, c)
    # the honest figure: whole phrasing families held out (round 6: tight P 0.938 R 0.855 at 0.55,
    # high 0.970 / 0.970 at 0.34; round 5 on its 188 families: tight 0.947 / 0.799, high 0.962 / 0.933)
    fcv = clf.info["family_cv"]
    assert fcv["tight"]["precision"] >= 0.93 and fcv["high"]["precision"] >= 0.95
    assert fcv["tight"]["recall"] >= 0.84 and fcv["high"]["recall"] >= 0.95
    # the mixed model beats the embedding head alone (chosen by the same rule) on the same folds:
    # more recall (0.813 -> 0.855, 0.907 -> 0.949) at about the same precision (0.915 -> 0.938,
    # 0.983 -> 0.982), both at the shared F0.5 rule's floor; the per-intent floors then trade some back
    emb = clf.info["family_cv_embedding_only"]
    same_rule = clf.info["abstention_family_cv"][f"{clf.min_confidence:g}"]
    for c in ("tight", "high"):
        assert same_rule[c]["recall"] >= emb[c]["recall"] + 0.03 and same_rule[c]["precision"] >= emb[c]["precision"] - 0.005
        assert fcv[c]["recall"] >= same_rule[c]["recall"]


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


def test_char_ngrams():
    from stargazer.cues.speech import CharNgrams

    g = CharNgrams.grams("Zoom in!")
    # per word, padded, 2..5 characters; a word shorter than 5 counts once whole (as sklearn's char_wb)
    assert g == {" z": 1, "zo": 1, "oo": 1, "om": 1, "m ": 1, " zo": 1, "zoo": 1, "oom": 1, "om ": 1,
                 " zoo": 1, "zoom": 1, "oom ": 1, " zoom": 1, "zoom ": 1,
                 " i": 1, "in": 1, "n ": 1, " in": 1, "in ": 1, " in ": 1}
    assert CharNgrams.grams("a a")[" a "] == 2
    ng = CharNgrams.fit(["zoom in", "zoom out", "close the lid"], min_df=2)
    assert set(ng.vocab) <= set(CharNgrams.grams("zoom in")) and " zoom" in ng.vocab and "lid" not in ng.vocab
    X = ng.transform(["zoom in on it", "the lid", ""])
    assert X.shape == (3, len(ng.vocab))
    assert abs(np.sqrt(X[0].multiply(X[0]).sum()) - 1) < 1e-12 and X[1].nnz == 0 and X[2].nnz == 0


def test_mixed_heads_save_and_load(clf, tmp_path):
    """The shipped model mixes both heads, and a saved copy gives the same probabilities."""
    assert clf.ngrams is not None and 0 < clf.mix < 1 and clf.mix == clf.info["mix"]
    path = tmp_path / "head.npz"
    clf.save(path)
    back = IntentClassifier.load(path, clf.embedder)
    texts = ["take a closer look at the gear", "close the lid", "look from above"]
    assert np.allclose(back.probabilities_batch(texts), clf.probabilities_batch(texts), atol=1e-6)
    P_emb = clf.probabilities_from_embeddings(clf.embedder.features(texts))
    P_ng = clf.probabilities_from_ngrams(texts)
    assert np.allclose(clf.probabilities_batch(texts), (1 - clf.mix) * P_emb + clf.mix * P_ng)
    # an embedding-only head (the format before #11's round 5) still loads and runs
    IntentClassifier(clf.W, clf.b, clf.classes, clf.min_confidence).save(tmp_path / "old.npz")
    old = IntentClassifier.load(tmp_path / "old.npz", clf.embedder)
    assert old.ngrams is None and old.mix == 0.0
    assert np.allclose(old.probabilities_batch(texts), P_emb)


def test_traced_encoder_matches_eager(clf):
    emb = clf.embedder
    assert emb._traced() is not None
    texts = ["uh so can we zoom in on the little spring", "top down please"]
    traced = np.stack([emb.features([t])[0] for t in texts])
    emb.TRACE = False
    try:
        eager = np.stack([emb.features([t])[0] for t in texts])
    finally:
        emb.TRACE = True
    assert np.abs(traced - eager).max() < 1e-5
    assert np.abs(emb.features(texts) - eager).max() < 1e-5     # batches run eagerly


def test_eval_speech_baseline_column(clf, tmp_path, capsys):
    f = tmp_path / "s.tsv"
    f.write_text("label\tsentence\n" + "\n".join(f"{l}\t{s}" for l, s in ISSUE_EXAMPLES) + "\n")
    old = tmp_path / "old.npz"
    IntentClassifier(clf.W, clf.b, clf.classes, clf.min_confidence).save(old)   # the embedding head alone
    assert main(["eval", "speech", str(f), "--baseline", str(old)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["baseline"]["encoder"] == "eager" and out["baseline"]["weights"] == str(old)
    for side in (out, out["baseline"]):
        assert side["cpu_ms_p99"] >= side["cpu_ms_p50"] > 0
        assert sum(sum(v.values()) for v in side["confusion"].values()) == len(ISSUE_EXAMPLES)
    assert main(["eval", "speech", str(f), "--baseline", str(tmp_path / "missing.npz")]) == 2
    assert "no such intent head" in capsys.readouterr().err


def test_family_errors_group_the_fold_misses_by_family():
    """What `train speech` prints to choose new training families: misses per (label, family),
    the family lost most completely first (then the most sentences lost), with examples of what
    it became."""
    from stargazer.cues.speech import LabelledSentence
    from stargazer.cues.train_speech import family_errors

    rows = [LabelledSentence("tight", "a macro shot of the gear", 2, "macro"),
            LabelledSentence("tight", "macro on the pin", 3, "macro"),
            LabelledSentence("tight", "zoom in on the pin", 4, "zoom-in"),
            LabelledSentence("tight", "zoom into the gear", 5, "zoom-in"),
            LabelledSentence("none", "close the lid", 6, "close-sense"),
            LabelledSentence("high", "look from above", 7, "from-above")]
    pred = ["none", "none", "tight", "none", "tight", "high"]
    out = family_errors(rows, pred, examples=1)
    assert [(e["label"], e["family"], e["wrong"], e["sentences"]) for e in out] == [
        ("tight", "macro", 2, 2), ("none", "close-sense", 1, 1), ("tight", "zoom-in", 1, 2)]
    assert out[0]["predicted"] == {"none": 2} and out[1]["predicted"] == {"tight": 1}
    assert out[0]["examples"] == [{"sentence": "a macro shot of the gear", "predicted": "none"}]
    assert family_errors(rows, [r.label for r in rows]) == []


def test_nested_family_cv_holds_the_choice_out_too():
    """`family_cv` chooses the floors on the folds it reports; `family_cv_nested` chooses them
    without the fold it scores.  Fold 0 alone has none sentences that look tight at 0.6: chosen on
    all folds, the floor rises above them (tight precision 1); chosen on folds 1 and 2 (where
    every floor is perfect) it stays low, so fold 0's false tights count against the nested figure."""
    from stargazer.cues.train_speech import _choose, nested_family_cv

    labels, fold, P = [], [], []
    for f in range(3):
        for lab, k in (("tight", 0), ("high", 1), ("none", 2)):
            for _ in range(4):
                labels.append(lab), fold.append(f), P.append(np.eye(3)[k] * 0.8 + 0.1 * (1 - np.eye(3)[k]))
    for _ in range(2):
        labels.append("none"), fold.append(0), P.append(np.array([0.6, 0.1, 0.3]))
    P, fold = np.array(P), np.array(fold)
    (_, _, _, _, conf, scores, _), _, thr = _choose({1e-5: P}, {3e-5: P}, labels)
    assert scores["tight"]["precision"] == 1.0 and conf > 0.6 and "tight" not in thr
    out = nested_family_cv({1e-5: P}, {3e-5: P}, labels, fold)
    first = out["choices"][0]
    assert first["fold"] == 0 and min(first["min_confidence"], first["thresholds"].get("tight", 1)) < 0.6
    assert out["tight"]["precision"] == pytest.approx(12 / 14) and out["tight"]["recall"] == 1.0
    assert out["none"]["recall"] == pytest.approx(12 / 14)
