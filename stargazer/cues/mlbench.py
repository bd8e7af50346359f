"""Figures of the cue models for ``stargazer bench cues``, each beside the prototype's.

::

    from stargazer.cues import mlbench
    mlbench.classifier_figures()   # pointing P/R (CV, stored at training) + per-frame latency
    mlbench.speech_figures()       # intent P/R on held-out sentences + latency per transcript
    mlbench.asr_figures()          # espeak-ng voices x speeds x noise -> pocketsphinx -> intent,
                                   # ours beside the decoding before #11 (mlbench.asr_grid: the table)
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
import time
from pathlib import Path

import numpy as np

from .spoken import synthesise  # noqa: F401  (re-exported: tests and older callers import it here)

PAPER = {
    "pointing": {"precision": 0.912, "recall": 0.866},
    "speech": {"tight": {"precision": 0.900, "recall": 0.878}, "high": {"precision": 0.941, "recall": 0.889},
               "latency_ms": 2400.0},
}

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
    out: dict = {"title": "speech intent (MiniLM layers 6+4+2 head mixed with a char n-gram head; baseline = paper's prototype)", "family_cv": clf.info.get("family_cv"), "files": {}}
    rows = []
    fcv = clf.info.get("family_cv") or {}
    notes = {"family-grouped CV": "whole phrasing families held out (pessimistic)",
             "speech_dev.tsv": "seen while choosing features (optimistic)",
             "speech_holdout.tsv": "seen while choosing data (optimistic)",
             "speech_final.tsv": "never used for a choice", "speech_blind.tsv": "never used for a choice; ASR-like text",
             "speech_unseen.tsv": "#11: greetings, close/top/look senses, back to normal; never used for a choice",
             "speech_fresh.tsv": "#11 round 5: written before its tuning, never used for a choice"}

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
    # CPU per call, p50 and p99: ours (TorchScript trace of the encoder) beside the eager encoder it replaced
    emb = clf._embedder()
    cpu_ms = {}
    for mode, trace in (("eager", False), ("trace", True)):
        old, emb.TRACE = emb.TRACE, trace
        try:
            c = []
            for s in all_sentences:
                c0 = time.thread_time()
                clf.classify(s)
                c.append(1e3 * (time.thread_time() - c0))
        finally:
            emb.TRACE = old
        cpu_ms[mode] = (float(np.median(c)), float(np.percentile(c, 99)))
    out["latency_ms"]["cpu_p50_p99"] = cpu_ms
    for i, q in enumerate(("p50", "p99")):
        rows.append(_row(f"transcript -> intent [ms], CPU {q}", cpu_ms["eager"][i], cpu_ms["trace"][i],
                         "baseline: eager encoder (before #11); ours: TorchScript trace; target <= 20 ms" if i == 0 else ""))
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


def _spoken_rows(path, sentences: int):
    """Every k-th row of a labelled file, so that about ``sentences`` remain (0 = all)."""
    from .speech import read_speech_tsv

    rows = read_speech_tsv(path)
    if sentences and sentences < len(rows):
        step = len(rows) / sentences
        rows = [rows[int(i * step)] for i in range(sentences)]
    return rows


def asr_figures(path: str | Path | None = None, sentences: int = 24, lm: str = "instructor",
                progress=None, nbest: int = 0) -> dict:
    """espeak-ng speech (3 voices, 140-200 wpm, clean and workshop noise at 20/15/10 dB) ->
    pocketsphinx -> intent, ours (:data:`~stargazer.cues.asr.DEFAULT`) beside the decoding
    before #11 (:data:`~stargazer.cues.asr.PREVIOUS`): word accuracy, intent accuracy and
    P/R per intent, per voice x speed x noise cell, and end of speech -> cue latency.

    ``path`` defaults to ``speech_unseen.tsv`` (never used for an ASR choice: the keyphrase
    thresholds were chosen on ``speech_holdout.tsv``).  ``progress(i, n)`` is called per clip.
    ``nbest=N`` adds a third column, ``nbest``: ours with the intent judged over the N best
    transcripts of the same decoding (:mod:`stargazer.cues.nbest`), with its CPU time.
    """
    from dataclasses import replace

    from . import nbest as nb
    from .asr import DEFAULT, PREVIOUS, transcribe_pcm
    from .spoken import spoken_set
    from .speech import INTENTS, IntentClassifier, per_class_scores

    path = Path(path) if path is not None else Path(__file__).resolve().parent / "models" / "speech_unseen.tsv"
    if shutil.which("espeak-ng") is None:
        return {"title": "ASR on synthetic speech", "available": False,
                "reason": "espeak-ng not installed (Debian package espeak-ng)", "rows": []}
    clf = IntentClassifier.load_default()
    rows = _spoken_rows(path, sentences)
    decodings = {"baseline": PREVIOUS, "ours": replace(DEFAULT, nbest=max(0, nbest))}
    keys = list(decodings) + (["nbest"] if nbest > 0 else [])
    clips: list[dict] = []
    lat: dict = {k: [] for k in keys}
    judge_ms: list[float] = []
    for n, clip in enumerate(spoken_set(rows, progress=progress)):
        rec = {"label": clip.label, "said": clip.sentence, "voice": clip.voice, "speed": clip.speed, "noise": clip.noise}
        for k, dec in decodings.items():
            utts = transcribe_pcm(clip.pcm, lm=lm, decoding=dec)
            heard = " ".join(u.text for u in utts)
            rec[k] = {"heard": heard, "intent": clf.classify(heard), "errors": word_errors(clip.sentence, heard)[0]}
            if dec.nbest:   # the same decoding, judged over its n-best (segments joined as in `heard`)
                c0 = time.thread_time()
                rec["nbest"] = dict(rec[k], intent=nb.intent(clf, joined_alternatives(utts, dec.nbest)))
                judge_ms.append(1e3 * (time.thread_time() - c0))
            if n % 4 == 0 and clip.snr_db is None:   # latency on a quarter of the clean clips
                for kk in ([k, "nbest"] if dec.nbest else [k]):
                    x = cue_latency(clip.pcm, clf, lm=lm, decoding=dec, use_nbest=kk == "nbest")
                    if x is not None:
                        lat[kk].append(x)
        rec["words"] = word_errors(clip.sentence, "")[1]
        clips.append(rec)

    def score(sel) -> dict:
        out = {}
        for k in keys:
            words = sum(c["words"] for c in sel)
            truth, pred = [c["label"] for c in sel], [c[k]["intent"] for c in sel]
            out[k] = {"word_accuracy": 1 - sum(c[k]["errors"] for c in sel) / max(words, 1),
                      "intent_accuracy": sum(t == p for t, p in zip(truth, pred)) / max(len(sel), 1),
                      "per_intent": per_class_scores(truth, pred)}
        out["n"] = len(sel)
        return out

    cells = {}
    for c in clips:
        cells.setdefault((c["voice"], c["speed"], c["noise"]), []).append(c)
    out: dict = {"title": f"ASR on espeak-ng speech (pocketsphinx, {lm} LM): {path.name}, {len(rows)} sentences x 3 voices"
                          " (baseline = LM only, before #11" + (f"; n-best = ours judged over {nbest} best" if nbest > 0 else "")
                          + ")", "nbest": max(0, nbest),
                 "available": True, "file": path.name, "sentences": len(rows), "clips": len(clips),
                 "all": score(clips), "samples": clips,
                 "cells": {" ".join(map(str, k)): score(v) for k, v in sorted(cells.items())}}
    for dim in ("voice", "speed", "noise"):
        out[f"by_{dim}"] = {str(v): score([c for c in clips if c[dim] == v])
                            for v in sorted({c[dim] for c in clips}, key=str)}
    rows_out = [_row("intent accuracy, true text", None, sum(clf.classify(r.sentence) == r.label for r in rows) / len(rows),
                     "the classifier alone: upper bound for the pipeline")]
    a = out["all"]
    rows_out.append(_row("word accuracy", a["baseline"]["word_accuracy"], a["ours"]["word_accuracy"], f"{len(clips)} clips"))
    rows_out.append(_row("intent accuracy, speech", a["baseline"]["intent_accuracy"], a["ours"]["intent_accuracy"], "target >= 0.9"))
    for c in INTENTS:
        for m in ("precision", "recall"):
            rows_out.append(_row(f"{c} {m}, speech", a["baseline"]["per_intent"][c][m], a["ours"]["per_intent"][c][m],
                                 f"{a['ours']['per_intent'][c]['predicted']} predicted, {a['ours']['per_intent'][c]['support']} said"
                                 if m == "precision" else ""))
    false_cmd = {k: sum(1 for c in clips if c[k]["intent"] not in ("none", c["label"])) for k in keys}
    rows_out.append(_row("wrong cues (a command not said)", false_cmd["baseline"], false_cmd["ours"],
                         "e.g. a zoom when none or high was said"))
    if nbest > 0:
        nbs = a["nbest"]
        rows_out.append(_row(f"intent accuracy, speech, {nbest}-best", a["ours"]["intent_accuracy"], nbs["intent_accuracy"],
                             "baseline here = ours (1-best), same decoding"))
        for c in ("tight", "high"):
            rows_out.append(_row(f"{c} P / R, speech, {nbest}-best",
                                 f"{a['ours']['per_intent'][c]['precision']:.3f} / {a['ours']['per_intent'][c]['recall']:.3f}",
                                 f"{nbs['per_intent'][c]['precision']:.3f} / {nbs['per_intent'][c]['recall']:.3f}",
                                 "baseline here = ours (1-best)"))
        rows_out.append(_row(f"wrong cues, {nbest}-best", false_cmd["ours"], false_cmd["nbest"], "baseline here = ours (1-best)"))
        out["nbest_judge_cpu_ms"] = {"p50": float(np.median(judge_ms)), "p95": float(np.percentile(judge_ms, 95))}
        rows_out.append(_row(f"transcripts -> intent [ms], CPU p50, {nbest}-best", None, out["nbest_judge_cpu_ms"]["p50"],
                             f"p95 {out['nbest_judge_cpu_ms']['p95']:.0f} ms; 1-best: see the speech table (<= 20 ms)"))
    out["wrong_cues"] = false_cmd
    for k, v in lat.items():
        out.setdefault("cue_latency_s", {})[k] = {"p50": float(np.median(v)) if v else None,
                                                  "max": float(np.max(v)) if v else None, "n": len(v)}
    lb, lo = out["cue_latency_s"]["baseline"], out["cue_latency_s"]["ours"]
    rows_out.append(_row("end of speech -> cue (s), median", lb["p50"], lo["p50"],
                         f"streamed, {lo['n']} clean clips; max {lo['max'] or 0:.2f} s (baseline {lb['max'] or 0:.2f} s)"))
    if nbest > 0:
        ln = out["cue_latency_s"]["nbest"]
        rows_out.append(_row(f"end of speech -> cue (s), median, {nbest}-best", lo["p50"], ln["p50"],
                             f"baseline here = ours (1-best); max {ln['max'] or 0:.2f} s"))
    out["rows"] = rows_out
    return out


def asr_grid(figs: dict) -> list[str]:
    """Printable lines: word and intent accuracy per voice x speed x noise, baseline | ours."""
    if not figs.get("available"):
        return []
    nb = "nbest" in figs["all"]
    lines = [f"word / intent accuracy per voice x speed x noise (baseline -> ours{' -> n-best' if nb else ''}; n clips)",
             f"  {'voice':7s} {'wpm':>4s} {'noise':>6s} {'n':>3s}   {'word acc':>13s}   {'intent acc':>13s}"]

    def line(name, sc):
        b, o = sc["baseline"], sc["ours"]
        return (f"  {name:19s} {sc['n']:>3d}   {b['word_accuracy']:.2f} -> {o['word_accuracy']:.2f}"
                f"   {b['intent_accuracy']:.2f} -> {o['intent_accuracy']:.2f}"
                + (f" -> {sc['nbest']['intent_accuracy']:.2f}" if nb else ""))

    for key, sc in figs["cells"].items():
        voice, speed, noise = key.split(" ", 2)
        lines.append(line(f"{voice:7s} {speed:>4s} {noise:>6s}", sc))
    for dim in ("voice", "speed", "noise"):
        for v, sc in figs[f"by_{dim}"].items():
            lines.append(line(f"{dim} {v}", sc))
    lines.append(line("all", figs["all"]))
    return lines


class _Counting:
    """A byte stream that remembers how much was read, and when."""

    def __init__(self, data: bytes):
        self._buf, self.pos, self.t_read = io.BytesIO(data), 0, None

    def read(self, n: int = -1) -> bytes:
        out = self._buf.read(n)
        self.pos += len(out)
        self.t_read = time.perf_counter()
        return out


def streamed_latency(wav, lm: str = "instructor", decoding=None, parts: bool = False):
    """Seconds from the end of speech in ``wav`` (a path or int16 samples at 16 kHz) to its
    utterance leaving the recogniser, when the audio arrives in real time (as from a
    microphone): the audio the segmenter needs after the speech to close the segment, plus the
    decoding time. None if nothing was heard.  ``parts=True``: ``(audio_s, decode_s)`` instead
    (the audio part does not depend on the machine's load; the decoding is wall time)."""
    lat, _, audio = _streamed(wav, lm, decoding)
    if lat is None:
        return (None, None) if parts else None
    return (audio, lat - audio) if parts else lat


def joined_alternatives(utts, n: int) -> tuple[tuple[str, float], ...]:
    """The n-best of several utterances joined as one text (as the bench joins their
    transcripts): every combination, shares multiplied, the ``n`` heaviest kept."""
    out: list[tuple[str, float]] = [("", 1.0)]
    for u in utts:
        alts = u.alternatives or ((u.text, 1.0),)
        out = sorted((((a + " " + b).strip(), wa * wb) for a, wa in out for b, wb in alts), key=lambda x: -x[1])[:n]
    return tuple(out)


def cue_latency(wav, classifier, lm: str = "instructor", decoding=None, use_nbest: bool = False) -> float | None:
    """:func:`streamed_latency` plus the intent classification of the last utterance (over its
    n-best with ``use_nbest``): end of speech -> cue."""
    from . import nbest

    lat, utt, _ = _streamed(wav, lm, decoding)
    if lat is None:
        return None
    t0 = time.perf_counter()
    if use_nbest and utt.alternatives:
        nbest.intent(classifier, utt.alternatives)
    else:
        classifier.classify(utt.text)
    return lat + time.perf_counter() - t0


def _streamed(wav, lm, decoding) -> tuple[float | None, object, float | None]:
    from .asr import DEFAULT, SAMPLE_RATE, read_wav, transcribe_stream

    pcm = read_wav(wav) if isinstance(wav, (str, Path)) else np.asarray(wav, np.int16)
    loud = np.nonzero(np.abs(pcm.astype(np.int32)) > 300)[0]
    if not len(loud):
        return None, None, None
    end_of_speech = (loud[-1] + 1) / SAMPLE_RATE
    stream = _Counting(np.concatenate([pcm, np.zeros(2 * SAMPLE_RATE, np.int16)]).tobytes())
    last, utt, audio = None, None, None
    for u in transcribe_stream(stream, lm=lm, decoding=decoding or DEFAULT):  # the last one ends with the speech
        audio = stream.pos / (2 * SAMPLE_RATE)
        last, utt = audio + (time.perf_counter() - stream.t_read), u
    if last is None:
        return None, None, None
    return last - end_of_speech, utt, audio - end_of_speech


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
    for f in (classifier_figures(), speech_figures()):
        print("\n".join(table(f)))
    f = asr_figures()
    print("\n".join(table(f) + asr_grid(f)))
