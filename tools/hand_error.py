"""How far the action shot's subject (``hands_mid``) is from the true hands, per detector setting.

Runs a bundled scenario's simulated sensors through :class:`~stargazer.cues.detectors.CueDetector`
(no robot, no planner) and compares the cue point ``hands_mid`` of every frame with the midpoint
of the instructor's true hand tips at the frame's arrival time, so sensor noise *and* the 50 ms
latency count.  Errors are millimetres: 3-D, and across a camera looking at the hands from the
front 25 deg down (what a framing error sees), p50 / p95.  Each setting runs on the same frames::

    python tools/hand_error.py lego --seconds 60
    python tools/hand_error.py lego,clay --set hands.landmarks=off --set hands.tip_accel=0

``--ahead S`` compares every frame's estimate with the true hands S seconds *after* the frame
arrived instead: what a camera that frames the estimate exactly, but acts on a frame S seconds
after it arrives, misses by (the action planner acts on a frame one 0.1 s planner period later;
#14's bound on the action shot)::

    python tools/hand_error.py lego --seconds 60 --ahead 0.1

Without ``--set`` it prints the skeleton alone (the shipped default and the baseline,
``hands.landmarks=off hands.tip_accel=0``) beside the fusion without the filter
(``hands.landmarks=fuse``) and with it (``hands.landmarks=fuse hands.tip_accel=3``).  ``oracle``
rows show the same figures for the true tips at capture time (latency only, no noise).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

VIEW = np.array([np.cos(np.radians(25.0)), 0.0, -np.sin(np.radians(25.0))])
BASELINE = {"hands": {"landmarks": "off", "tip_accel": 0.0}}


class _NoSpeech:
    def classify(self, text):
        return ("none", 0.0)


def _setting(text: str) -> dict:
    out: dict = {}
    for item in text.split():
        key, _, value = item.partition("=")
        sec, _, name = key.partition(".")
        try:
            v = float(value)
        except ValueError:
            v = value
        out.setdefault(sec, {})[name] = v
    return out


def errors(scenario: str, settings: list[dict], seconds: float | None = None, seed: int = 0,
           ahead: float = 0.0) -> list[np.ndarray]:
    """Per setting, an (N, 2) array of [3-D error, error across VIEW] in metres, same frames,
    against the truth ``ahead`` seconds after each frame's arrival."""
    from stargazer.cues.detectors import CueDetector
    from stargazer.cues.pointing import PointingClassifier
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario

    sc = Scenario.load(scenario)
    sim = SimulatedInstructor(sc, seed=seed)
    frames = sim.sense(seconds or sc.duration)
    clf = PointingClassifier.load_default()
    dets = [CueDetector(s, intent_classifier=_NoSpeech(), pointing_classifier=clf, scene=sc.scene) for s in settings]
    rows = [[] for _ in settings]
    for fr in frames:
        cues = [d.update(fr) for d in dets]
        mids = [c.point("hands_mid") for c in cues]
        if any(m is None for m in mids) or not all(c.point(f"fingertip_{s}") is not None
                                                      for c in cues for s in ("left", "right")):
            continue
        tr = sim.truth(fr.t + ahead).joints
        true_mid = 0.5 * (tr["hand_tip_left"] + tr["hand_tip_right"])
        for r, m in zip(rows, mids):
            e = np.asarray(m) - true_mid
            r.append((np.linalg.norm(e), np.linalg.norm(e - (e @ VIEW) * VIEW)))
    return [np.asarray(r) for r in rows]


def oracle(scenario: str, seconds: float | None, latency: float = 0.05) -> np.ndarray:
    """The true tips' midpoint ``latency`` late, against the truth now (no noise: lag alone;
    with ``--ahead`` the latency includes it)."""
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario

    sc = Scenario.load(scenario)
    sim = SimulatedInstructor(sc, seed=0)
    out = []
    for t in np.arange(latency, seconds or sc.duration, 1 / 30):
        a, b = sim.truth(t).joints, sim.truth(t - latency).joints
        e = 0.5 * (a["hand_tip_left"] + a["hand_tip_right"]) - 0.5 * (b["hand_tip_left"] + b["hand_tip_right"])
        out.append((np.linalg.norm(e), np.linalg.norm(e - (e @ VIEW) * VIEW)))
    return np.asarray(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", help="comma-separated bundled scenarios")
    ap.add_argument("--seconds", type=float, help="only the first S seconds")
    ap.add_argument("--set", action="append", default=[], metavar="'SEC.KEY=V ...'",
                    help="a detector setting to compare (repeatable); default: shipped vs skeleton alone")
    ap.add_argument("--no-oracle", action="store_true")
    ap.add_argument("--ahead", type=float, default=0.0, metavar="S",
                    help="score each frame against the truth S seconds after it arrived (default 0)")
    a = ap.parse_args(argv)
    labels = ["skeleton alone (shipped, baseline)", "fused, no filter", "fused + Kalman (accel 3)"] + a.set
    settings = [BASELINE, {"hands": {"landmarks": "fuse"}}, {"hands": {"landmarks": "fuse", "tip_accel": 3.0}}] \
        + [_setting(s) for s in a.set]
    if a.set:
        labels, settings = labels[:1] + labels[3:], settings[:1] + settings[3:]
    print(f"{'scenario':12s}{'setting':40s}{'frames':>8s}{'3-D p50':>9s}{'p95':>7s}{'across p50':>12s}{'p95':>7s}  mm")
    for name in a.scenarios.split(","):
        res = errors(name, settings, a.seconds, ahead=a.ahead)
        if not a.no_oracle:
            late = 0.05 + a.ahead
            labels_o, res_o = labels + [f"oracle: true tips {late * 1000:.0f} ms late"], \
                res + [oracle(name, a.seconds, latency=late)]
        else:
            labels_o, res_o = labels, res
        base = np.median(res[0][:, 1])
        for lab, r in zip(labels_o, res_o):
            r = r * 1000
            print(f"{name:12s}{lab:40s}{len(r):8d}{np.median(r[:, 0]):9.2f}{np.percentile(r[:, 0], 95):7.2f}"
                  f"{np.median(r[:, 1]):12.2f}{np.percentile(r[:, 1], 95):7.2f}  ({np.median(r[:, 1]) / base / 1000:.2f}x)")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
