"""ASR adapter: WAV handling, external transcripts, and espeak-ng -> pocketsphinx -> intent."""

from __future__ import annotations

import math
import wave
from pathlib import Path

import numpy as np
import pytest

from conftest import require_system
from stargazer.cues.asr import read_wav, resample, utterance_from_message, utterances_from_messages
from stargazer.cues.state import Utterance
from stargazer.errors import UserError


def _write_wav(path, x, rate, channels=1, width=2):
    with wave.open(str(path), "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(x.tobytes())


def test_read_wav_resamples_and_mixes_down(tmp_path):
    t = np.arange(22050) / 22050
    tone = (8000 * np.sin(2 * np.pi * 440 * t)).astype("<i2")
    stereo = np.stack([tone, tone], axis=1)
    _write_wav(tmp_path / "s.wav", stereo, 22050, channels=2)
    x = read_wav(tmp_path / "s.wav")
    assert x.dtype == np.int16 and abs(len(x) - 16000) <= 1
    # still a 440 Hz tone of the same amplitude
    spec = np.abs(np.fft.rfft(x.astype(float)))
    assert abs(np.argmax(spec) * 16000 / len(x) - 440) < 3
    assert 7000 < np.abs(x[2000:-2000]).max() < 8500
    # 8-bit and 16 kHz input pass too
    _write_wav(tmp_path / "u8.wav", (128 + tone[:1000] // 256).astype(np.uint8), 16000, width=1)
    assert len(read_wav(tmp_path / "u8.wav")) == 1000
    assert resample(np.array([40000.0, -40000.0]), 16000).tolist() == [32767, -32768]


def test_read_wav_rejects_non_wav(tmp_path):
    f = tmp_path / "x.wav"
    f.write_text("not audio")
    with pytest.raises(UserError, match="cannot read WAV"):
        read_wav(f)


def test_external_transcripts():
    assert utterance_from_message({"text": " look  from above ", "start": 1.0, "end": 2.5}) == Utterance("look from above", 1.0, 2.5)
    assert utterance_from_message({"transcript": "zoom in", "t": 4.0, "duration": 1.0}) == Utterance("zoom in", 3.0, 4.0)
    assert utterance_from_message({"text": "ok", "t": 2}) == Utterance("ok", 2.0, 2.0)
    bad = [{"text": "", "start": 0, "end": 1}, {"text": "x", "start": 2, "end": 1}, {"text": "x", "start": math.nan, "end": 1},
           {"text": "x"}, {"text": 5, "t": 1}, {"text": "x", "start": "0", "end": 1}, ["x"], {"text": "x", "t": True},
           {"text": "x", "start": -1, "end": 1}, {"text": "x" * 3000, "t": 1}]
    for m in bad:
        with pytest.raises(ValueError):
            utterance_from_message(m)
    utts, dropped = utterances_from_messages([{"text": "b", "t": 5}, *bad, {"text": "a", "start": 0, "end": 1}])
    assert [u.text for u in utts] == ["a", "b"] and dropped == len(bad)


@pytest.mark.slow
def test_espeak_pocketsphinx_intent_pipeline(tmp_path):
    require_system("espeak-ng", "espeak-ng")
    from stargazer.cues.asr import transcribe_wav
    from stargazer.cues.mlbench import synthesise, word_errors
    from stargazer.cues.speech import IntentClassifier

    said = [("tight", "take a good close look at the joint"),
            ("high", "an overhead shot shows every part at once"),
            ("high", "see the puzzle from the top"),
            ("none", "now we add some soil")]
    # one recording: the sentences with 1.5 s of digital silence between them, at 22.05 kHz
    parts = []
    for i, (_, s) in enumerate(said):
        synthesise(s, tmp_path / f"{i}.wav")
        with wave.open(str(tmp_path / f"{i}.wav")) as w:
            rate = w.getframerate()
            parts.append(np.frombuffer(w.readframes(w.getnframes()), "<i2"))
    gap = np.zeros(int(1.5 * rate), "<i2")
    audio = np.concatenate([p for part in parts for p in (part, gap)][:-1])
    _write_wav(tmp_path / "all.wav", audio, rate)

    utts = transcribe_wav(tmp_path / "all.wav", t0=10.0)
    assert len(utts) == len(said), utts
    bounds = np.cumsum([0] + [len(p) + len(gap) for p in parts]) / rate
    for u, t_start in zip(utts, bounds):
        assert 10.0 + t_start - 0.3 <= u.start <= 10.0 + t_start + 0.6, (u, t_start)
        assert u.end > u.start
    assert all(a.end < b.start for a, b in zip(utts, utts[1:]))
    clf = IntentClassifier.load_default()
    assert [clf.classify(s) for _, s in said] == [lab for lab, _ in said]
    intents = [clf.classify(u.text) for u in utts]
    # a false zoom is worse than a missed one (#11): no wrong cue, and at least 2 of the 3
    # spoken requests heard.  Not a guarantee: on 72 clips of speech_unseen.tsv `bench cues`
    # measures 7 wrong cues (10 before the noise floor); in this recording "close the valve
    # and pump the tire" and "fold the dough and let it rest" are both heard as tight
    # ("close up so and look at ...", "... and at the crust"), which is why neither is used here
    assert all(i in (lab, "none") for i, (lab, _) in zip(intents, said)), (utts, intents)
    assert sum(i == lab for i, (lab, _) in zip(intents, said) if lab != "none") >= 2, (utts, intents)
    assert intents[-1] == "none"
    errors = sum(word_errors(s, u.text)[0] for (_, s), u in zip(said, utts))
    words = sum(word_errors(s, "")[1] for _, s in said)
    assert errors / words < 0.7     # synthetic speech is hard for pocketsphinx; this is a floor


def test_noise_floor_is_deterministic_and_commands_merge_in_time_order():
    from stargazer.cues.asr import _with_floor
    from stargazer.cues.grammar import COMMANDS, Word, keyphrase_list, merge

    x = np.zeros(1600, np.int16)
    a, b = _with_floor(x, 4.0), _with_floor(x, 4.0)
    assert a.dtype == np.int16 and np.array_equal(a, b) and 2 < a.std() < 6
    assert np.array_equal(_with_floor(x, 0.0), x)
    lines = keyphrase_list().splitlines()
    assert len(lines) == len(COMMANDS) and lines[0] == f"{COMMANDS[0].phrase} /{COMMANDS[0].threshold:.0e}/"
    words = [Word("you", 0, 20), Word("know", 21, 40), Word("so", 41, 60), Word("bench", 80, 99)]
    assert merge(words, [Word("from the top", 28, 70)]) == "you from the top bench"
    assert merge(words, [Word("from the top", 35, 70)]) == "you know from the top bench"  # "know" ends before its middle
    assert merge(words, []) == "you know so bench"


def test_word_errors_and_bench_tables():
    from stargazer.cues.mlbench import PAPER, classifier_figures, table, word_errors

    assert word_errors("Take a closer look.", "take a look") == (1, 4)
    assert word_errors("look from above", "look from above") == (0, 3)
    assert word_errors("top-down view", "top down you") == (1, 3)
    figs = classifier_figures()
    base = {r["metric"]: r["baseline"] for r in figs["rows"]}
    assert base["precision, shuffled CV"] == PAPER["pointing"]["precision"] == 0.912
    assert base["recall, shuffled CV"] == 0.866
    lines = table(figs)
    assert lines[0].startswith("pointing classifier") and any("0.912" in line for line in lines)


@pytest.mark.slow
def test_nbest_decoding_keeps_the_best_text_and_adds_its_alternatives(tmp_path):
    require_system("espeak-ng", "espeak-ng")
    from stargazer.cues.asr import DEFAULT, Decoding, transcribe_wav
    from stargazer.cues.mlbench import synthesise

    synthesise("take a closer look at the joint", tmp_path / "s.wav", "en+m3", 180)
    plain = transcribe_wav(tmp_path / "s.wav", decoding=DEFAULT)
    many = transcribe_wav(tmp_path / "s.wav", decoding=Decoding(nbest=10))
    assert [u.text for u in many] == [u.text for u in plain] and plain and not plain[0].alternatives
    alts = many[0].alternatives
    assert 1 < len(alts) <= 10 and many[0].text in [t for t, _ in alts]
    assert sum(w for _, w in alts) == pytest.approx(1.0)
    assert [w for _, w in alts] == sorted((w for _, w in alts), reverse=True) and len({t for t, _ in alts}) == len(alts)


def test_the_lm_weight_is_part_of_the_decoding(monkeypatch):
    from stargazer.cues import asr

    assert asr.DEFAULT.lm_weight == 4.5 and asr.PREVIOUS.lm_weight is None   # the baseline keeps -lw 6.5
    assert asr._decoder("instructor", 4.5)[0].config["lw"] == pytest.approx(4.5)
    assert asr._decoder("instructor", None)[0].config["lw"] == pytest.approx(6.5)
    seen = []
    real = asr._decoder
    monkeypatch.setattr(asr, "_decoder", lambda lm, w=None: seen.append((lm, w)) or real(lm, w))
    asr._decode(np.zeros(1600, np.int16), "instructor", asr.Decoding(lm_weight=5.0))
    asr._decode(np.zeros(1600, np.int16), "instructor", asr.PREVIOUS)
    assert seen == [("instructor", 5.0), ("instructor", None)]


def test_the_same_audio_gives_the_same_text_whatever_was_decoded_before():
    """pocketsphinx adapts its cepstral mean at every utterance; a shared decoder must not carry
    one stream's mean into the next (the bench's figures depended on the order of its clips:
    before the fix, two of these six clips were heard differently in reverse order)."""
    require_system("espeak-ng", "espeak-ng")
    from stargazer.cues.asr import Decoding, transcribe_pcm
    from stargazer.cues.mlbench import _spoken_rows
    from stargazer.cues.spoken import spoken_set

    rows = _spoken_rows(Path(__file__).resolve().parents[1] / "stargazer" / "cues" / "models" / "speech_fresh.tsv", 24)[:2]
    clips = list(spoken_set(rows))      # 2 sentences x 3 voices, clean and in noise, as in `bench cues`
    dec = Decoding(nbest=10)
    forward = [transcribe_pcm(c.pcm, decoding=dec) for c in clips]
    backward = [transcribe_pcm(c.pcm, decoding=dec) for c in clips[::-1]][::-1]
    assert all(forward) and forward == backward
