"""``stargazer listen``: hear the instructor offline and send what they say to a live session.

The prototype sent its audio to a cloud recogniser. Here pocketsphinx transcribes on the
machine with the microphone (:mod:`stargazer.cues.asr`), and each utterance goes to the
session's JSON UDP input as ``{"type": "utterance", "text", "start", "end"}``, where the speech
cues (take a closer look, look from the top, back to normal) are classified as usual::

    stargazer run --source udp --out live/                    # the session, listening on 12350
    stargazer listen                                          # the microphone (ALSA `arecord`)
    stargazer listen --device plughw:1                        # another ALSA capture device
    arecord -t raw -f S16_LE -c 1 -r 16000 | stargazer listen --raw -   # any 16 kHz s16le stream
    stargazer listen --wav take.wav --to 192.168.1.20:12350   # a recording, at its own pace

With ``--nbest N`` the intent is judged here, over pocketsphinx's N best transcripts
(:mod:`stargazer.cues.nbest`), and sent with the utterance as ``"intent"``, so the session
does not classify it again.  Each utterance is printed as it is heard. A WAV file is played at its own pace (``--fast``
sends as soon as each utterance is decoded), because the session stamps an utterance with
its arrival time.
"""

from __future__ import annotations

import argparse
import io
import json
import socket
import sys
import time
from typing import BinaryIO

from .nbest import PATHS as _PATHS


def _address(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT such as 127.0.0.1:12350, got '{text}'")
    return host, int(port)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--device", metavar="DEV", help="ALSA capture device for `arecord -D` (default: the default device)")
    src.add_argument("--wav", metavar="FILE", help="transcribe a WAV file (any rate and channels) instead of a microphone")
    src.add_argument("--raw", metavar="FILE", help="raw 16 kHz mono s16le audio from FILE, or - for stdin")
    parser.add_argument("--to", type=_address, default=("127.0.0.1", 12350), metavar="HOST:PORT",
                        help="the session's JSON UDP input (default 127.0.0.1:12350, `run --source udp`)")
    parser.add_argument("--no-send", action="store_true", help="only print what was heard (check a microphone)")
    parser.add_argument("--fast", action="store_true", help="--wav/--raw FILE: do not play the audio at its own pace")
    parser.add_argument("--lm", default="instructor",
                        help="language model: instructor (default, instructor speech), general, or an ARPA file")
    parser.add_argument("--commands", action="store_true",
                        help="also spot the command phrases of stargazer.cues.grammar beside the LM (off: on held-out "
                             "speech it added wrong cues and no accuracy)")
    parser.add_argument("--nbest", type=int, default=_PATHS, metavar="N",
                        help="judge the intent here over pocketsphinx's N best transcripts and send it with the "
                             "utterance (default 40: it cut wrong cues on 3 of 4 spoken test files, 56 -> 40 in "
                             "all, for ~0.1 s CPU per utterance on an idle core; 0: send the text only and let "
                             "the session classify it)")
    parser.add_argument("--quiet", action="store_true", help="print nothing but errors")


class Paced(io.RawIOBase):
    """A PCM stream that hands out its bytes no faster than they would have been recorded."""

    def __init__(self, inner: BinaryIO, bytes_per_s: float, clock=time.monotonic, sleep=time.sleep):
        self.inner, self.rate, self.clock, self.sleep = inner, float(bytes_per_s), clock, sleep
        self.sent = 0
        self.t0: float | None = None

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        if self.t0 is None:
            self.t0 = self.clock()
        data = self.inner.read(len(b))
        if not data:
            return 0
        self.sent += len(data)
        wait = self.t0 + self.sent / self.rate - self.clock()
        if wait > 0:
            self.sleep(wait)
        b[: len(data)] = data
        return len(data)


def utterance_packet(u, intent: str | None = None) -> bytes:
    """An :class:`~stargazer.cues.state.Utterance` as a packet for the JSON UDP input
    (``intent``: decided here, so the session does not classify the text)."""
    msg = {"type": "utterance", "text": u.text, "start": round(u.start, 3), "end": round(u.end, 3)}
    if intent is not None:
        msg["intent"] = intent
    return json.dumps(msg).encode()


def _stream(args):
    """(a raw 16 kHz s16le byte stream, a closer) for --wav/--raw; (None, None) for the microphone."""
    from .asr import SAMPLE_RATE, read_wav, with_closing_silence

    bps = 2 * SAMPLE_RATE
    if args.wav:
        raw = io.BytesIO(with_closing_silence(read_wav(args.wav)).tobytes())
        return (raw if args.fast else io.BufferedReader(Paced(raw, bps), 4096)), raw.close
    if args.raw:
        f = sys.stdin.buffer if args.raw == "-" else open(args.raw, "rb")
        if args.raw != "-" and not args.fast:
            return io.BufferedReader(Paced(f, bps), 4096), f.close
        return f, (lambda: None) if args.raw == "-" else f.close
    return None, None  # the microphone: asr.microphone() records it


def run(args) -> int:
    from ..errors import UserError
    from .asr import Decoding, microphone, transcribe_stream

    n_best = max(0, int(getattr(args, "nbest", 0) or 0))
    decoding = Decoding(commands=bool(getattr(args, "commands", False)), nbest=n_best)
    stream, close = _stream(args)
    if stream is None:
        try:
            heard = microphone(device=args.device, lm=args.lm, decoding=decoding)
        except RuntimeError as err:  # no arecord, no device: before anything is printed
            raise UserError(f"stargazer listen: {err}; or give --wav FILE / --raw -") from None
        close = heard.close
    else:
        heard = transcribe_stream(stream, lm=args.lm, decoding=decoding)
    # the classifier loads once the source is known to work: a microphone that cannot record is
    # one line at once, not after seconds of model loading
    judge = None
    if n_best:
        from . import nbest
        from .speech import IntentClassifier

        try:
            clf = IntentClassifier.load_default()
        except BaseException:
            close()  # the recorder stops with us
            raise

        def judge(u):
            return nbest.intent(clf, u.alternatives or ((u.text, 1.0),))
    sock = None if args.no_send else socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    where = "" if sock is None else f" -> {args.to[0]}:{args.to[1]}"
    if not args.quiet:
        what = args.wav or (args.raw and ("stdin" if args.raw == "-" else args.raw)) or (args.device or "the microphone")
        print(f"listening to {what}{where} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    n = 0
    try:
        for u in heard:
            intent = judge(u) if judge is not None else None
            if sock is not None:
                sock.sendto(utterance_packet(u, intent), args.to)
            n += 1
            if not args.quiet:
                said = f"  -> {intent}" if intent is not None else ""
                print(f"{u.start:8.2f}-{u.end:.2f} s  \"{u.text}\"{said}", flush=True)
    finally:
        close()
        if sock is not None:
            sock.close()
    if not args.quiet:
        print(f"{n} utterance{'s' if n != 1 else ''} heard{', sent' + where if sock is not None else ''}",
              file=sys.stderr)
    return 0
