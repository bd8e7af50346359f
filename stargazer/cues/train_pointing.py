"""Train the pointing classifier (torch) and pick its operating threshold by cross-validation.

::

    from stargazer.cues.train_pointing import train_pointing
    report = train_pointing(csv_path, out_path, folds=5, seed=0)
    report["cv"]["shuffled"]["at_threshold"]    # {"precision": ..., "recall": ..., ...}

Folds.  The CSV has no subject or recording ids, and its rows are shuffled video frames, so
near-identical frames of one recording sit in different rows.  The reported figures therefore
come from two schemes: **stratified shuffled K-fold** (the usual estimate, optimistic when
near-duplicates straddle folds) and **clustered K-fold**: rows are k-means-clustered in
landmark space (per class) and whole clusters are held out, so a fold never sees
near-duplicates of its test frames: a stricter, pessimistic proxy for unseen hands.

Threshold.  The paper's 0.85 is kept if the out-of-fold predictions at 0.85 reach the targets
(precision >= 0.97, recall >= 0.95); otherwise the threshold with the best recall among those
whose precision >= 0.97 is used.  The choice and the figures go into the weights' ``info``.

Training is deterministic: fixed seeds, one torch thread, ``torch.use_deterministic_algorithms``.
Augmentation: random in-plane rotations (+-30 deg), left/right mirroring and 1 % landmark
jitter, each re-normalised like the dataset.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from .pointing import N_FEATURES, DEFAULT_WEIGHTS, PointingClassifier, features, mirror, normalise

#: 4,101 real MediaPipe hand-landmark samples (Apache-2.0 public gesture data; licence beside it)
DEFAULT_CSV = Path(__file__).resolve().parent / "data" / "hand_landmarks" / "pointing.csv"
#: hard cases (issue #14): 800 working hands with the index out and another finger less than half
#: curled (not pointing), 300 loosely curled points, from the parametric hand seen by the gesture webcam (:mod:`stargazer.cues.hard_cases`)
HARD_CASES_CSV = DEFAULT_CSV.with_name("hard_cases.csv")
TARGET_PRECISION = 0.97
TARGET_RECALL = 0.95
PAPER_THRESHOLD = 0.85


def augment(Xn: np.ndarray, rng: np.random.Generator, max_deg: float = 30.0, jitter: float = 0.01) -> np.ndarray:
    """Random rotation, mirror and jitter of (N, 21, 2) normalised landmarks, re-normalised."""
    n = len(Xn)
    a = np.radians(rng.uniform(-max_deg, max_deg, n))
    c, s = np.cos(a), np.sin(a)
    R = np.stack([np.stack([c, -s], 1), np.stack([s, c], 1)], 1)          # (n, 2, 2)
    X = np.einsum("nij,nkj->nki", R, Xn)
    flip = rng.random(n) < 0.5
    X[flip] = mirror(X[flip])
    X = X + rng.normal(0.0, jitter, X.shape)
    return normalise(X)


def _model(hidden: tuple[int, ...], dropout: float):
    import torch.nn as nn

    layers: list = []
    width = N_FEATURES
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU(), nn.Dropout(dropout)]
        width = h
    layers.append(nn.Linear(width, 1))
    return nn.Sequential(*layers)


def fit(Xn: np.ndarray, y: np.ndarray, *, seed: int = 0, epochs: int = 80, hidden: tuple[int, ...] = (16, 8),
        dropout: float = 0.2, lr: float = 3e-3, batch: int = 128, weight_decay: float = 1e-4,
        threshold: float = PAPER_THRESHOLD) -> PointingClassifier:
    """Train one classifier on normalised landmarks ``Xn`` (N, 21, 2) and labels ``y`` (0/1)."""
    import torch

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    prev_det = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        F0 = features(Xn)
        mean = F0.mean(axis=0)
        std = F0.std(axis=0) + 1e-6
        model = _model(hidden, dropout).double()
        opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=weight_decay)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)
        pos_weight = torch.tensor((y == 0).sum() / max((y == 1).sum(), 1), dtype=torch.float64)
        loss_fn = torch.nn.BCEWithLogitsLoss(pos_weight=pos_weight)
        yt = torch.tensor(y, dtype=torch.float64)
        gen = torch.Generator().manual_seed(seed)
        model.train()
        for _ in range(epochs):
            F = (features(augment(Xn, rng)) - mean) / std
            Ft = torch.tensor(F, dtype=torch.float64)
            order = torch.randperm(len(Ft), generator=gen)
            for i in range(0, len(order), batch):
                idx = order[i:i + batch]
                opt.zero_grad()
                loss = loss_fn(model(Ft[idx])[:, 0], yt[idx])
                loss.backward()
                opt.step()
            sched.step()
        linears = [m for m in model if isinstance(m, torch.nn.Linear)]
        layers = [(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy()) for m in linears]
    finally:
        torch.use_deterministic_algorithms(prev_det)
        torch.set_num_threads(prev_threads)
    return PointingClassifier(layers, mean, std, threshold,
                              {"hidden": list(hidden), "dropout": dropout, "epochs": epochs, "seed": seed})


def stratified_folds(y: np.ndarray, k: int, seed: int) -> np.ndarray:
    """Fold index per row: shuffled, with each class spread evenly over the folds."""
    rng = np.random.default_rng(seed)
    fold = np.empty(len(y), dtype=int)
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        rng.shuffle(idx)
        fold[idx] = np.arange(len(idx)) % k
    return fold


def clustered_folds(Xn: np.ndarray, y: np.ndarray, k: int, seed: int, clusters_per_class: int = 40) -> np.ndarray:
    """Fold index per row: k-means clusters (per class) in landmark space, whole clusters per fold."""
    from scipy.cluster.vq import kmeans2

    rng = np.random.default_rng(seed)
    fold = np.empty(len(y), dtype=int)
    for c in np.unique(y):
        idx = np.flatnonzero(y == c)
        P = Xn[idx].reshape(len(idx), -1)
        _, lab = kmeans2(P, min(clusters_per_class, len(idx)), minit="++", seed=int(rng.integers(1 << 31)))
        ids = np.unique(lab)
        sizes = np.array([(lab == i).sum() for i in ids])
        # greedy: biggest cluster into the currently smallest fold
        load = np.zeros(k)
        for j in np.argsort(-sizes):
            f = int(np.argmin(load))
            fold[idx[lab == ids[j]]] = f
            load[f] += sizes[j]
    return fold


def pr_at(p: np.ndarray, y: np.ndarray, threshold: float) -> dict:
    pred = p >= threshold
    tp = int((pred & (y == 1)).sum())
    fp = int((pred & (y == 0)).sum())
    fn = int((~pred & (y == 1)).sum())
    tn = int((~pred & (y == 0)).sum())
    precision = tp / (tp + fp) if tp + fp else 1.0
    recall = tp / (tp + fn) if tp + fn else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"threshold": float(threshold), "precision": precision, "recall": recall, "f1": f1,
            "tp": tp, "fp": fp, "fn": fn, "tn": tn}


def choose_threshold(p: np.ndarray, y: np.ndarray) -> tuple[float, str]:
    at = pr_at(p, y, PAPER_THRESHOLD)
    if at["precision"] >= TARGET_PRECISION and at["recall"] >= TARGET_RECALL:
        return PAPER_THRESHOLD, "paper's 0.85 meets both targets on out-of-fold predictions"
    grid = np.round(np.arange(0.30, 0.996, 0.01), 2)
    ok = [(pr_at(p, y, t)["recall"], t) for t in grid if pr_at(p, y, t)["precision"] >= TARGET_PRECISION]
    if not ok:
        return PAPER_THRESHOLD, "no threshold reaches precision 0.97; kept the paper's 0.85"
    best = max(ok)[1]
    return float(best), f"0.85 misses a target; {best:.2f} has the best recall with precision >= 0.97"


def cross_validate(Xn: np.ndarray, y: np.ndarray, fold: np.ndarray, progress: Callable[[str], None] | None = None,
                   **fit_kw) -> np.ndarray:
    """Out-of-fold P(pointing) for every row."""
    p = np.zeros(len(y))
    k = int(fold.max()) + 1
    for f in range(k):
        t0 = time.perf_counter()
        test = fold == f
        clf = fit(Xn[~test], y[~test], **fit_kw)
        p[test] = clf.confidence_normalised(Xn[test])
        if progress:
            progress(f"  fold {f + 1}/{k}: {test.sum()} rows, {time.perf_counter() - t0:.1f} s")
    return p


def train_pointing(csv_path: str | Path = DEFAULT_CSV, out_path: str | Path | None = DEFAULT_WEIGHTS, *, folds: int = 5,
                   seed: int = 0, clustered: bool = True, progress: Callable[[str], None] | None = print,
                   rows: int | None = None, extra: tuple[str | Path, ...] = (HARD_CASES_CSV,), **fit_kw) -> dict:
    """Cross-validate, choose the threshold, train on all rows and (if ``out_path``) save.

    ``extra``: more labelled CSVs trained on beside ``csv_path`` (by default the hard cases),
    in the same folds; the report gives each one's out-of-fold figures too (``cv_extra``).
    Returns a report dict (also stored as the weights' ``info``).  ``rows`` trains on a
    stratified subset of ``csv_path`` (tests use it to stay fast).
    """
    from .pointing import read_pointing_csv

    Xn, y = read_pointing_csv(csv_path)
    if rows is not None and rows < len(y):
        keep = np.sort(np.concatenate([
            np.random.default_rng(seed).permutation(np.flatnonzero(y == c))[: max(1, int(rows * (y == c).mean()))]
            for c in (0, 1)]))
        Xn, y = Xn[keep], y[keep]
    source = np.zeros(len(y), dtype=int)  # 0: csv_path, k: extra[k - 1]
    for k, path in enumerate(extra, 1):
        Xe, ye = read_pointing_csv(path)
        if rows is not None:
            Xe, ye = Xe[: max(1, rows // 5)], ye[: max(1, rows // 5)]
        Xn, y, source = np.concatenate([Xn, Xe]), np.concatenate([y, ye]), np.concatenate([source, np.full(len(ye), k)])
    report: dict = {"rows": int(len(y)), "pointing_rows": int(y.sum()), "folds": folds, "seed": seed, "cv": {},
                    "extra": {Path(p).name: int((source == k).sum()) for k, p in enumerate(extra, 1)}}
    schemes = [("shuffled", stratified_folds(y, folds, seed))]
    if clustered:
        schemes.append(("clustered", clustered_folds(Xn, y, folds, seed)))
    oof = {}
    for name, fold in schemes:
        if progress:
            progress(f"{name} {folds}-fold cross-validation")
        oof[name] = cross_validate(Xn, y, fold, progress, seed=seed, **fit_kw)
    threshold, why = choose_threshold(oof["shuffled"], y)
    for name, p in oof.items():
        report["cv"][name] = {"at_threshold": pr_at(p, y, threshold), "at_0.85": pr_at(p, y, PAPER_THRESHOLD)}
        if extra:  # the bundled data alone, and each extra file, out of fold
            report.setdefault("cv_extra", {})[name] = {
                Path(csv_path).name: pr_at(p[source == 0], y[source == 0], threshold),
                **{Path(e).name: pr_at(p[source == k], y[source == k], threshold) for k, e in enumerate(extra, 1)}}
    report["threshold"] = threshold
    report["threshold_reason"] = why
    if progress:
        progress("training on all rows")
    clf = fit(Xn, y, seed=seed, threshold=threshold, **fit_kw)
    clf.info.update(report)
    report["train"] = pr_at(clf.confidence_normalised(Xn), y, threshold)
    clf.info["train"] = report["train"]
    if out_path is not None:
        clf.save(out_path)
        report["weights"] = str(out_path)
        report["weights_bytes"] = Path(out_path).stat().st_size
    return report
