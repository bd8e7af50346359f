"""Speech to text, offline: WAV file or microphone -> :class:`~stargazer.cues.state.Utterance`.

Audio goes through pocketsphinx's voice-activity segmenter, and each speech segment is
decoded with pocketsphinx's bundled US-English acoustic model::

    utts = transcribe_wav("take.wav")               # [Utterance(text, start, end), ...]
    utts = transcribe_wav("take.wav", lm="general") # pocketsphinx's general English LM
    for u in transcribe_stream(proc.stdout):        # raw 16 kHz mono s16le, e.g. `arecord`
        print(u.start, u.text)
    for u in microphone():                          # `arecord` on the default ALSA device (`stargazer listen`)
        ...

Decoding (:class:`Decoding`).  Added for #11 (the first and the last are on by default):

* **A noise floor.**  Digital silence (exact zeros, as in synthesised or gated audio) gives
  pocketsphinx's features log-energies of minus infinity, and the words next to it are lost.
  Each segment gets Gaussian noise of ``noise_floor`` LSB (4 LSB, about -78 dBFS: below any
  microphone's own noise, so real recordings are unchanged), seeded by the segment's samples
  so the same audio always gives the same text.  On espeak-ng's male voices this alone
  doubles word accuracy.
* **Command phrases beside the LM** (``Decoding(commands=True)``, ``stargazer listen
  --commands``): each segment is decoded a second time by a keyphrase search for the phrases
  in :mod:`stargazer.cues.grammar`, and a phrase spotted there replaces the LM words it
  overlaps (:func:`stargazer.cues.grammar.merge`); the intent classifier still judges the
  merged text.  Off by default: with thresholds chosen on ``speech_holdout.tsv`` it raised
  intent accuracy there by 0.01 but not at all on ``speech_dev.tsv`` (0.770 both, 252 clips),
  and it turns garbled none sentences into commands ("close up" spotted as "close look").

* **n-best transcripts** (``Decoding(nbest=40)``, ``stargazer listen --nbest 40``): the
  utterance also carries pocketsphinx's ``nbest`` best hypotheses, grouped by text and
  weighted by their share of the paths (:attr:`Utterance.alternatives`), and the intent is
  judged over all of them (:mod:`stargazer.cues.nbest`).  ``stargazer listen`` does this by
  default (``--nbest 40``); ``Decoding`` itself keeps ``nbest=0``, since the judging costs one
  classifier pass per distinct transcript (about 20 for 40 paths: 92 ms CPU p50 on an idle
  core, ~0.5 s on a loaded 2-core machine).

* **A lighter language model** (``lm_weight`` 4.5, pocketsphinx's ``-lw``, default 6.5): the
  instructor LM knows command phrases well, and at full weight it makes them up in garbled
  speech.  With the 10-best judge of :mod:`stargazer.cues.nbest`, 72 clips each
  (voices x speeds x noise as in ``stargazer bench cues``): ``speech_dev.tsv`` intent
  0.764 -> 0.778, wrong cues 8 -> 5; ``speech_unseen.tsv`` 0.889 -> 0.889, 3 -> 2;
  ``speech_fresh.tsv`` 0.764 -> 0.806, 4 -> 2.  Weight 9 instead: unseen 0.889 (5 wrong),
  fresh 0.750 (6).  (Those figures came from decoders that carried their cepstral mean from
  clip to clip; see below.  Each clip as its own stream, 10-best judge, lw 4.5, 72 clips:
  unseen 0.875 / 4 wrong, fresh 0.792 / 3, blind 0.806 / 7, dev 0.778 / 5, holdout 0.792 / 3;
  at weight 6.5 instead: 0.917 / 1, 0.778 / 4, 0.778 / 10, 0.750 / 6, 0.778 / 4, so 4.5 stays.)

* **One cepstral mean per stream.**  pocketsphinx adapts its cepstral mean (live CMN) at every
  utterance, and ``set_cmn`` alone leaves the running sums in place, so a shared decoder heard
  a clip differently depending on what it had decoded before (the bench's figures moved with
  the order of its clips and decodings: 2 of 6 clips changed text in reverse order).  Each
  pass now rebuilds the feature state (``reinit_feat``, 0.2 ms) and starts from the stream's
  own mean: the decoder's initial one for the first segment, then the mean after the previous
  segment of the same stream.  A microphone stream adapts as before.

``PREVIOUS`` is the decoding before #11 (LM only, no floor): ``stargazer bench cues`` prints it
beside ours.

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
import os
import re
import shutil
import subprocess
import threading
import wave
import tempfile
import zlib
from collections import Counter, defaultdict
from dataclasses import dataclass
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
_KWS = "commands"


@dataclass(frozen=True)
class Decoding:
    """How each speech segment is decoded (see the module docstring)."""

    #: Gaussian noise (LSB of int16) added to each segment; 0 = none
    noise_floor: float = 4.0
    #: decode a second time with the command keyphrases and merge them into the LM's words
    #: (off by default: on held-out speech it gained no intent accuracy and added wrong cues)
    commands: bool = False
    #: keep this many best hypotheses per segment as ``Utterance.alternatives`` (0 = the best only)
    nbest: int = 0
    #: language-model weight against the acoustic model (pocketsphinx ``-lw``; None = its 6.5)
    lm_weight: float | None = 4.5


#: the decoding before #11: the LM alone, on the raw samples, at pocketsphinx's LM weight
PREVIOUS = Decoding(noise_floor=0.0, commands=False, lm_weight=None)
DEFAULT = Decoding()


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
def _decoder(lm: str | Path, lm_weight: float | None = None):
    """(decoder, has keyphrases, initial cepstral mean): one pocketsphinx Decoder per language
    model and LM weight, per process (loading takes ~1 s), with the command keyphrase search
    added beside the LM (activated only while spotting)."""
    from pocketsphinx import Decoder

    from . import grammar

    key = (str(lm), lm_weight)
    with _LOCK:
        if key not in _DECODERS:
            extra = {} if lm_weight is None else {"lw": float(lm_weight)}
            if key[0] == "general":
                d = Decoder(samprate=SAMPLE_RATE, loglevel="FATAL", **extra)
            elif key[0] == "instructor":
                d = Decoder(samprate=SAMPLE_RATE, loglevel="FATAL", lm=str(INSTRUCTOR_LM), dict=str(INSTRUCTOR_DICT), **extra)
            else:
                d = Decoder(samprate=SAMPLE_RATE, loglevel="FATAL", lm=key[0], **extra)
            # every word of a phrase must be in the dictionary (the general one has them all)
            usable = [c for c in grammar.COMMANDS if all(d.lookup_word(w) for w in c.phrase.split())]
            if usable:
                fd, path = tempfile.mkstemp(suffix=".kws", text=True)
                try:
                    with os.fdopen(fd, "w") as fh:
                        fh.write(grammar.keyphrase_list(usable))
                    d.add_kws(_KWS, path)
                finally:
                    os.unlink(path)
            _DECODERS[key] = (d, bool(usable), d.get_cmn())
        return _DECODERS[key]


def _with_floor(pcm: np.ndarray, sd: float) -> np.ndarray:
    if sd <= 0:
        return pcm
    rng = np.random.default_rng(zlib.crc32(pcm.tobytes()))
    return np.clip(np.round(pcm + rng.normal(0.0, sd, len(pcm))), -32768, 32767).astype(np.int16)


def _run(d, raw: bytes, search: str | None, cmn: str):
    """Decode ``raw`` from the cepstral mean ``cmn``: the feature state is rebuilt first (0.2 ms),
    since ``set_cmn`` alone leaves the live CMN's running sums of earlier audio in place."""
    d.reinit_feat()
    d.set_cmn(cmn)
    d.activate_search(search)
    d.start_utt()
    d.process_raw(raw, full_utt=True)
    d.end_utt()


def _segments(d):
    from .grammar import Word

    out = []
    for s in d.seg() or ():
        w = s.word.strip()
        if w and not w.startswith(("<", "[")):
            out.append(Word(re.sub(r"\(\d+\)$", "", w), int(s.start_frame), int(s.end_frame)))
    return out


def _alternatives(d, best: str, n: int) -> tuple[tuple[str, float], ...]:
    """The ``n`` best paths of the last decoding grouped by text, each with its share of the
    paths (the best transcript is always among them), heaviest first.  Shares, not the path
    scores: pocketsphinx's n-best scores lie within a few hundred log units of each other, and
    weighting by them changed nothing on ``speech_dev.tsv``."""
    import itertools

    count: Counter = Counter()
    for h in itertools.islice(d.nbest() or (), n):
        if h is not None and h.hypstr.strip():
            count[" ".join(h.hypstr.split())] += 1
    if best and best not in count:
        count[best] = max(count.values(), default=1)
    total = sum(count.values())
    return tuple((t, c / total) for t, c in count.most_common())


def _decode(pcm: bytes | np.ndarray, lm: str | Path, decoding: Decoding = DEFAULT,
            cmn: str | None = None) -> tuple[str, tuple, str]:
    """(transcript, alternatives, cepstral mean after it) of one speech segment, decoded from
    the cepstral mean ``cmn`` (None: the decoder's initial one); alternatives are empty unless
    ``decoding.nbest``.

    pocketsphinx adapts its cepstral mean (live CMN) at every utterance it decodes, so a shared
    decoder's text for a segment would depend on whatever audio it decoded before (another
    stream, another decoding of the bench, the keyphrase pass).  The mean is therefore kept by
    the caller, one per audio stream, and set before each pass."""
    from . import grammar

    x = np.frombuffer(pcm, np.int16) if isinstance(pcm, (bytes, bytearray, memoryview)) else np.asarray(pcm, np.int16)
    raw = _with_floor(x, decoding.noise_floor).tobytes()
    d, has_kws, cmn0 = _decoder(lm, decoding.lm_weight)
    start = cmn if cmn is not None else cmn0
    with _LOCK:
        _run(d, raw, None, start)
        after = d.get_cmn()
        hyp = d.hyp()
        text = " ".join(hyp.hypstr.split()) if hyp is not None else ""
        alts = _alternatives(d, text, decoding.nbest) if decoding.nbest > 0 else ()
        if not (decoding.commands and has_kws):
            return text, alts, after
        words = _segments(d)
        _run(d, raw, _KWS, start)   # the keyphrase pass hears the segment as the LM pass did
        spots = _segments(d)
        d.activate_search(None)
    return (grammar.merge(words, spots) if spots else text), alts, after


def transcribe_stream(stream: BinaryIO, *, lm: str | Path = "instructor", t0: float = 0.0,
                      vad_mode: int = 0, decoding: Decoding = DEFAULT) -> Iterator[Utterance]:
    """Raw 16 kHz mono 16-bit PCM from a file-like -> Utterances, yielded as each one ends.

    Empty recognitions (noise) are skipped.  ``vad_mode`` 0-3 is the segmenter's
    aggressiveness (3 drops the most non-speech).  The recogniser's cepstral mean adapts from
    segment to segment of this stream and starts afresh for each stream, so the same audio
    always gives the same text, whatever was decoded before it.
    """
    from pocketsphinx import Segmenter

    seg = Segmenter(sample_rate=SAMPLE_RATE, vad_mode=vad_mode)
    cmn = None
    for s in seg.segment(stream):
        text, alts, cmn = _decode(s.pcm, lm, decoding, cmn)
        if text:
            yield Utterance(text, t0 + float(s.start_time), t0 + float(s.end_time), alternatives=alts)


def transcribe_pcm(samples: np.ndarray, *, lm: str | Path = "instructor", t0: float = 0.0,
                   decoding: Decoding = DEFAULT) -> list[Utterance]:
    """int16 samples at 16 kHz -> Utterances."""
    pcm = with_closing_silence(samples)
    return list(transcribe_stream(io.BytesIO(pcm.tobytes()), lm=lm, t0=t0, decoding=decoding))


def with_closing_silence(samples: np.ndarray) -> np.ndarray:
    """int16 samples + half a second of silence, so the segmenter closes a segment that runs to the end."""
    return np.concatenate([np.asarray(samples, np.int16), np.zeros(SAMPLE_RATE // 2, np.int16)])


def transcribe_wav(path: str | Path, *, lm: str | Path = "instructor", t0: float = 0.0,
                   decoding: Decoding = DEFAULT) -> list[Utterance]:
    """A WAV file (any rate/channels) -> Utterances with start/end seconds (+ ``t0``)."""
    return transcribe_pcm(read_wav(path), lm=lm, t0=t0, decoding=decoding)


def microphone(*, device: str | None = None, lm: str | Path = "instructor", t0: float = 0.0,
               decoding: Decoding = DEFAULT) -> Iterator[Utterance]:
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
        return _recorded(proc, lm, t0, decoding)
    lines = [ln.strip() for ln in proc.stderr.read().decode(errors="replace").splitlines() if ln.strip()]
    # ALSA explains itself over many lines; arecord's own last line says what failed
    raise RuntimeError(f"arecord could not record{' from ' + device if device else ''}: "
                       f"{lines[-1] if lines else 'exit code ' + str(proc.returncode)}")


def _recorded(proc: subprocess.Popen, lm, t0: float, decoding: Decoding) -> Iterator[Utterance]:
    try:
        yield from transcribe_stream(proc.stdout, lm=lm, t0=t0, decoding=decoding)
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
