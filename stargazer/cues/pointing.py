"""Is this hand pointing?  A small MLP on the 21 MediaPipe hand landmarks.

Inference is numpy only (no torch, no training code) and takes the landmarks in image
pixels; it applies the dataset's normalisation itself (relative to landmark 0, divided by the
largest absolute value)::

    clf = PointingClassifier.load_default()
    clf.confidence(landmarks_px)          # (21, 2) pixels -> P(pointing) in [0, 1]
    clf.is_pointing(landmarks_px)         # confidence >= clf.threshold (0.85 by default)
    clf.confidence_batch(X)               # (N, 21, 2) or (N, 42) -> (N,)

The network sees the normalised coordinates *and* rotation/scale/mirror-invariant shape
features (finger bend angles, tip distances in palm units), and its output is averaged over
the hand and its mirror image, so a left hand and the mirrored right hand get exactly the same
confidence.  Weights ship in ``stargazer/cues/models/pointing.npz``; ``stargazer train
pointing`` (:mod:`stargazer.cues.train_pointing`) rebuilds them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MODELS_DIR = Path(__file__).resolve().parent / "models"
DEFAULT_WEIGHTS = MODELS_DIR / "pointing.npz"

#: landmark chains per finger: wrist, then MCP/CMC ... tip (MediaPipe numbering)
FINGERS: tuple[tuple[int, ...], ...] = (
    (0, 1, 2, 3, 4),      # thumb
    (0, 5, 6, 7, 8),      # index
    (0, 9, 10, 11, 12),   # middle
    (0, 13, 14, 15, 16),  # ring
    (0, 17, 18, 19, 20),  # pinky
)
TIPS = (4, 8, 12, 16, 20)
N_RAW = 42
N_INVARIANT = 15 + 5 + 5 + 4 + 1
N_FEATURES = N_RAW + N_INVARIANT
_CACHE: dict = {}


def normalise(landmarks) -> np.ndarray:
    """Dataset normalisation: (N, 21, 2) or (21, 2) pixels -> same shape, wrist at 0, max |v| = 1.

    Rows whose landmarks all coincide with the wrist (or contain NaN/inf) come back as NaN.
    """
    X = np.asarray(landmarks, dtype=np.float64)
    single = X.ndim == 2
    X = X.reshape(-1, 21, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        X = X - X[:, :1, :]
        scale = np.abs(X).reshape(len(X), -1).max(axis=1)
        X = X / scale[:, None, None]
    bad = ~np.isfinite(X).reshape(len(X), -1).all(axis=1) | ~(scale > 0)
    X[bad] = np.nan
    return X[0] if single else X


def mirror(X: np.ndarray) -> np.ndarray:
    """Mirror normalised landmarks left-right (x -> -x): a left hand becomes a right hand."""
    X = np.array(X, dtype=np.float64, copy=True)
    X[..., 0] = -X[..., 0]
    return X


def _bend_triples():
    a, b, c = [], [], []
    for chain in FINGERS:
        for x, y, z in zip(chain[:-2], chain[1:-1], chain[2:]):
            a.append(x), b.append(y), c.append(z)
    return a, b, c


_BEND_A, _BEND_B, _BEND_C = _bend_triples()


def features(Xn: np.ndarray) -> np.ndarray:
    """(N, 21, 2) *normalised* landmarks -> (N, N_FEATURES) network inputs.

    The first 42 are the normalised coordinates; the rest do not change under rotation,
    scaling or mirroring of the hand in the image: the cosine of the bend at each finger
    joint (15), each tip's distance to the wrist (5) and to its own MCP (5) in palm lengths
    (wrist -> middle MCP), the index tip's distance to the other tips (4), and how far the
    index tip lies beyond all other tips from the wrist (1).
    """
    Xn = np.asarray(Xn, dtype=np.float64).reshape(-1, 21, 2)
    n = len(Xn)
    palm = np.linalg.norm(Xn[:, 9] - Xn[:, 0], axis=1)
    palm = np.where(palm > 1e-6, palm, 1e-6)[:, None]
    # the bend at every finger joint at once (15 triples a-b-c, in FINGERS order)
    u = Xn[:, _BEND_B] - Xn[:, _BEND_A]
    v = Xn[:, _BEND_C] - Xn[:, _BEND_B]
    nu = np.sqrt((u * u).sum(axis=2))
    nv = np.sqrt((v * v).sum(axis=2))
    bends = (u * v).sum(axis=2) / np.maximum(nu * nv, 1e-9)          # (n, 15)
    tips = Xn[:, TIPS]                                                # (n, 5, 2)
    tip_wrist = np.linalg.norm(tips - Xn[:, :1], axis=2) / palm       # (n, 5)
    mcps = Xn[:, [2, 5, 9, 13, 17]]
    tip_mcp = np.linalg.norm(tips - mcps, axis=2) / palm              # (n, 5)
    index_to_others = np.linalg.norm(tips[:, [0, 2, 3, 4]] - tips[:, 1:2], axis=2) / palm  # (n, 4)
    lead = (tip_wrist[:, 1] - tip_wrist[:, [0, 2, 3, 4]].max(axis=1))[:, None]              # (n, 1)
    F = np.concatenate([Xn.reshape(n, 42), bends, tip_wrist, tip_mcp, index_to_others, lead], axis=1)
    return F


@dataclass
class PointingClassifier:
    """An MLP ``N_FEATURES -> hidden... -> 1`` (logit of P(pointing)), numpy forward pass.

    ``layers`` is a list of ``(W (out, in), b (out,))``; ReLU between layers; inputs are
    standardised with ``mean``/``std`` first.  ``threshold`` is the operating point chosen
    by cross-validation at training time (see ``info``).
    """

    layers: list[tuple[np.ndarray, np.ndarray]]
    mean: np.ndarray
    std: np.ndarray
    threshold: float = 0.85
    info: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- loading
    @classmethod
    def load(cls, path: str | Path) -> "PointingClassifier":
        with np.load(path, allow_pickle=False) as z:
            n = int(z["n_layers"])
            layers = [(z[f"W{i}"].astype(np.float64), z[f"b{i}"].astype(np.float64)) for i in range(n)]
            info = json.loads(str(z["info"])) if "info" in z else {}
            return cls(layers, z["mean"].astype(np.float64), z["std"].astype(np.float64),
                       float(z["threshold"]), info)

    @classmethod
    def load_default(cls) -> "PointingClassifier":
        """The shipped classifier (loaded once per process)."""
        if DEFAULT_WEIGHTS not in _CACHE:
            _CACHE[DEFAULT_WEIGHTS] = cls.load(DEFAULT_WEIGHTS)
        return _CACHE[DEFAULT_WEIGHTS]

    def save(self, path: str | Path) -> None:
        arrays = {"n_layers": np.array(len(self.layers)), "mean": self.mean.astype(np.float32),
                  "std": self.std.astype(np.float32), "threshold": np.array(self.threshold),
                  "info": np.array(json.dumps(self.info, sort_keys=True))}
        for i, (W, b) in enumerate(self.layers):
            arrays[f"W{i}"] = W.astype(np.float32)
            arrays[f"b{i}"] = b.astype(np.float32)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)

    # -------------------------------------------------------------- inference
    def _logits(self, F: np.ndarray) -> np.ndarray:
        h = (F - self.mean) / self.std
        for i, (W, b) in enumerate(self.layers):
            h = h @ W.T + b
            if i < len(self.layers) - 1:
                h = np.maximum(h, 0.0)
        return h[:, 0]

    def confidence_normalised(self, Xn: np.ndarray) -> np.ndarray:
        """P(pointing) for (N, 21, 2) already-normalised landmarks (NaN rows -> 0)."""
        Xn = np.asarray(Xn, dtype=np.float64).reshape(-1, 21, 2)
        ok = np.isfinite(Xn).reshape(len(Xn), -1).all(axis=1)
        out = np.zeros(len(Xn))
        if ok.any():
            X = Xn[ok]
            z = 0.5 * (self._logits(features(X)) + self._logits(features(mirror(X))))
            out[ok] = 1.0 / (1.0 + np.exp(-np.clip(z, -50, 50)))
        return out

    def confidence_batch(self, X) -> np.ndarray:
        """P(pointing) for (N, 21, 2) or (N, 42) landmarks in pixels (any scale)."""
        X = np.asarray(X, dtype=np.float64)
        return self.confidence_normalised(normalise(X.reshape(-1, 21, 2)))

    def confidence(self, landmarks) -> float:
        """P(pointing) for one hand's (21, 2) landmarks in pixels; 0.0 for degenerate input."""
        return float(self.confidence_batch(np.asarray(landmarks, dtype=np.float64).reshape(1, 21, 2))[0])

    def is_pointing(self, landmarks) -> bool:
        return self.confidence(landmarks) >= self.threshold


CSV_COLUMNS: tuple[str, ...] = ("label",) + tuple(f"{a}{i}" for i in range(21) for a in ("x", "y"))


def read_pointing_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a landmark CSV (format of the bundled ``stargazer/cues/data/hand_landmarks/pointing.csv``).

    Returns ``(Xn (N, 21, 2) normalised landmarks, y (N,) 0/1)``.  Any problem (missing or
    extra columns, a label other than 0/1, a non-numeric or non-finite value, a row with the
    wrong number of fields) raises :class:`~stargazer.errors.UserError` located at
    ``file:line``.
    """
    import csv

    from ..errors import Location, UserError

    path = str(path)
    try:
        fh = open(path, newline="", encoding="utf-8")
    except OSError as err:
        raise UserError(f"cannot read: {err.strerror}", Location(path)) from None
    with fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise UserError("empty file: expected a header 'label,x0,y0,...,x20,y20'", Location(path, 1, 1)) from None
        except csv.Error as err:
            raise UserError(f"bad CSV: {err}", Location(path, 1, 1)) from None
        header = [h.strip() for h in header]
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            shown = ", ".join(missing[:5]) + (" ..." if len(missing) > 5 else "")
            raise UserError(f"missing column(s) {shown}: expected 'label,x0,y0,...,x20,y20'", Location(path, 1, 1))
        extra = [h for h in header if h not in CSV_COLUMNS]
        if extra:
            raise UserError(f"unexpected column '{extra[0]}': expected 'label,x0,y0,...,x20,y20'", Location(path, 1, 1))
        col = [header.index(c) for c in CSV_COLUMNS]
        labels: list[int] = []
        rows: list[list[float]] = []
        try:
            for fields in reader:
                line = reader.line_num
                if not fields or all(not f.strip() for f in fields):
                    continue
                if len(fields) != len(header):
                    raise UserError(f"expected {len(header)} fields, found {len(fields)}", Location(path, line, 1))
                lab = fields[col[0]].strip()
                if lab not in ("0", "1", "0.0", "1.0"):
                    raise UserError(f"label must be 0 or 1, found '{lab}'", Location(path, line, 1))
                vals = []
                for name, j in zip(CSV_COLUMNS[1:], col[1:]):
                    text = fields[j].strip()
                    try:
                        v = float(text)
                    except ValueError:
                        raise UserError(f"column {name}: '{text}' is not a number", Location(path, line, 1)) from None
                    if not np.isfinite(v):
                        raise UserError(f"column {name}: '{text}' is not a finite number", Location(path, line, 1))
                    vals.append(v)
                labels.append(int(float(lab)))
                rows.append(vals)
        except csv.Error as err:
            raise UserError(f"bad CSV: {err}", Location(path, reader.line_num, 1)) from None
    if not rows:
        raise UserError("no data rows after the header", Location(path, 1, 1))
    X = normalise(np.asarray(rows, dtype=np.float64).reshape(-1, 21, 2))
    return X, np.asarray(labels, dtype=int)
