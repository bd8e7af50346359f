"""Speech to text, offline: WAV file or microphone -> :class:`~stargazer.cues.state.Utterance`.

Audio goes through pocketsphinx's voice-activity segmenter, and each speech segment is
decoded with pocketsphinx's bundled US-English acoustic model::

    utts = transcribe_wav("take.wav")               # [Utterance(text, start, end), ...]
    utts = transcribe_wav("take.wav", lm="general") # pocketsphinx's general English LM
    for u in transcribe_stream(proc.stdout):        # raw 16 kHz mono s16le, e.g. `arecord`
        print(u.start, u.text)
    for u in microphone():                          # `arecord` on the default ALSA device (`stargazer listen`)
        ...

Language model.  ``lm="instructor"`` (default) is a small trigram model of instructor speech
built from the speech-intent training sentences (``models/instructor_lm.txt``, ARPA, with its
pronunciation dictionary ``models/instructor_dict.txt``; ``build_lm`` rebuilds them); it
knows far fewer words than ``lm="general"`` (pocketsphinx's en-us LM) but recognises
instructions much better.  Any ARPA path works too.

WAV input may be any sample rate and channel count (16/8/24/32-bit PCM): it is mixed to mono
and resampled to 16 kHz.  Times are seconds from the start of the audio plus ``t0``.

Transcripts from an external recogniser (text with times, e.g. over UDP) become
Utterances with :func:`utterance_from_message`.
"""

from __future__ import annotations

import io
import math
import re
import shutil
import subprocess
import threading
import wave
from collections import Counter, defaultdict
from pathlib import Path
from typing import BinaryIO, Iterable, Iterator, Mapping, Sequence

import numpy as np

from .state import Utterance

MODELS_DIR = Path(__file__).resolve().parent / "models"
INSTRUCTOR_LM = MODELS_DIR / "instructor_lm.txt"
INSTRUCTOR_DICT = MODELS_DIR / "instructor_dict.txt"
SAMPLE_RATE = 16000

_DECODERS: dict = {}
_LOCK = threading.Lock()


# ------------------------------------------------------------------------- audio
def read_wav(path: str | Path) -> np.ndarray:
    """A WAV file -> int16 mono samples at 16 kHz (mixed down and resampled as needed)."""
    from ..errors import Location, UserError

    try:
        with wave.open(str(path), "rb") as w:
            rate, channels, width = w.getframerate(), w.getnchannels(), w.getsampwidth()
            raw = w.readframes(w.getnframes())
    except (OSError, EOFError, wave.Error) as err:
        raise UserError(f"cannot read WAV audio: {err}", Location(str(path))) from None
    if width == 1:
        x = (np.frombuffer(raw, np.uint8).astype(np.float64) - 128.0) * 256.0
    elif width == 2:
        x = np.frombuffer(raw, "<i2").astype(np.float64)
    elif width == 3:
        b = np.frombuffer(raw, np.uint8).reshape(-1, 3).astype(np.int32)
        v = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16)
        x = (np.where(v >= 1 << 23, v - (1 << 24), v) / 256.0).astype(np.float64)
    elif width == 4:
        x = np.frombuffer(raw, "<i4").astype(np.float64) / 65536.0
    else:
        raise UserError(f"unsupported WAV sample width {width} bytes", Location(str(path)))
    x = x[: len(x) - len(x) % channels].reshape(-1, channels).mean(axis=1)
    return resample(x, rate)


def resample(x: np.ndarray, rate: int) -> np.ndarray:
    """Float or int samples at ``rate`` Hz -> int16 at 16 kHz (polyphase, anti-aliased)."""
    x = np.asarray(x, np.float64)
    if rate != SAMPLE_RATE:
        from scipy.signal import resample_poly

        g = math.gcd(int(rate), SAMPLE_RATE)
        x = resample_poly(x, SAMPLE_RATE // g, int(rate) // g)
    return np.clip(np.round(x), -32768, 32767).astype(np.int16)


# ---------------------------------------------------------------------- decoding
def _decoder(lm: str | Path):
    """One pocketsphinx Decoder per language model, per process (loading takes ~1 s)."""
    from pocketsphinx import Decoder

    key = str(lm)
    with _LOCK:
        if key not in _DECODERS:
            if key == "general":
                _DECODERS[key] = Decoder(samprate=SAMPLE_RATE, loglevel="FATAL")
            elif key == "instructor":
                _DECODERS[key] = Decoder(samprate=SAMPLE_RATE, loglevel="FATAL", lm=str(INSTRUCTOR_LM),
                                         dict=str(INSTRUCTOR_DICT))
            else:
                _DECODERS[key] = Decoder(samprate=SAMPLE_RATE, loglevel="FATAL", lm=key)
        return _DECODERS[key]


def _decode(pcm: bytes, lm: str | Path) -> str:
    d = _decoder(lm)
    with _LOCK:
        d.start_utt()
        d.process_raw(pcm, full_utt=True)
        d.end_utt()
        hyp = d.hyp()
    return " ".join(hyp.hypstr.split()) if hyp is not None else ""


def transcribe_stream(stream: BinaryIO, *, lm: str | Path = "instructor", t0: float = 0.0,
                      vad_mode: int = 0) -> Iterator[Utterance]:
    """Raw 16 kHz mono 16-bit PCM from a file-like -> Utterances, yielded as each one ends.

    Empty recognitions (noise) are skipped.  ``vad_mode`` 0-3 is the segmenter's
    aggressiveness (3 drops the most non-speech).
    """
    from pocketsphinx import Segmenter

    seg = Segmenter(sample_rate=SAMPLE_RATE, vad_mode=vad_mode)
    for s in seg.segment(stream):
        text = _decode(s.pcm, lm)
        if text:
            yield Utterance(text, t0 + float(s.start_time), t0 + float(s.end_time))


def transcribe_pcm(samples: np.ndarray, *, lm: str | Path = "instructor", t0: float = 0.0) -> list[Utterance]:
    """int16 samples at 16 kHz -> Utterances."""
    pcm = with_closing_silence(samples)
    return list(transcribe_stream(io.BytesIO(pcm.tobytes()), lm=lm, t0=t0))


def with_closing_silence(samples: np.ndarray) -> np.ndarray:
    """int16 samples + half a second of silence, so the segmenter closes a segment that runs to the end."""
    return np.concatenate([np.asarray(samples, np.int16), np.zeros(SAMPLE_RATE // 2, np.int16)])


def transcribe_wav(path: str | Path, *, lm: str | Path = "instructor", t0: float = 0.0) -> list[Utterance]:
    """A WAV file (any rate/channels) -> Utterances with start/end seconds (+ ``t0``)."""
    return transcribe_pcm(read_wav(path), lm=lm, t0=t0)


def microphone(*, device: str | None = None, lm: str | Path = "instructor", t0: float = 0.0) -> Iterator[Utterance]:
    """Utterances from a live microphone, via ALSA's ``arecord`` (Debian package alsa-utils).

    Raises ``RuntimeError`` at once, before any audio, when ``arecord`` is missing or cannot
    record (no device, busy device, bad name).  The utterances stop when the returned generator
    is closed.  Times are seconds since recording started + ``t0``.
    """
    exe = shutil.which("arecord")
    if exe is None:
        raise RuntimeError("'arecord' not found: install the Debian package 'alsa-utils' for microphone input")
    cmd = [exe, "-q", "-t", "raw", "-f", "S16_LE", "-c", "1", "-r", str(SAMPLE_RATE)]
    if device:
        cmd += ["-D", device]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        proc.wait(timeout=0.3)  # a device it cannot open: arecord exits at once
    except subprocess.TimeoutExpired:
        return _recorded(proc, lm, t0)
    lines = [ln.strip() for ln in proc.stderr.read().decode(errors="replace").splitlines() if ln.strip()]
    # ALSA explains itself over many lines; arecord's own last line says what failed
    raise RuntimeError(f"arecord could not record{' from ' + device if device else ''}: "
                       f"{lines[-1] if lines else 'exit code ' + str(proc.returncode)}")


def _recorded(proc: subprocess.Popen, lm, t0: float) -> Iterator[Utterance]:
    try:
        yield from transcribe_stream(proc.stdout, lm=lm, t0=t0)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=5)


# ---------------------------------------------------------- external recognisers
def utterance_from_message(msg: Mapping) -> Utterance:
    """A transcript message from an external recogniser -> Utterance.

    Accepted: ``{"text": str, "start": s, "end": s}``, or ``"t"`` (end time) with an optional
    ``"duration"``; ``"transcript"`` may stand for ``"text"``.  Raises ``ValueError`` on
    anything malformed (missing/empty text, non-finite or negative times, end before start)
    so a network source can count and drop it.
    """
    if not isinstance(msg, Mapping):
        raise ValueError("transcript message must be a JSON object")
    text = msg.get("text", msg.get("transcript"))
    if not isinstance(text, str) or not text.strip():
        raise ValueError("transcript message needs a non-empty 'text'")
    if len(text) > 2000:
        raise ValueError("transcript text longer than 2000 characters")

    def num(key):
        v = msg.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"'{key}' must be a finite number")
        return float(v)

    if "start" in msg or "end" in msg:
        start, end = num("start"), num("end")
    elif "t" in msg:
        end = num("t")
        start = end - (num("duration") if "duration" in msg else 0.0)
    else:
        raise ValueError("transcript message needs 'start' and 'end' (or 't') times")
    if start < 0 or end < start:
        raise ValueError(f"bad times: start {start}, end {end}")
    return Utterance(" ".join(text.split()), start, end)


def utterances_from_messages(msgs: Iterable[Mapping]) -> tuple[list[Utterance], int]:
    """Many messages -> (valid Utterances sorted by end time, number dropped as malformed)."""
    out, dropped = [], 0
    for m in msgs:
        try:
            out.append(utterance_from_message(m))
        except ValueError:
            dropped += 1
    out.sort(key=lambda u: u.end)
    return out, dropped


# ------------------------------------------------------------- language model
def _words(sentence: str) -> list[str]:
    return re.findall(r"[a-z][a-z']*", sentence.lower().replace("-", " "))


def build_lm(sentences: Sequence[str], lm_path: str | Path = INSTRUCTOR_LM, dict_path: str | Path = INSTRUCTOR_DICT,
             discount: float = 0.5) -> dict:
    """Write an ARPA trigram LM (interpolated absolute discounting) and its dictionary.

    Words missing from pocketsphinx's CMU dictionary are left out of the vocabulary.
    Returns {"vocabulary": n, "skipped_words": [...], "bigrams": n, "trigrams": n}.
    """
    from pocketsphinx import get_model_path

    pron: dict[str, list[str]] = defaultdict(list)
    with open(Path(get_model_path()) / "en-us" / "cmudict-en-us.dict", encoding="utf-8") as fh:
        for line in fh:
            parts = line.split()
            if parts:
                pron[parts[0].split("(")[0]].append(" ".join(parts[1:]))
    skipped: set[str] = set()
    corpus: list[list[str]] = []
    for s in sentences:
        ws = []
        for w in _words(s):
            if w in pron:
                ws.append(w)
            else:
                skipped.add(w)
        if ws:
            corpus.append(["<s>", *ws, "</s>"])
    c1: Counter = Counter()
    c2: Counter = Counter()
    c3: Counter = Counter()
    for ws in corpus:
        c1.update(ws[1:])
        c2.update(zip(ws[:-1], ws[1:]))
        c3.update(zip(ws[:-2], ws[1:-1], ws[2:]))
    vocab = sorted(set(c1) | {"<s>"})
    total = sum(c1.values())
    p1 = {w: (c1[w] + 0.5) / (total + 0.5 * len(vocab)) for w in vocab}
    p1["<s>"] = 0.0

    def interp(counts: Counter, hist_len: int, lower):
        """P(w|h) for seen n-grams = max(c-D,0)/c(h) + D*N1+(h)/c(h) * P_lower(w|h')."""
        ctx: Counter = Counter()
        types: Counter = Counter()
        for g, c in counts.items():
            ctx[g[:hist_len]] += c
            types[g[:hist_len]] += 1
        probs = {g: (c - discount) / ctx[g[:hist_len]] + discount * types[g[:hist_len]] / ctx[g[:hist_len]] * lower(g[1:])
                 for g, c in counts.items()}
        return probs

    def low1(g):
        return p1[g[-1]]

    p2 = interp(c2, 1, low1)

    def low2(g):
        return p2.get(g, None) or _backoff_prob(g)

    def _backoff_prob(g):
        return bow1[g[0]] * p1[g[1]]

    # backoff weights: bow(h) = (1 - sum_seen P(w|h)) / (1 - sum_seen P_lower(w|h'))
    def bows(probs, lower_of, hist_len):
        num: dict = defaultdict(lambda: 1.0)
        den: dict = defaultdict(lambda: 1.0)
        for g, p in probs.items():
            h = g[:hist_len]
            num[h] -= p
            den[h] -= lower_of(g[1:])
        return {h: max(num[h], 1e-9) / max(den[h], 1e-9) for h in num}

    bow1 = bows(p2, lambda g: p1[g[-1]], 1)
    bow1 = {h[0]: v for h, v in bow1.items()}
    p3 = interp(c3, 2, low2)
    bow2 = bows(p3, low2, 2)

    def lg(p):
        return math.log10(max(p, 1e-99))

    lines = ["\\data\\", f"ngram 1={len(vocab)}", f"ngram 2={len(p2)}", f"ngram 3={len(p3)}", "", "\\1-grams:"]
    for w in vocab:
        p = -99.0 if w == "<s>" else lg(p1[w])
        lines.append(f"{p:.4f} {w} {lg(bow1.get(w, 1.0)):.4f}")
    lines += ["", "\\2-grams:"]
    for g in sorted(p2):
        lines.append(f"{lg(p2[g]):.4f} {g[0]} {g[1]} {lg(bow2.get(g, 1.0)):.4f}")
    lines += ["", "\\3-grams:"]
    for g in sorted(p3):
        lines.append(f"{lg(p3[g]):.4f} {' '.join(g)}")
    lines += ["", "\\end\\", ""]
    Path(lm_path).write_text("\n".join(lines), encoding="utf-8")
    with open(dict_path, "w", encoding="utf-8") as fh:
        for w in vocab:
            if w in ("<s>", "</s>"):
                continue
            for i, ph in enumerate(pron[w]):
                fh.write(f"{w} {ph}\n" if i == 0 else f"{w}({i + 1}) {ph}\n")
    return {"vocabulary": len(vocab) - 2, "skipped_words": sorted(skipped), "bigrams": len(p2), "trigrams": len(p3)}
