"""Figures of the cue models for ``stargazer bench cues``, each beside the prototype's.

::

    from stargazer.cues import mlbench
    mlbench.classifier_figures()   # pointing P/R (CV, stored at training) + per-frame latency
    mlbench.speech_figures()       # intent P/R on held-out sentences + latency per transcript
    mlbench.asr_figures()          # espeak-ng -> pocketsphinx word accuracy and intent accuracy
    for row in mlbench.table(figs): print(row)

Every function returns ``{"title": str, "rows": [{"metric", "baseline", "ours", "note"}], ...}``
plus details.  Baselines are the paper's numbers (pointing P 91.2 % R 86.6 %; speech tight
P 90.0 % R 87.8 %, high P 94.1 % R 88.9 %, 2.4 s from speech to intent, cloud services).
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

PAPER = {
    "pointing": {"precision": 0.912, "recall": 0.866},
    "speech": {"tight": {"precision": 0.900, "recall": 0.878}, "high": {"precision": 0.941, "recall": 0.889},
               "latency_ms": 2400.0},
}

#: sentences synthesised for the ASR figure: 20 unseen sentences (from the holdout/final files)
ASR_SENTENCES: tuple[tuple[str, str], ...] = (
    ("tight", "take a closer look at the spoke nipple"),
    ("tight", "can you zoom in on the nozzle of the printer"),
    ("tight", "look more closely at the brush tip"),
    ("tight", "watch very carefully where my thumb goes"),
    ("tight", "we need to get in close to see the layer lines"),
    ("tight", "zoom in this part is tricky"),
    ("tight", "take a good close look at the joint"),
    ("high", "show the garden bed from above"),
    ("high", "look at the whole table from above"),
    ("high", "see the puzzle from the top"),
    ("high", "let's look down at the print from above"),
    ("high", "an overhead shot shows every part at once"),
    ("high", "a top view of the plate please"),
    ("high", "go high and look down at the board"),
    ("none", "close the valve and pump the tire"),
    ("none", "put the seedlings on the top shelf"),
    ("none", "now we add some soil"),
    ("none", "close the drawer when you are done"),
    ("none", "set the blender to high speed"),
    ("none", "fold the dough and let it rest"),
)


def _row(metric, baseline, ours, note=""):
    return {"metric": metric, "baseline": baseline, "ours": ours, "note": note}


def _latency(fn, items, repeat: int = 1) -> tuple[float, float, float]:
    """(median wall ms, p95 wall ms, median CPU ms of this thread): CPU time is what the wall
    time would be on an idle core, since a shared machine makes wall time noisy."""
    lat, cpu = [], []
    for _ in range(repeat):
        for it in items:
            c0, t0 = time.thread_time(), time.perf_counter()
            fn(it)
            lat.append(1e3 * (time.perf_counter() - t0))
            cpu.append(1e3 * (time.thread_time() - c0))
    return float(np.median(lat)), float(np.percentile(lat, 95)), float(np.median(cpu))


def _load() -> str:
    try:
        return f"load avg {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs"
    except OSError:
        return ""


def classifier_figures() -> dict:
    """Pointing classifier: cross-validated P/R stored by ``stargazer train pointing``, plus a
    check of the shipped weights on the whole CSV and the per-frame inference latency."""
    from .pointing import PointingClassifier, read_pointing_csv
    from .train_pointing import DEFAULT_CSV, pr_at

    clf = PointingClassifier.load_default()
    cv = clf.info.get("cv", {})
    shuf = cv.get("shuffled", {}).get("at_threshold", {})
    clus = cv.get("clustered", {}).get("at_threshold", {})
    out = {"title": f"pointing classifier (threshold {clf.threshold:.2f})", "threshold": clf.threshold,
           "threshold_reason": clf.info.get("threshold_reason"), "cv": cv}
    rows = [
        _row("precision, shuffled CV", PAPER["pointing"]["precision"], shuf.get("precision"),
             f"stratified shuffled {clf.info.get('folds', '?')}-fold, out-of-fold"),
        _row("recall, shuffled CV", PAPER["pointing"]["recall"], shuf.get("recall"), ""),
        _row("precision, clustered CV", PAPER["pointing"]["precision"], clus.get("precision"),
             "near-duplicate frames held out together"),
        _row("recall, clustered CV", PAPER["pointing"]["recall"], clus.get("recall"), ""),
    ]
    if Path(DEFAULT_CSV).exists():
        Xn, y = read_pointing_csv(DEFAULT_CSV)
        full = pr_at(clf.confidence_normalised(Xn), y, clf.threshold)
        out["shipped_on_csv"] = full
        rows.append(_row("precision, shipped on whole CSV", None, full["precision"], "training data: not a test figure"))
        rows.append(_row("recall, shipped on whole CSV", None, full["recall"], ""))
        frames = [Xn[i] * 400 + 300 for i in range(0, len(Xn), max(1, len(Xn) // 300))]
        clf.confidence(frames[0])
        med, p95, cpu = _latency(clf.confidence, frames)
        out["latency_ms"] = {"median": med, "p95": p95, "cpu_median": cpu}
        rows.append(_row("latency per hand [ms], median", None, med, f"p95 {p95:.3f} ms, CPU {cpu:.3f} ms; numpy"))
    out["rows"] = rows
    return out


def speech_figures() -> dict:
    """Speech intent on sentences the head never trained on, and transcript -> intent latency."""
    from .speech import INTENTS, IntentClassifier, per_class_scores, read_speech_tsv
    from .train_speech import DEFAULT_TEST_FILES

    clf = IntentClassifier.load_default()
    clf.classify("warm up")
    out: dict = {"title": "speech intent (MiniLM layers 6+4+2 + logistic head; baseline = paper's prototype)", "family_cv": clf.info.get("family_cv"), "files": {}}
    rows = []
    fcv = clf.info.get("family_cv") or {}
    notes = {"family-grouped CV": "whole phrasing families held out (pessimistic)",
             "speech_dev.tsv": "seen while choosing features (optimistic)",
             "speech_holdout.tsv": "seen while choosing data (optimistic)",
             "speech_final.tsv": "never used for a choice", "speech_blind.tsv": "never used for a choice; ASR-like text",
             "speech_unseen.tsv": "#11: greetings, close/top/look senses, back to normal; never used for a choice"}

    def pr_rows(source, sc, n=None):
        for c in ("tight", "high"):
            for m in ("precision", "recall"):
                note = notes.get(source, "") if (c, m) == ("tight", "precision") else ""
                if n and (c, m) == ("tight", "recall"):
                    note = f"{n} sentences"
                rows.append(_row(f"{c} {m}, {source}", PAPER["speech"][c][m], sc[c][m], note))

    if all(c in fcv for c in ("tight", "high")):
        pr_rows("family-grouped CV", fcv, clf.info.get("sentences"))
    argmax = clf.info.get("family_cv_argmax") or {}
    if all(c in argmax for c in ("tight", "high")) and all(c in fcv for c in ("tight", "high")):
        for c in ("tight", "high"):  # what abstaining below min_confidence buys and costs
            rows.append(_row(f"{c} P / R without abstention, family CV", None,
                             f"{argmax[c]['precision']:.3f} / {argmax[c]['recall']:.3f}",
                             f"at min_confidence {clf.min_confidence:g}: P {fcv[c]['precision']:.3f}, "
                             f"R {fcv[c]['recall']:.3f} (recall cost {argmax[c]['recall'] - fcv[c]['recall']:+.3f})"
                             if c == "tight" else
                             f"P {fcv[c]['precision']:.3f}, R {fcv[c]['recall']:.3f} "
                             f"(recall cost {argmax[c]['recall'] - fcv[c]['recall']:+.3f})"))
    all_sentences: list[str] = []
    for name, path in DEFAULT_TEST_FILES.items():
        rs = read_speech_tsv(path)
        pred = clf.classify_batch([r.sentence for r in rs])
        sc = per_class_scores([r.label for r in rs], pred)
        out["files"][name] = sc
        all_sentences += [r.sentence for r in rs]
        pr_rows(Path(path).name, sc, len(rs))
    med, p95, cpu = _latency(clf.classify, all_sentences)
    out["latency_ms"] = {"median": med, "p95": p95, "cpu_median": cpu, "sentences": len(all_sentences),
                         "machine": _load()}
    rows.append(_row("transcript -> intent [ms], median wall", PAPER["speech"]["latency_ms"], med,
                     f"p95 {p95:.1f} ms; {_load()}; paper's 2.4 s includes cloud STT"))
    rows.append(_row("transcript -> intent [ms], median CPU", None, cpu, "1 torch thread: = wall time on an idle core"))
    out["rows"] = rows
    out["classes"] = list(INTENTS)
    return out


def word_errors(ref: str, hyp: str) -> tuple[int, int]:
    """(word edit distance, reference length), case- and punctuation-insensitive."""
    def words(s):
        return re.findall(r"[a-z0-9']+", s.lower().replace("-", " "))

    r, h = words(ref), words(hyp)
    d = list(range(len(h) + 1))
    for i, rw in enumerate(r, 1):
        prev, d[0] = d[0], i
        for j, hw in enumerate(h, 1):
            cur = min(d[j] + 1, d[j - 1] + 1, prev + (rw != hw))
            prev, d[j] = d[j], cur
    return d[len(h)], len(r)


def synthesise(text: str, path: str | Path, voice: str = "en-us", speed: int = 140) -> Path:
    """espeak-ng -> WAV (22.05 kHz mono); raises FileNotFoundError without espeak-ng."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        raise FileNotFoundError("espeak-ng not found (Debian package espeak-ng)")
    subprocess.run([exe, "-v", voice, "-s", str(speed), "-w", str(path), text], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60)
    return Path(path)


def asr_figures(sentences=ASR_SENTENCES, lms=("instructor", "general")) -> dict:
    """espeak-ng speech -> pocketsphinx -> intent: word accuracy and intent accuracy per LM."""
    from .asr import transcribe_wav
    from .speech import IntentClassifier

    if shutil.which("espeak-ng") is None:
        return {"title": "ASR on synthetic speech", "available": False,
                "reason": "espeak-ng not installed (Debian package espeak-ng)", "rows": []}
    clf = IntentClassifier.load_default()
    text_ok = sum(clf.classify(s) == lab for lab, s in sentences)
    out: dict = {"title": "ASR on espeak-ng speech (pocketsphinx)", "available": True, "sentences": len(sentences),
                 "intent_accuracy_on_text": text_ok / len(sentences), "lms": {}}
    rows = [_row("intent accuracy, true text", None, text_ok / len(sentences), "upper bound for the pipeline")]
    with tempfile.TemporaryDirectory() as tmp:
        wavs = [synthesise(s, Path(tmp) / f"s{i}.wav") for i, (_, s) in enumerate(sentences)]
        for lm in lms:
            errs = n = ok = 0
            t0 = time.perf_counter()
            samples = []
            for (lab, s), wav in zip(sentences, wavs):
                hyp = " ".join(u.text for u in transcribe_wav(wav, lm=lm))
                e, k = word_errors(s, hyp)
                errs, n = errs + e, n + k
                pred = clf.classify(hyp)
                ok += pred == lab
                samples.append({"said": s, "heard": hyp, "label": lab, "intent": pred})
            secs = (time.perf_counter() - t0) / len(sentences)
            out["lms"][lm] = {"word_accuracy": 1 - errs / n, "wer": errs / n, "intent_accuracy": ok / len(sentences),
                              "seconds_per_sentence": secs, "samples": samples}
            rows.append(_row(f"word accuracy ({lm} LM)", None, 1 - errs / n, f"WER {errs / n:.2f}"))
            rows.append(_row(f"intent accuracy, speech ({lm} LM)", None, ok / len(sentences),
                             f"{secs:.2f} s decode per sentence"))
        lat = [streamed_latency(w) for w in wavs]
        lat = [x for x in lat if x is not None]
        out["listen_latency_s"] = {"p50": float(np.median(lat)), "max": float(np.max(lat)), "n": len(lat)}
        rows.append(_row("end of speech -> utterance, streamed (s)", None, float(np.median(lat)),
                         f"median of {len(lat)}, max {np.max(lat):.2f} s (`stargazer listen`)"))
    out["rows"] = rows
    return out


class _Counting:
    """A byte stream that remembers how much was read, and when."""

    def __init__(self, data: bytes):
        self._buf, self.pos, self.t_read = io.BytesIO(data), 0, None

    def read(self, n: int = -1) -> bytes:
        out = self._buf.read(n)
        self.pos += len(out)
        self.t_read = time.perf_counter()
        return out


def streamed_latency(wav, lm: str = "instructor") -> float | None:
    """Seconds from the end of speech in ``wav`` to its utterance leaving the recogniser, when the
    audio arrives in real time (as from a microphone): the audio the segmenter needs after the
    speech to close the segment, plus the decoding time. None if nothing was heard."""
    from .asr import SAMPLE_RATE, read_wav, transcribe_stream

    pcm = read_wav(wav)
    loud = np.nonzero(np.abs(pcm.astype(np.int32)) > 300)[0]
    if not len(loud):
        return None
    end_of_speech = (loud[-1] + 1) / SAMPLE_RATE
    stream = _Counting(np.concatenate([pcm, np.zeros(2 * SAMPLE_RATE, np.int16)]).tobytes())
    last = None
    for _ in transcribe_stream(stream, lm=lm):  # the last utterance is the one that ends with the speech
        last = stream.pos / (2 * SAMPLE_RATE) + (time.perf_counter() - stream.t_read)
    return None if last is None else last - end_of_speech


def table(figs: dict) -> list[str]:
    """Printable lines: metric, baseline, ours, note."""
    def fmt(v):
        if v is None:
            return "-"
        return f"{v:.3f}" if isinstance(v, float) and abs(v) < 10 else (f"{v:.0f}" if isinstance(v, float) else str(v))

    lines = [figs["title"], f"  {'metric':44s} {'baseline':>9s} {'ours':>9s}  note", "  " + "-" * 76]
    for r in figs.get("rows", []):
        lines.append(f"  {r['metric']:44s} {fmt(r['baseline']):>9s} {fmt(r['ours']):>9s}  {r['note']}")
    if figs.get("available") is False:
        lines.append(f"  (skipped: {figs.get('reason')})")
    return lines


if __name__ == "__main__":  # pragma: no cover
    for f in (classifier_figures(), speech_figures(), asr_figures()):
        print("\n".join(table(f)))
