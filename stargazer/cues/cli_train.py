"""``stargazer train pointing|speech``: rebuild the shipped cue models, reproducibly.

::

    stargazer train pointing                  # CV report, writes stargazer/cues/models/pointing.npz
    stargazer train pointing --folds 10 --out /tmp/pointing.npz
    stargazer train speech                    # held-out report, writes models/speech_head.npz

Both print progress, then the cross-validated / held-out figures as JSON on stdout
(``--json PATH`` also writes them to a file).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="model", metavar="MODEL", required=True)
    p = sub.add_parser("pointing", help="train the pointing classifier (torch MLP on hand landmarks)")
    p.add_argument("--csv", metavar="FILE", help="landmark CSV (default: the bundled stargazer/cues/data/hand_landmarks/pointing.csv)")
    p.add_argument("--out", metavar="PATH", help="weights to write (default: the shipped stargazer/cues/models/pointing.npz)")
    p.add_argument("--folds", type=int, default=5, help="cross-validation folds (default 5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=80)
    p.add_argument("--no-clustered", action="store_true", help="skip the stricter clustered-fold estimate")
    p.add_argument("--rows", type=int, metavar="N", help="train on a stratified subset of N rows (quick checks)")
    p.add_argument("--no-hard-cases", action="store_true",
                   help="train on --csv alone, without the bundled hard cases (hard_cases.csv)")
    p.add_argument("--json", metavar="PATH", help="also write the report as JSON")
    s = sub.add_parser("speech", help="train the speech-intent head on sentence embeddings")
    s.add_argument("--data", metavar="TSV", help="training sentences (default: stargazer/cues/models/speech_train.tsv)")
    s.add_argument("--out", metavar="PATH", help="head weights to write (default: the shipped models/speech_head.npz)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--json", metavar="PATH", help="also write the report as JSON")


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from ..errors import UserError

    if args.model == "pointing":
        from .train_pointing import DEFAULT_CSV, HARD_CASES_CSV, train_pointing
        from .pointing import DEFAULT_WEIGHTS

        if args.folds < 2:
            raise UserError(f"--folds must be at least 2, got {args.folds}")
        if args.rows is not None and args.rows < 10 * args.folds:
            raise UserError(f"--rows must be at least {10 * args.folds} for {args.folds} folds, got {args.rows}")
        if args.epochs < 1:
            raise UserError(f"--epochs must be at least 1, got {args.epochs}")
        report = train_pointing(args.csv or DEFAULT_CSV, args.out or DEFAULT_WEIGHTS, folds=args.folds, seed=args.seed,
                                clustered=not args.no_clustered, epochs=args.epochs, progress=_progress,
                                rows=args.rows, extra=() if args.no_hard_cases else (HARD_CASES_CSV,))
        cv = report["cv"]["shuffled"]["at_threshold"]
        _progress(f"stratified shuffled {args.folds}-fold CV at threshold {report['threshold']:.2f}: "
                  f"precision {cv['precision']:.3f}, recall {cv['recall']:.3f} ({report['threshold_reason']})")
        if "clustered" in report["cv"]:
            cc = report["cv"]["clustered"]["at_threshold"]
            _progress(f"clustered {args.folds}-fold CV (near-duplicates held out together): "
                      f"precision {cc['precision']:.3f}, recall {cc['recall']:.3f}")
        for name, figs in (report.get("cv_extra") or {}).get("shuffled", {}).items():
            _progress(f"  out of fold on {name}: precision {figs['precision']:.3f}, recall {figs['recall']:.3f}, "
                      f"false positives {figs['fp']} of {figs['fp'] + figs['tn']} negatives")
        _progress(f"wrote {report['weights']} ({report['weights_bytes']} bytes)")
    else:
        from .speech import DEFAULT_HEAD
        from .train_speech import train_speech

        report = train_speech(args.data, args.out or DEFAULT_HEAD, seed=args.seed, progress=_progress)
        _progress(f"wrote {report['weights']} ({report['weights_bytes']} bytes)")
    text = json.dumps(report, indent=2, sort_keys=True)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0
