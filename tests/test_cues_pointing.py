"""Pointing classifier: shipped weights on the dataset, symmetry, invariances, reproducible training."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from stargazer.cues.train_pointing import DEFAULT_CSV
from stargazer.cues.pointing import PointingClassifier, mirror, normalise, read_pointing_csv

CSV = DEFAULT_CSV  # bundled in the package (no ../shared at test time)


@pytest.fixture(scope="module")
def data():
    return read_pointing_csv(CSV)


@pytest.fixture(scope="module")
def clf():
    return PointingClassifier.load_default()


def test_shipped_weights_meet_target_on_dataset(clf, data):
    Xn, y = data
    pred = clf.confidence_normalised(Xn) >= clf.threshold
    tp = (pred & (y == 1)).sum()
    assert tp / pred.sum() >= 0.97
    assert tp / (y == 1).sum() >= 0.95


def test_stored_cross_validation_meets_target(clf):
    cv = clf.info["cv"]["shuffled"]["at_threshold"]
    assert cv["precision"] >= 0.97 and cv["recall"] >= 0.95
    assert clf.info["rows"] == 4101 + clf.info["extra"]["hard_cases.csv"] == 4101 + 1100
    assert 0.5 <= clf.threshold <= 0.99
    # the real landmarks alone, out of fold, still meet the targets beside the hard negatives
    real = clf.info["cv_extra"]["shuffled"]["pointing.csv"]
    assert real["precision"] >= 0.97 and real["recall"] >= 0.95


def test_working_hands_with_the_index_out_are_not_pointing(clf):
    """#14's hard negatives, freshly drawn (another seed than the training file's): the index out,
    another finger at most half curled.  The classifier before them called 40 % of such hands
    pointing (false object shots for up to 2.2 s in hmd, skateboard, corners)."""
    from stargazer.cues.hard_cases import hard_negatives

    p = clf.confidence_batch(hard_negatives(300, seed=1))
    assert (p >= clf.threshold).mean() <= 0.05
    # and points whose other fingers are curled only just past the definition's 0.6 stay points
    p = clf.confidence_batch(hard_negatives(200, seed=2, pointing=True))
    assert (p >= clf.threshold).mean() >= 0.9


def test_pixels_are_normalised_like_the_dataset(clf, data):
    Xn, _ = data
    rng = np.random.default_rng(1)
    idx = rng.choice(len(Xn), 200, replace=False)
    # any pixel offset and scale gives the same confidence as the normalised row
    px = Xn[idx] * rng.uniform(50, 400, (200, 1, 1)) + rng.uniform(100, 900, (200, 1, 2))
    np.testing.assert_allclose(clf.confidence_batch(px), clf.confidence_normalised(Xn[idx]), atol=1e-9)
    np.testing.assert_allclose(clf.confidence_batch(px.reshape(200, 42)), clf.confidence_batch(px), atol=1e-12)
    assert clf.confidence(px[0]) == pytest.approx(clf.confidence_batch(px[:1])[0])


def test_left_and_right_hands_are_symmetric(clf, data):
    Xn, y = data
    # a left hand is the mirror image of a right hand: identical confidence, both ways
    c = clf.confidence_normalised(Xn)
    cm = clf.confidence_normalised(mirror(Xn))
    np.testing.assert_allclose(c, cm, atol=1e-12)
    # and mirroring in pixel space (x -> image width - x) changes nothing either
    px = Xn * 200 + 640
    px_m = px.copy()
    px_m[..., 0] = 1280 - px_m[..., 0]
    np.testing.assert_allclose(clf.confidence_batch(px), clf.confidence_batch(px_m), atol=1e-12)


def test_small_rotations_keep_the_decision(clf, data):
    Xn, y = data
    for deg in (-20, 20):
        a = np.radians(deg)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        p = clf.confidence_batch(Xn @ R.T) >= clf.threshold
        assert (p == (y == 1)).mean() >= 0.97, deg


def test_degenerate_input_is_not_pointing(clf):
    assert clf.confidence(np.zeros((21, 2))) == 0.0
    bad = np.ones((21, 2))
    bad[3, 1] = np.nan
    assert clf.confidence(bad) == 0.0
    assert not clf.is_pointing(np.full((21, 2), np.inf))


def test_inference_needs_no_torch_or_training_code():
    code = ("import sys, numpy as np\n"
            "from stargazer.cues.pointing import PointingClassifier\n"
            "c = PointingClassifier.load_default().confidence(np.random.default_rng(0).random((21, 2)) * 300)\n"
            "assert 0.0 <= c <= 1.0\n"
            "bad = [m for m in ('torch', 'stargazer.cues.train_pointing') if m in sys.modules]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_training_is_reproducible_on_a_subset(tmp_path, data):
    pytest.importorskip("torch")
    from stargazer.cues.train_pointing import fit, train_pointing

    kw = dict(folds=2, seed=3, clustered=False, progress=None, rows=300, epochs=15, batch=32, extra=())
    r1 = train_pointing(CSV, tmp_path / "a.npz", **kw)
    r2 = train_pointing(CSV, tmp_path / "b.npz", **kw)
    a, b = PointingClassifier.load(tmp_path / "a.npz"), PointingClassifier.load(tmp_path / "b.npz")
    for (Wa, ba), (Wb, bb) in zip(a.layers, b.layers):
        np.testing.assert_array_equal(Wa, Wb)
        np.testing.assert_array_equal(ba, bb)
    assert r1["cv"] == r2["cv"]
    assert 295 <= r1["rows"] <= 300                       # stratified subset
    assert abs(r1["pointing_rows"] / r1["rows"] - 1356 / 4101) < 0.01
    cv = r1["cv"]["shuffled"]["at_threshold"]
    assert cv["tp"] + cv["fn"] == r1["pointing_rows"]
    assert a.info["threshold_reason"] and a.threshold == r1["threshold"]
    # even a short run on 300 rows separates the classes on the whole dataset
    Xn, y = data
    c = a.confidence_normalised(Xn)
    assert c[y == 1].mean() - c[y == 0].mean() > 0.3
    # the seed matters: another seed gives other weights
    w3 = fit(Xn[:120], y[:120], seed=3, epochs=1).layers[0][0]
    w4 = fit(Xn[:120], y[:120], seed=4, epochs=1).layers[0][0]
    assert not np.array_equal(w3, w4)


def test_normalise_matches_dataset_definition():
    rng = np.random.default_rng(0)
    px = rng.uniform(0, 1000, (21, 2))
    n = normalise(px)
    assert np.allclose(n[0], 0)
    assert np.abs(n).max() == pytest.approx(1.0)
    rel = px - px[0]
    np.testing.assert_allclose(n, rel / np.abs(rel).max())
