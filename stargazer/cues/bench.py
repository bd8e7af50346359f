"""``stargazer bench cues``: detector latency, false activations, classifier and speech P/R.

Latency is counted in 30 Hz frames from the *physical start* of a gesture in the simulated
instructor (the motion begins) to the cue firing, ours beside the prototype's filters on the
same frames: pointing with its binary exponential filter (about 7 frames on), raise hand as
"above the head for 35 frames".  False activations per minute come from a long scenario of
ordinary work (no gestures).  Classifier and speech P/R come from the CUES-ML helper's
``stargazer.cues.mlbench`` when present, and so does the ASR table: ``--asr-sentences`` of
``--asr-file`` (default ``speech_unseen.tsv``) spoken by three espeak-ng voices at 140-200
wpm, clean and in workshop noise at 20/15/10 dB, decoded by ours and by the LM-only decoding
before #11, with word and intent accuracy per voice x speed x noise and end of speech -> cue;
a third column judges ours over the ``--asr-nbest`` (default 40) best transcripts, as
``stargazer listen`` does by default, so that column is the shipped recogniser's figure.
Every clip is decoded as a stream of its own (:func:`stargazer.cues.asr.transcribe_pcm`), so
a clip's text does not depend on the clips or decodings before it.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .nbest import PATHS as _PATHS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, default=3, help="simulated takes per gesture (default 3)")
    parser.add_argument("--work-minutes", type=float, default=5.0, help="length of the ordinary-work take")
    parser.add_argument("--asr-sentences", type=int, default=24, metavar="N",
                        help="ASR: sentences spoken by each of the 3 voices (default 24: 72 clips, ~2-5 min; 0 = the whole file)")
    parser.add_argument("--asr-file", metavar="TSV", default=None,
                        help="ASR: labelled sentences to speak (default models/speech_unseen.tsv)")
    parser.add_argument("--asr-nbest", type=int, default=_PATHS, metavar="N",
                        help=f"ASR: also judge the intent over pocketsphinx's N best transcripts, as `stargazer "
                             f"listen` does (a third column; default {_PATHS}, listen's default; 0: 1-best only)")


_GESTURES = {
    "point": ("point_right", "props: {cup: [1.22, 0.2, 0.03]}\ntimeline:\n  - do: work\n    duration: 4\n"
              "  - do: point\n    hand: right\n    target: cup\n    duration: 3.5\n  - do: work\n    duration: 3\n"),
    "raise_hand": ("raise_hand", "timeline:\n  - do: work\n    duration: 4\n  - do: raise_hand\n    hand: right\n"
                   "    duration: 4\n  - do: work\n    duration: 3\n"),
    "two_hand_point": ("two_hand_point", "props: {box: [1.3, 0.0, 0.05]}\ntimeline:\n  - do: work\n    duration: 4\n"
                       "  - do: present_two_hands\n    target: box\n    duration: 5\n  - do: work\n    duration: 3\n"),
    "sweep": ("sweep", "timeline:\n  - do: work\n    duration: 4\n  - do: sweep\n    hand: right\n"
              "    from: [1.22, 0.22, 0.03]\n    to: [1.22, -0.18, 0.03]\n    duration: 1.8\n  - do: work\n    duration: 3\n"),
    "hand_hidden": ("hand_hidden", "timeline:\n  - do: work\n    duration: 4\n  - do: hide_hand\n    hand: left\n"
                    "  - do: work\n    duration: 3\n"),
}


class _NoSpeech:
    def classify(self, text):
        return "none"


def _frames(yaml_text: str, seed: int):
    from ..sim.instructor import SimulatedInstructor
    from ..sim.scenario import Scenario
    from ..yamlsrc import parse_yaml

    sc = Scenario.from_doc(parse_yaml(yaml_text, "<bench>"), "<bench>")
    sim = SimulatedInstructor(sc, seed=seed)
    return sc, sim.sense(sc.duration)


def _latencies(seeds: int) -> dict:
    from .detectors import CueDetector
    from .filters import PrototypeBinaryFilter
    from .pointing import PointingClassifier

    clf = PointingClassifier.load_default()
    out = {}
    for name, (flag, text) in _GESTURES.items():
        ours, proto = [], []
        for seed in range(seeds):
            sc, frames = _frames(text, seed)
            gesture = [a for a in sc.actions if a.kind not in ("work",)][0]
            if name == "sweep":
                t0 = gesture.onset + gesture.args["hold"]
            else:
                t0 = gesture.start
            det = CueDetector(intent_classifier=_NoSpeech(), pointing_classifier=clf)
            pf = PrototypeBinaryFilter()
            head_count, fired_p, fired_o = 0, None, None
            hold_t = None
            for f in frames:
                c = det.update(f)
                if f.t < t0:
                    if name == "point":
                        lm = f.landmarks.get("right")
                        pf.update(lm is not None and clf.confidence(lm) > 0.85)
                    continue
                on = c.flag(flag)
                if name == "raise_hand":  # the tree's 1 s hold on our hold-free flag
                    hold_t = (hold_t or f.t) if on else None
                    on = hold_t is not None and f.t - hold_t >= 1.0
                if on and fired_o is None:
                    fired_o = f.t
                if name == "point":
                    lm = f.landmarks.get("right")
                    if pf.update(lm is not None and clf.confidence(lm) > 0.85) and fired_p is None:
                        fired_p = f.t
                elif name == "raise_hand":
                    tip, head = f.joints.get("hand_tip_right"), f.joints.get("head")
                    head_count = head_count + 1 if tip is not None and head is not None and tip[2] > head[2] else 0
                    if head_count >= 35 and fired_p is None:
                        fired_p = f.t
                elif name == "hand_hidden":
                    # the prototype: one frame with the hand behind the body (here: not seen)
                    if "hand_tip_left" not in f.joints and fired_p is None:
                        fired_p = f.t
            ours.append(None if fired_o is None else (fired_o - t0) * 30)
            if name in ("point", "raise_hand", "hand_hidden"):
                proto.append(None if fired_p is None else (fired_p - t0) * 30)
        def med(xs):
            xs = [x for x in xs if x is not None]
            return None if not xs else float(np.median(xs))
        out[name] = {"ours_frames": med(ours), "ours_missed": sum(x is None for x in ours),
                     "prototype_frames": med(proto) if proto else None,
                     "prototype_missed": sum(x is None for x in proto) if proto else None}
    return out


def _false_activations(minutes: float) -> dict:
    from .detectors import CueDetector
    from .filters import PrototypeBinaryFilter
    from .pointing import PointingClassifier

    clf = PointingClassifier.load_default()
    text = "props: {a: [1.3, -0.1, 0.03], b: [1.25, 0.15, 0.03]}\ntimeline:\n"
    n = max(1, int(minutes * 60 / 30))
    for i in range(n):
        text += f"  - do: work\n    region: {'a' if i % 2 else 'b'}\n    duration: 30\n    pose: {('grasp', 'pinch', 'relaxed')[i % 3]}\n"
    sc, frames = _frames(text, 7)
    det = CueDetector(intent_classifier=_NoSpeech(), pointing_classifier=clf)
    flags = ("point", "two_hand_point", "sweep", "raise_hand", "hand_hidden", "facing_camera")
    counts = {k: 0 for k in flags}
    prev = {k: False for k in flags}
    pf = {s: PrototypeBinaryFilter() for s in ("left", "right")}
    pprev = {s: False for s in ("left", "right")}
    proto_point = 0
    raw_frames = 0
    for f in frames:
        c = det.update(f)
        for k in flags:
            if c.flag(k) and not prev[k]:
                counts[k] += 1
            prev[k] = c.flag(k)
        for s in ("left", "right"):
            lm = f.landmarks.get(s)
            raw = lm is not None and clf.confidence(lm) > 0.85
            raw_frames += raw
            on = pf[s].update(raw)
            if on and not pprev[s]:
                proto_point += 1
            pprev[s] = on
    mins = sc.duration / 60
    return {"minutes": round(mins, 2), "ours_per_min": {k: v / mins for k, v in counts.items()},
            "prototype_point_per_min": proto_point / mins, "raw_pointing_frames_per_min": raw_frames / mins}


def run(args: argparse.Namespace) -> int:
    print("stargazer bench cues: simulated takes, 30 Hz sensor model (jitter, dropouts, latency)", file=sys.stderr)
    result = {"latency": _latencies(args.seeds)}
    print("  latency done; ordinary work ...", file=sys.stderr)
    result["false_activations"] = _false_activations(args.work_minutes)
    try:
        from . import mlbench  # the CUES-ML helper's figures

        print("  ordinary work done; classifier and speech figures ...", file=sys.stderr)
        result["classifier"] = mlbench.classifier_figures()
        result["speech"] = mlbench.speech_figures()
        print("  ASR on espeak-ng speech (skipped without espeak-ng) ...", file=sys.stderr)

        def progress(i, n):
            if i % 12 == 0 or i == n:
                print(f"    ASR clip {i}/{n}", file=sys.stderr, flush=True)

        result["asr"] = mlbench.asr_figures(args.asr_file, args.asr_sentences, progress=progress,
                                            nbest=getattr(args, "asr_nbest", 0))
    except ImportError:
        mlbench = None
        result["classifier"] = result["speech"] = "stargazer.cues.mlbench not available"
    print("\nDetector latency (frames at 30 Hz from the physical start of the gesture; median)")
    print(f"  {'cue':16s} {'ours':>8s} {'prototype':>10s}")
    for k, v in result["latency"].items():
        o = "missed" if v["ours_frames"] is None else f"{v['ours_frames']:.0f}"
        p = "-" if v["prototype_frames"] is None and v["prototype_missed"] is None else (
            "missed" if v["prototype_frames"] is None else f"{v['prototype_frames']:.0f}")
        print(f"  {k:16s} {o:>8s} {p:>10s}")
    fa = result["false_activations"]
    print(f"\nFalse activations per minute, {fa['minutes']} min of ordinary work")
    for k, v in fa["ours_per_min"].items():
        extra = f"   prototype filter: {fa['prototype_point_per_min']:.2f}" if k == "point" else ""
        print(f"  {k:16s} {v:6.2f}{extra}")
    print(f"  (raw frames >= 0.85 per minute: {fa['raw_pointing_frames_per_min']:.1f})")
    if mlbench is None:
        print(f"\nClassifier and speech: {result['classifier']}")
    else:
        for key in ("classifier", "speech", "asr"):
            print("\n" + "\n".join(mlbench.table(result[key])))
        grid = mlbench.asr_grid(result["asr"])
        if grid:
            print("\n" + "\n".join(grid))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2, default=float)
    return 0
