"""``stargazer eval pointing FILE.csv`` / ``stargazer eval speech FILE.tsv``: score the shipped models.

::

    stargazer eval pointing stargazer/cues/data/hand_landmarks/pointing.csv
    {"precision": 0.998, "recall": 0.99, "f1": 0.994, "threshold": 0.85,
     "confusion": {"tp": ..., "fp": ..., "fn": ..., "tn": ...}, "rows": 4101}
    stargazer eval speech sentences.tsv        # header: label<TAB>sentence (family optional)
    {"classes": {"tight": {"precision": ..., "recall": ...}, ...}, "cpu_ms_p50": 15.1, "cpu_ms_p99": 19.0, ...}
    stargazer eval speech sentences.tsv --baseline old_head.npz   # + "baseline": the same figures for it

JSON goes to stdout.  A malformed file (missing column, bad label, non-numeric value,
wrong number of fields) prints ``file:line:col: message`` and exits 2.  ``--errors`` also
lists the misclassified rows.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="model", metavar="MODEL", required=True)
    p = sub.add_parser("pointing", help="pointing classifier on a landmark CSV (format of shared/data/hand_landmarks/pointing.csv)")
    p.add_argument("file", metavar="FILE.csv")
    p.add_argument("--threshold", type=float, help="confidence threshold (default: the model's operating threshold)")
    p.add_argument("--weights", metavar="PATH", help="weights to evaluate (default: the shipped model)")
    p.add_argument("--errors", action="store_true", help="list misclassified rows (CSV line numbers)")
    s = sub.add_parser("speech", help="speech-intent classifier on a TSV with columns label, sentence")
    s.add_argument("file", metavar="FILE.tsv")
    s.add_argument("--errors", action="store_true", help="list misclassified sentences")
    s.add_argument("--weights", metavar="PATH", help="intent head to evaluate (default: the shipped models/speech_head.npz)")
    s.add_argument("--baseline", metavar="PATH",
                   help="also score this head in the same run (e.g. the previous one: git show main:stargazer/cues/models/"
                        "speech_head.npz > old.npz), its encoder in eager mode as before the TorchScript trace")


def _eval_pointing(args) -> dict:
    from ..errors import UserError
    from .pointing import PointingClassifier, read_pointing_csv

    Xn, y = read_pointing_csv(args.file)
    clf = PointingClassifier.load(args.weights) if args.weights else PointingClassifier.load_default()
    thr = clf.threshold if args.threshold is None else args.threshold
    if not 0.0 <= thr <= 1.0:
        raise UserError(f"--threshold must be in [0, 1], got {thr}")
    t0 = time.perf_counter()
    p = clf.confidence_normalised(Xn)
    dt = time.perf_counter() - t0
    from .train_pointing import pr_at  # the scoring helper only; it imports no torch

    pred = p >= thr
    at = pr_at(p, y, thr)
    out = {"file": args.file, "rows": int(len(y)), "threshold": thr, "precision": at["precision"], "recall": at["recall"],
           "f1": at["f1"], "confusion": {k: at[k] for k in ("tp", "fp", "fn", "tn")}, "us_per_row": 1e6 * dt / len(y)}
    if args.errors:
        out["errors"] = [{"line": int(i) + 2, "label": int(y[i]), "confidence": float(p[i])}
                         for i in range(len(y)) if pred[i] != bool(y[i])]
    return out


def _score_speech(clf, rows, errors: bool) -> dict:
    import numpy as np

    from .speech import INTENTS, per_class_scores

    clf.classify("warm up")
    pred, lat, cpu = [], [], []
    for r in rows:
        t0, c0 = time.perf_counter(), time.process_time()
        pred.append(clf.classify(r.sentence))
        lat.append(1e3 * (time.perf_counter() - t0))
        cpu.append(1e3 * (time.process_time() - c0))
    truth = [r.label for r in rows]
    out = {"classes": per_class_scores(truth, pred), "min_confidence": clf.min_confidence,
           "accuracy": float(np.mean([a == b for a, b in zip(truth, pred)])),
           "median_latency_ms": float(np.median(lat)), "p95_latency_ms": float(np.percentile(lat, 95)),
           "cpu_ms_p50": float(np.median(cpu)), "cpu_ms_p99": float(np.percentile(cpu, 99)),
           "confusion": {t: {p: sum(1 for a, b in zip(truth, pred) if a == t and b == p) for p in INTENTS} for t in INTENTS}}
    if errors:
        out["errors"] = [{"line": r.line, "label": r.label, "predicted": p, "sentence": r.sentence}
                         for r, p in zip(rows, pred) if p != r.label]
    return out


def _eval_speech(args) -> dict:
    from ..errors import UserError
    from .speech import Embedder, IntentClassifier, read_speech_tsv

    rows = read_speech_tsv(args.file)          # validate before loading the model
    for path in (args.weights, args.baseline):
        if path is not None and not Path(path).is_file():
            raise UserError(f"no such intent head: {path}")
    clf = IntentClassifier.load(args.weights, Embedder.shared()) if args.weights else IntentClassifier.load_default()
    out = {"file": args.file, "sentences": len(rows), **_score_speech(clf, rows, args.errors)}
    if args.baseline:
        emb = clf._embedder()
        base = IntentClassifier.load(args.baseline, emb)
        trace, emb.TRACE = emb.TRACE, False
        try:
            out["baseline"] = {"weights": args.baseline, "encoder": "eager", **_score_speech(base, rows, args.errors)}
        finally:
            emb.TRACE = trace
    return out


def run(args: argparse.Namespace) -> int:
    out = _eval_pointing(args) if args.model == "pointing" else _eval_speech(args)
    json.dump(out, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0
