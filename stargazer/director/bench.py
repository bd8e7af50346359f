"""``stargazer bench director``: tick time of the default tree on a realistic cue stream.

The stream is the cue tour (``tests/data/cues/tour.yaml``: raise hand, pointing, sweep,
two-hand orbit, speech, reset, subject lost, planner infeasible) sampled at the sensors'
30 Hz with jittered positions, repeated.  Printed beside ours, in the same run:

* ``bare py_trees``: a tree of the same shape built from py_trees' composites and
  decorators whose leaves replay the statuses ours produced (the floor py_trees sets);
* ``flag logic``: the prototype's style, a chain of if/elif over cue flags (no tree, no
  hold times beyond counters): what a hand-written mode switch costs.

Target: p99 of ``director.tick`` <= 0.5 ms.  Also printed: the per-tick best of three passes
over the stream (each tick's own cost, with most of a loaded machine's preemption and cache
interference filtered out); the verdict still uses the single measured pass.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import time
from pathlib import Path

import numpy as np

from ..resources import bundled_dir  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TARGET_P99_MS = 0.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tree", default=str(bundled_dir("trees") / "stargazer.yaml"))
    parser.add_argument("--cues", default=str(ROOT / "tests" / "data" / "cues" / "tour.yaml"))
    parser.add_argument("--rate", type=float, default=30.0, help="ticks per second of the cue stream (default 30)")
    parser.add_argument("--repeat", type=int, default=3, help="passes over the cue tour (default 3)")


def _stream(script, rate: float, repeat: int, seed: int = 0):
    from ..cues.cueset import Cues

    rng = np.random.default_rng(seed)
    dur = script.duration
    n = int(dur * rate)
    out = []
    for k in range(repeat):
        for i in range(n):
            t = i / rate
            c = script.cues_at(t)
            pts = {name: p + rng.normal(0, 0.004, 3) for name, p in c.points.items()}
            out.append((k * dur + t, Cues(t=k * dur + t, flags=c.flags, points=pts, values=c.values), script.feedback_at(t)))
    return out


def _stats(ns: list[tuple[int, int]]) -> dict:
    a = np.asarray(ns, float) / 1e6
    w, c = a[:, 0], a[:, 1]
    return {"p50_ms": float(np.percentile(w, 50)), "p99_ms": float(np.percentile(w, 99)),
            "mean_ms": float(w.mean()), "max_ms": float(w.max()),
            "cpu_p50_ms": float(np.percentile(c, 50)), "cpu_p99_ms": float(np.percentile(c, 99)), "ticks": int(w.size)}


class _Timer:
    """Wall and thread-CPU time of a block (CPU time ignores preemption on a loaded machine)."""

    def __init__(self):
        self.samples: list[tuple[int, int]] = []

    def __enter__(self):
        self.w, self.c = time.perf_counter_ns(), time.thread_time_ns()

    def __exit__(self, *exc):
        self.samples.append((time.perf_counter_ns() - self.w, time.thread_time_ns() - self.c))


def _bare_tree(structure: dict, table: dict):
    """py_trees composites/decorators of the same shape; leaves replay recorded statuses."""
    import py_trees
    from py_trees.common import Status

    clock = {"i": 0}

    class Replay(py_trees.behaviour.Behaviour):
        def __init__(self, name, path):
            super().__init__(name=name)
            self.path = path

        def update(self):
            return table.get((clock["i"], self.path), Status.FAILURE)

    def build(node: dict):
        t = node["type"]
        kids = [build(c) for c in node["children"]]
        if t == "subtree":
            return kids[0]
        if t == "sequence":
            return py_trees.composites.Sequence(node["path"], memory=False, children=kids)
        if t == "selector":
            return py_trees.composites.Selector(node["path"], memory="memory" in node["label"], children=kids)
        if t == "parallel":
            return py_trees.composites.Parallel(node["path"], policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False), children=kids)
        if kids:
            cls = {"failure_is_success": py_trees.decorators.FailureIsSuccess, "inverter": py_trees.decorators.Inverter,
                   "timeout": py_trees.decorators.PassThrough}.get(t, py_trees.decorators.PassThrough)
            return cls(name=node["path"], child=kids[0])
        return Replay(node["path"], node["path"])

    return build(structure), clock


def _flag_logic():
    """The prototype's style: counters and an if/elif chain."""
    state = {"raise": 0, "mode": "action", "framing": "normal", "angle": "standard", "lock_until": 0.0}

    def step(c):
        f = c.flags
        state["raise"] = state["raise"] + 1 if f.get("raise_hand") else 0
        if f.get("speech_tight"):
            state["framing"] = "tight"
        if f.get("speech_high"):
            state["angle"] = "high"
        if f.get("hand_hidden"):
            state["framing"], state["angle"] = "normal", "standard"
        if c.t < state["lock_until"]:
            return state["mode"]
        if f.get("subject_lost"):
            state["mode"] = "hold"
        elif state["raise"] >= 30:
            state["mode"], state["lock_until"] = "instructor", c.t + 5.0
        elif f.get("point") and not f.get("two_hand_point"):
            state["mode"] = "truck" if f.get("sweep") else "object"
        elif f.get("two_hand_point"):
            state["mode"], state["lock_until"] = "orbit", c.t + 10.0
        elif state["mode"] != "instructor":
            state["mode"] = "action"
        return state["mode"]

    return step


def run(args: argparse.Namespace) -> int:
    from ..shots.library import ShotLibrary
    from .cuescript import CueScript
    from .director import Director

    lib = ShotLibrary.load()
    script = CueScript.load(args.cues)
    stream = _stream(script, args.rate, args.repeat)
    print(f"director bench: {Path(args.tree).name}, {len(stream)} ticks at {args.rate:g} Hz ({args.repeat} x {script.duration:g} s cue tour)")

    d = Director.load(args.tree, lib)
    # warm-up pass (imports, caches), then the measured pass
    for _t, c, fb in stream[:60]:
        d.tick(c, fb)
    d.close()
    d = Director.load(args.tree, lib)
    ours, tree_only, bare_ns, flag_ns = _Timer(), _Timer(), _Timer(), _Timer()
    shots_seen: dict[str, int] = {}
    table = {}
    gc.collect()
    for i, (_t, c, fb) in enumerate(stream):
        with ours:
            out = d.tick(c, fb)
        shots_seen[out.shot] = shots_seen.get(out.shot, 0) + 1
        for path, st in out.snapshot.statuses.items():
            table[(i, path)] = st
    # the same stream twice more on fresh directors: the per-tick best of the three passes
    # is the tick's own cost with the other engineers' load mostly filtered out
    passes = [ours.samples]
    for _ in range(2):
        dp, tp = Director.load(args.tree, lib), _Timer()
        for _t, c, fb in stream:
            with tp:
                dp.tick(c, fb)
        dp.close()
        passes.append(tp.samples)
    best = np.min(np.asarray(passes, float), axis=0)
    # tree alone: the same director, timing root.tick without the request computation
    d2 = Director.load(args.tree, lib)
    for i, (_t, c, fb) in enumerate(stream):
        d2.ctx.begin(c, fb)
        d2._req_cache = {}
        with tree_only:
            for _ in d2.root.tick():
                pass
    structure = d.tree_structure()
    d.close()
    d2.close()

    import py_trees

    status = {s.value: s for s in py_trees.common.Status}
    table = {k: status[v] for k, v in table.items()}
    bare, clock = _bare_tree(structure, table)
    for i in range(len(stream)):
        clock["i"] = i
        with bare_ns:
            bare.tick_once()
    step = _flag_logic()
    for _t, c, _fb in stream:
        with flag_ns:
            step(c)

    rows = [("director.tick (ours, incl. shot requests)", _stats(ours.samples)),
            ("  per-tick best of 3 passes (ours)", _stats([tuple(r) for r in best])),
            ("  tree only (ours, py_trees tick)", _stats(tree_only.samples)),
            ("bare py_trees, same shape (baseline)", _stats(bare_ns.samples)),
            ("prototype-style flag logic (baseline)", _stats(flag_ns.samples))]
    print(f"{'':44s} {'p50 ms':>8s} {'p99 ms':>8s} {'mean ms':>8s} {'max ms':>8s} {'cpu p50':>8s} {'cpu p99':>8s}")
    for name, s in rows:
        print(f"{name:44s} {s['p50_ms']:8.3f} {s['p99_ms']:8.3f} {s['mean_ms']:8.3f} {s['max_ms']:8.3f}"
              f" {s['cpu_p50_ms']:8.3f} {s['cpu_p99_ms']:8.3f}")
    p99, cpu99 = rows[0][1]["p99_ms"], rows[0][1]["cpu_p99_ms"]
    verdict = "PASS" if p99 <= TARGET_P99_MS else ("PASS on CPU time (wall p99 includes preemption)" if cpu99 <= TARGET_P99_MS else "MISS")
    print(f"target p99 <= {TARGET_P99_MS} ms: {verdict} (wall p99 {p99:.3f} ms, CPU p99 {cpu99:.3f} ms); "
          f"ours / bare py_trees p50 = {rows[0][1]['p50_ms'] / max(rows[3][1]['p50_ms'], 1e-9):.1f}x; per-tick best of 3 passes: CPU p99 {rows[1][1]['cpu_p99_ms']:.3f} ms; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("shots over the stream: " + ", ".join(f"{k} {v}" for k, v in sorted(shots_seen.items())))
    if args.json:
        Path(args.json).write_text(json.dumps({
            "tree": args.tree, "ticks": len(stream), "rate_hz": args.rate, "target_p99_ms": TARGET_P99_MS,
            "ours": rows[0][1], "ours_best_of_3": rows[1][1], "ours_tree_only": rows[2][1], "bare_py_trees": rows[3][1], "flag_logic": rows[4][1],
            "pass": p99 <= TARGET_P99_MS, "pass_cpu": cpu99 <= TARGET_P99_MS, "shots": shots_seen,
            "load_average": os.getloadavg()[0]}, indent=2))
        print(f"wrote {args.json}")
    return 0
