"""Synthesised spoken test sets: espeak-ng voices, speeds and workshop noise, for the ASR figures.

Each labelled sentence is spoken by every voice; the speed and the noise level rotate over the
sentences (a Latin square), so every voice meets every speed and every noise level::

    from stargazer.cues.spoken import spoken_set
    for clip in spoken_set(rows, progress=print):   # rows: LabelledSentence from read_speech_tsv
        clip.voice, clip.speed, clip.snr_db, clip.pcm  # 'en+m3', 170, 15.0, int16 at 16 kHz

Noise is workshop-like (:func:`workshop_noise`: pink noise, a 100 Hz motor hum with its
harmonics, and decaying taps of a tool on the bench), mixed with ``sox -m`` at the given SNR
(speech power over its loud samples against the noise power); without ``sox`` the same mix is
done in numpy.  Each clip has 0.4 s of silence (or noise) before and after the speech.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import wave
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

VOICES: tuple[str, ...] = ("en-us", "en+m3", "en+f2")
SPEEDS: tuple[int, ...] = (140, 170, 200)
#: noise levels: None = clean, else the SNR in dB
SNRS: tuple[float | None, ...] = (None, 20.0, 15.0, 10.0)
RATE = 16000
PAD_S = 0.4


@dataclass(frozen=True)
class Clip:
    label: str
    sentence: str
    voice: str
    speed: int
    snr_db: float | None
    pcm: np.ndarray  # int16, 16 kHz mono

    @property
    def noise(self) -> str:
        return "clean" if self.snr_db is None else f"{self.snr_db:g} dB"


def synthesise(text: str, path: str | Path, voice: str = "en-us", speed: int = 140) -> Path:
    """espeak-ng -> WAV (22.05 kHz mono); raises FileNotFoundError without espeak-ng."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        raise FileNotFoundError("espeak-ng not found (Debian package espeak-ng)")
    subprocess.run([exe, "-v", voice, "-s", str(speed), "-w", str(path), text], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60)
    return Path(path)


def workshop_noise(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` samples (16 kHz, unit-ish power) of workshop noise: pink noise, a 100 Hz motor hum
    with four harmonics, and 1.5 tool taps a second (decaying white bursts)."""
    w = rng.standard_normal(n + 4096)
    f = np.fft.rfftfreq(len(w), 1 / RATE)
    f[0] = f[1]
    pink = np.fft.irfft(np.fft.rfft(w) / np.sqrt(f), len(w))[:n]
    pink /= pink.std() or 1.0
    t = np.arange(n) / RATE
    x = pink + sum(0.3 / k * np.sin(2 * np.pi * 100 * k * t + rng.uniform(0, 2 * np.pi)) for k in range(1, 6))
    burst = 800
    for _ in range(max(1, int(n / RATE * 1.5))):
        i = int(rng.integers(0, max(1, n - burst)))
        x[i:i + burst] += 6 * rng.standard_normal(len(x[i:i + burst])) * np.exp(-np.arange(len(x[i:i + burst])) / 120)
    return x


def noise_gain(speech: np.ndarray, noise: np.ndarray, snr_db: float) -> float:
    """The factor on ``noise`` that puts it ``snr_db`` below the speech (power of loud samples)."""
    s = np.asarray(speech, np.float64)
    loud = s[np.abs(s) > 300]
    ps = float(np.mean((loud if len(loud) else s) ** 2))
    return float(np.sqrt(ps / 10 ** (snr_db / 10) / max(float(np.mean(np.asarray(noise, np.float64) ** 2)), 1e-12)))


def _write32(path: Path, x: np.ndarray) -> None:
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(4)
        w.setframerate(RATE)
        w.writeframes(np.clip(np.round(x * 65536), -2 ** 31, 2 ** 31 - 1).astype("<i4").tobytes())


def mix(speech: np.ndarray, noise: np.ndarray, snr_db: float, tmp: str | Path | None = None) -> np.ndarray:
    """int16 speech + noise at ``snr_db`` -> int16, mixed by ``sox -m`` (numpy if sox is missing)."""
    from .asr import read_wav

    g = noise_gain(speech, noise, snr_db)
    exe = shutil.which("sox")
    if exe is None:
        return np.clip(np.round(np.asarray(speech, np.float64) + g * noise), -32768, 32767).astype(np.int16)
    with tempfile.TemporaryDirectory(dir=tmp) as d:
        a, b, o = Path(d) / "speech.wav", Path(d) / "noise.wav", Path(d) / "mix.wav"
        _write32(a, np.asarray(speech, np.float64))
        _write32(b, np.asarray(noise, np.float64))
        subprocess.run([exe, "-q", "-m", "-v", "1", str(a), "-v", f"{g:.6f}", str(b), "-b", "16", "--no-dither", str(o)],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60)
        return read_wav(o)


def spoken_set(rows: Sequence, voices: Sequence[str] = VOICES, speeds: Sequence[int] = SPEEDS,
               snrs: Sequence[float | None] = SNRS, seed: int = 0,
               progress: Callable[[int, int], None] | None = None) -> Iterator[Clip]:
    """Every row (``.label``, ``.sentence``) spoken by every voice; speed and noise rotate."""
    from .asr import read_wav

    rng = np.random.default_rng(seed)
    pad = np.zeros(int(PAD_S * RATE), np.int16)
    total = len(rows) * len(voices)
    with tempfile.TemporaryDirectory() as d:
        for i, r in enumerate(rows):
            for j, v in enumerate(voices):
                speed = speeds[(i + j) % len(speeds)]
                snr = snrs[(i // len(speeds) + j) % len(snrs)]
                pcm = np.concatenate([pad, read_wav(synthesise(r.sentence, Path(d) / "s.wav", v, speed)), pad])
                if snr is not None:
                    pcm = mix(pcm, workshop_noise(len(pcm), rng), snr, d)
                if progress is not None:
                    progress(i * len(voices) + j + 1, total)
                yield Clip(r.label, r.sentence, v, speed, snr, pcm)
