"""How steep can the high angle be?  The reachable pitch beside what a take achieved.

::

    python tools/high_angle_sweep.py                         # fixed subjects over the bench
    python tools/high_angle_sweep.py DIR [DIR ...]           # takes (session.mcap + metrics.json)

For each subject (or each ``high_angle`` interval of a take, at the median ``hands_mid``
over the interval), :func:`stargazer.planner.reach.steepest_view` gives the steepest pitch
the arm can hold with the subject centred, a level upright image and the planner's bounds,
with the manipulability floor (0.02) and without it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from stargazer.planner.reach import steepest_view

SUBJECTS = {
    "bench centre, hands height": (1.28, 0.0, 0.05),
    "lego car": (1.30, 0.0, 0.10),
    "hmd strap": (1.36, 0.10, 0.15),
    "skateboard wheel": (1.26, -0.22, 0.06),
    "near edge (planner bench top view)": (0.95, 0.0, 0.02),
}


def row(label: str, s, achieved: str = "") -> None:
    with_floor = steepest_view(s)
    no_floor = steepest_view(s, min_manipulability=0.0)
    f = lambda v: "   none" if v is None else f"{v.pitch_deg:5.1f} deg"  # noqa: E731
    cam = "" if with_floor is None else f"  camera {np.round(with_floor.camera, 2)} at {with_floor.distance:.2f} m"
    print(f"{label:40s} subject {np.round(s, 3)}: reachable {f(with_floor)} (no floor {f(no_floor)}){cam}{achieved}",
          flush=True)


def take(d: Path) -> None:
    from stargazer.session.outputs.log import read_topics

    m = json.loads((d / "metrics.json").read_text())
    cues = read_topics(d / "session.mcap", ["/cues"]).get("/cues", [])
    for i, iv in enumerate(m.get("high_angle") or []):
        pts = [c["points"]["hands_mid"] for c in cues
               if iv["t0"] <= c["t"] <= iv["t1"] and (c.get("points") or {}).get("hands_mid") is not None]
        if not pts:
            continue
        s = np.median(np.array(pts, float), axis=0)
        row(f"{m.get('scenario', d.name)} interval {i + 1} ({iv['t0']:.0f}-{iv['t1']:.0f} s)", s,
            f"  | achieved p50 {iv['pitch_deg_p50']:.1f} deg")


def main(argv: list[str]) -> None:
    if not argv:
        for label, s in SUBJECTS.items():
            row(label, s)
    for a in argv:
        take(Path(a))


if __name__ == "__main__":
    main(sys.argv[1:])
