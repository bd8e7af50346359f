"""``stargazer bench session``: speed, memory and scores of whole takes, ours beside the baseline.

Every take is a fresh ``stargazer run`` process (so peak memory is the take's own), in
``--fast`` mode, one after the other:

* **speed**: the longest bundled scenario without video and with 640x360 video at ``--fps``
  (targets: >= 5x and >= 1x real time, peak RSS <= 1.5 GB, render worker included);
* **log size**: ``session.mcap`` in MB per minute of session, with the ``foxglove.*`` channels
  (ours) and without them (``--no-foxglove``, the JSON channels only), without and with video
  (budget: the video take's log <= ``log_mb_per_min`` with the Foxglove scene and 5 small JPEGs a second);
* **scores**: every bundled scenario with our planner and with the paper's baseline planner
  (``stargazer/planner/baseline.py``) in the same take otherwise (targets, ours: agreement
  >= 0.9, zero limit violations, zero recoveries, action-shot framing error median <= 3 %;
  modifier agreement, framing and angle together against the scenario's expected modifiers,
  >= 0.95 and no false modifier activation).
* **per shot kind** (#14): each scenario's kinds, framing error against the truth once the shot
  has settled (p50 <= 2 %, p95 <= 10 % of width), settle time p95 <= 0.8 s, agreement >= 0.95,
  ours beside the baseline, with the camera's RMS jerk per kind (1 kHz command stream);
* **action against the baseline** (#14): framing p50 against the truth and the sensed hands, and
  jerk, as ``ours | baseline (ratio)`` (targets <= 0.5x), beside the camera's distance from the hands.
  Beside it, at equal footing (a fraction of the frame's width favours the camera that stands
  farther back): the true hands' offset from the optical axis at their depth in mm, and that over
  the width the shot asks for.

::

    stargazer bench session                          # everything (about 10-20 min on 2 cores)
    stargazer bench session --quick 60               # the first 60 s of each scenario
    stargazer bench session --scenarios lego,smoke --no-video-run --json bench.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"rtf_no_video": 5.0, "rtf_video": 1.0, "rss_mb": 1536.0, "agreement": 0.9, "action_fe_p50": 0.03,
           "log_mb_per_min": 15.0, "modifier_agreement": 0.95, "false_modifier_activations": 0}
#: issue #14, per shot kind against the truth once settled (fractions of width) and per scenario
KIND_TARGETS = {"settled_p50": 0.02, "settled_p95": 0.10, "settle_s_p95": 0.8, "agreement": 0.95}
KINDS = ("action", "instructor", "object", "truck", "orbit")
#: issue #14, the action shot ours over the baseline in the same take
ACTION_TARGETS = {"framing_ratio": 0.5, "jerk_ratio": 0.5}


def kind_rows(m: dict) -> list[tuple[str, float | None, float | None, float | None, float | None]]:
    """``(kind, truth settled p50, p95, settle_s p95, camera RMS jerk)`` for each shot kind the take used.

    Against the truth when the take has it (simulated), else against the sensed subject."""
    rows = []
    jerk = (m.get("camera_jerk") or {}).get("kinds") or {}
    for k in KINDS:
        e = (m.get("kinds") or {}).get(k)
        if not e:
            continue
        p50 = e.get("framing_error_truth_settled_p50", e.get("framing_error_settled_p50"))
        p95 = e.get("framing_error_truth_settled_p95", e.get("framing_error_settled_p95"))
        rows.append((k, p50, p95, e.get("settle_s_p95"), jerk.get(k)))
    return rows


def _title(title: str, head: str) -> None:
    """A table's title line, its column head and a rule under it."""
    print(f"\n{title}\n{head}\n" + "-" * len(head))


def print_kinds(names: list[str], planners: list[str], results: dict) -> bool:
    """The #14 table: per scenario and shot kind, ours beside the baseline; True when ours meets
    every target."""
    t = KIND_TARGETS
    _title(f"Per shot kind, framing error against the truth after the shot settled (targets p50 <= "
           f"{t['settled_p50']:.0%}, p95 <= {t['settled_p95']:.0%} of width; settle p95 <= {t['settle_s_p95']:g} s; "
           f"agreement >= {t['agreement']:g}); camera RMS jerk of the 1 kHz stream (m/s^3); ours | baseline",
           f"{'scenario':12s}{'kind':12s}{'p50':>16s}{'p95':>16s}{'settle p95 s':>16s}{'jerk':>14s}{'agree':>14s}")
    ok = True
    for name in names:
        ms = [results.get(f"{name}/{p}") for p in planners]
        ms = [m if m and "error" not in m else None for m in ms]
        if ms[0] is None:
            print(f"{name:12s}  failed")
            ok = False
            continue
        base = {r[0]: r for r in kind_rows(ms[1])} if len(ms) > 1 and ms[1] else {}
        for i, (k, p50, p95, st, jk) in enumerate(kind_rows(ms[0])):
            b = base.get(k, (k, None, None, None, None))
            agree = "" if i else f"{_f(ms[0].get('agreement'), '{:.3f}')} | {_f(ms[1].get('agreement') if len(ms) > 1 and ms[1] else None, '{:.3f}')}"
            print(f"{name:12s}{k:12s}{_f(p50, '{:.1%}') + ' | ' + _f(b[1], '{:.1%}'):>16s}"
                  f"{_f(p95, '{:.1%}') + ' | ' + _f(b[2], '{:.1%}'):>16s}"
                  f"{_f(st, '{:.2f}') + ' | ' + _f(b[3], '{:.2f}'):>16s}"
                  f"{_f(jk, '{:.0f}') + ' | ' + _f(b[4], '{:.0f}'):>14s}{agree:>14s}")
            ok = ok and (p50 is not None and p50 <= t["settled_p50"] and p95 is not None and p95 <= t["settled_p95"]
                         and (st is None or st <= t["settle_s_p95"]))
        ok = ok and (ms[0].get("agreement") or 0) >= t["agreement"]
    return ok


def action_ratios(ours: dict | None, base: dict | None) -> dict:
    """The action shot ours over the baseline in the same take: framing error p50 against the
    truth (``truth``) and against the sensed hands (``sensed``), camera RMS jerk (``jerk``), the
    camera's distance from the hands (``distance``), and at equal footing: the true hands' offset
    from the optical axis at their depth (``offset``, m) and that over the width the shot asks
    for (``shot``); each ``(ours, baseline, ratio)``, None where a figure is missing."""
    def fig(m, key):
        if not m or "error" in m:
            return None
        if key == "jerk":
            return ((m.get("camera_jerk") or {}).get("kinds") or {}).get("action")
        if key == "distance":
            return m.get("action_camera_distance_p50")
        return ((m.get("kinds") or {}).get("action") or {}).get(key)

    out = {}
    for name, key in (("truth", "framing_error_truth_p50"), ("sensed", "framing_error_p50"), ("jerk", "jerk"),
                      ("distance", "distance"), ("offset", "framing_offset_truth_m_p50"),
                      ("shot", "framing_error_truth_shot_p50")):
        a, b = fig(ours, key), fig(base, key)
        out[name] = (a, b, a / b if a is not None and b else None)
    return out


def _ratio_cell(a, b, q, fmt: str, width: int) -> str:
    """``ours | baseline (ratio)``, right-aligned in ``width``."""
    return f"{_f(a, fmt) + ' | ' + _f(b, fmt) + ' (' + _f(q, '{:.2f}x') + ')':>{width}s}"


def print_action(names: list[str], results: dict) -> bool:
    """The #14 action table, ours | baseline | ratio per scenario; True when every ratio meets its target."""
    t = ACTION_TARGETS
    _title(f"Action shot against the baseline in the same take (targets: framing p50 against the truth <= "
           f"{t['framing_ratio']:g}x, camera RMS jerk <= {t['jerk_ratio']:g}x); ours | baseline (ratio); "
           f"distance: camera to hands p50 (m; a camera farther back shows the same offset as a smaller error)",
           f"{'scenario':12s}{'truth p50':>26s}{'sensed p50':>26s}{'jerk m/s^3':>22s}{'distance m':>22s}")
    ok = True
    for name in names:
        r = action_ratios(results.get(f"{name}/mpc"), results.get(f"{name}/baseline"))
        cells = []
        for key, fmt, w in (("truth", "{:.2%}", 26), ("sensed", "{:.2%}", 26), ("jerk", "{:.0f}", 22),
                            ("distance", "{:.2f}", 22)):
            cells.append(_ratio_cell(*r[key], fmt, w))
        print(f"{name:12s}" + "".join(cells))
        tr, jr = r["truth"][2], r["jerk"][2]
        if r["truth"][0] is not None:  # a take without action shots has nothing to compare
            ok = ok and tr is not None and tr <= t["framing_ratio"] and (jr is None or jr <= t["jerk_ratio"])
    return ok


def print_action_footing(names: list[str], results: dict) -> bool:
    """The action shot at equal footing, whatever distance each planner keeps: the true hands'
    offset from the optical axis at their depth (mm), and that over the width the shot asks for
    (the frame's width at the shot's own distance); True when every offset ratio is <= 0.5x."""
    t = ACTION_TARGETS
    _title(f"Action shot at equal footing (the same miss, independent of the camera's distance; target "
           f"offset p50 <= {t['framing_ratio']:g}x): the true hands' offset from the optical axis at their "
           f"depth (mm), and over the width the shot asks for (at its own distance); ours | baseline (ratio)",
           f"{'scenario':12s}{'offset p50 mm':>26s}{'shot width p50':>26s}")
    ok = True
    for name in names:
        r = action_ratios(results.get(f"{name}/mpc"), results.get(f"{name}/baseline"))
        cells = []
        for key, scale, fmt in (("offset", 1000.0, "{:.1f}"), ("shot", 1.0, "{:.2%}")):
            a, b, q = r[key]
            cells.append(_ratio_cell(None if a is None else a * scale, None if b is None else b * scale, q, fmt, 26))
        print(f"{name:12s}" + "".join(cells))
        if r["offset"][0] is not None:
            ok = ok and r["offset"][2] is not None and r["offset"][2] <= t["framing_ratio"]
    return ok


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenarios", default="all", help="comma-separated bundled scenarios (default all)")
    parser.add_argument("--quick", type=float, metavar="S", help="only the first S seconds of each scenario")
    parser.add_argument("--fps", type=float, default=15.0, help="video frame rate of the video take (default 15)")
    parser.add_argument("--no-video-run", action="store_true", help="skip the take with video")
    parser.add_argument("--no-baseline", action="store_true", help="skip the baseline planner's takes")
    parser.add_argument("--no-log-baseline", action="store_true",
                        help="skip the takes without the foxglove.* channels (the log-size baseline)")
    parser.add_argument("--tree", default="trees/stargazer.yaml")
    parser.add_argument("--keep", metavar="DIR", help="keep the takes' outputs under DIR")


def take(scenario: str, out: Path, planner: str = "mpc", video: bool = False, fps: float = 15.0,
         duration: float | None = None, tree: str = "trees/stargazer.yaml", foxglove: bool = True) -> dict:
    """Run one take in a fresh process; its metrics.json plus the process's wall time and log size."""
    cmd = [sys.executable, "-m", "stargazer", "run", "--scenario", scenario, "--out", str(out), "--planner", planner,
           "--fast", "--quiet", "--no-timeline", "--tree", tree, "--foxglove" if foxglove else "--no-foxglove"]
    cmd += ["--video", "--fps", str(fps), "--size", "640x360"] if video else ["--no-video"]
    if duration:
        cmd += ["--duration", str(duration)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    mpath = out / "metrics.json"
    if proc.returncode != 0 or not mpath.exists():
        tail = "\n".join(proc.stderr.strip().splitlines()[-5:])
        return {"error": f"exit {proc.returncode}: {tail}", "scenario": scenario, "planner": planner}
    m = json.loads(mpath.read_text())
    m["process_wall_s"] = round(wall, 2)
    log = out / "session.mcap"
    if log.exists() and m.get("duration_s"):
        m["log_mb"] = round(log.stat().st_size / 1e6, 3)
        m["log_mb_per_min"] = round(m["log_mb"] / (m["duration_s"] / 60.0), 3)
    if "modifier_agreement" not in m:  # a session that does not score modifiers itself: from its log
        add_modifier_scores(m, out / "session.mcap", scenario)
    add_camera_jerk(m, out / "session.mcap")
    return m


def action_distance(log: Path, duration: float) -> float | None:
    """Median distance (m) from the camera to the sensed hands' midpoint while the action shot is on.

    The framing error is a fraction of the frame width, so a camera that stands farther back than
    the shot asks shows the same hand offset as a smaller error: this puts the planners' action
    figures side by side at the distance each one really kept."""
    import bisect

    import numpy as np

    from ..outputs.log import read_topics
    from ..outputs.metrics import shot_intervals

    if not log.exists():
        return None
    tp = read_topics(log, ["/planner", "/instructor", "/director/shot"])
    frames = tp.get("/instructor", [])
    ft = [float(f["t"]) for f in frames]
    spans = [(a, b) for a, b, r in shot_intervals(tp.get("/director/shot", []), duration) if r.get("kind") == "action"]
    starts = [a for a, _ in spans]
    dist = []
    for p in tp.get("/planner", []):
        t = float(p["t"])
        k = bisect.bisect_right(starts, t) - 1
        i = bisect.bisect_right(ft, t) - 1
        if k < 0 or t >= spans[k][1] or i < 0 or p.get("camera_position") is None:
            continue
        joints = frames[i].get("joints") or {}
        tips = [joints.get(f"hand_tip_{s}") for s in ("left", "right")]
        if any(tip is None for tip in tips):
            continue
        mid = 0.5 * (np.asarray(tips[0], float) + np.asarray(tips[1], float))
        dist.append(float(np.linalg.norm(np.asarray(p["camera_position"], float) - mid)))
    return float(np.median(dist)) if dist else None


def add_camera_jerk(m: dict, log: Path) -> None:
    """Put ``camera_jerk`` (RMS m/s^3 of the 1 kHz command stream, whole take and per kind) into ``m``."""
    from ..outputs.log import read_topics
    from ..outputs.metrics import camera_jerk

    if not log.exists():
        return
    topics = read_topics(log, ["/robot/command", "/director/shot"])
    m["camera_jerk"] = camera_jerk(topics.get("/robot/command", []), topics.get("/director/shot", []),
                                   m["duration_s"])
    m["action_camera_distance_p50"] = action_distance(log, m["duration_s"])


def add_modifier_scores(m: dict, log: Path, scenario: str) -> None:
    """Put ``modifier_agreement`` and the false modifier activations of the take's log into ``m``."""
    from ..outputs.log import read_topics
    from ..outputs.metrics import modifier_fields, scenario_expected_modifiers

    expected = scenario_expected_modifiers(scenario)
    if expected is None or not log.exists():
        return
    m.update(modifier_fields(read_topics(log, ["/director/shot"]).get("/director/shot", []), expected, m["duration_s"]))


def _mods(m: dict) -> dict:
    return m.get("modifier_agreement") or {}


def _action_fe(m: dict) -> float | None:
    return (m.get("kinds", {}).get("action") or {}).get("framing_error_p50")


def _rss(m: dict) -> float:
    return (m.get("peak_rss_mb") or 0.0) + (m.get("render_worker_peak_rss_mb") or 0.0)


def _f(v, fmt="{:.3f}") -> str:
    return "n/a" if v is None else fmt.format(v)


def run(args) -> int:
    from ...sim.scenario import Scenario, bundled_scenarios

    names = bundled_scenarios() if args.scenarios == "all" else [s.strip() for s in args.scenarios.split(",") if s.strip()]
    durations = {n: float(Scenario.load(n).duration) for n in names}
    longest = max(names, key=lambda n: durations[n])
    keep = Path(args.keep) if args.keep else None
    tmp = tempfile.TemporaryDirectory(prefix="stargazer-bench-") if keep is None else None
    root = keep or Path(tmp.name)
    quick = args.quick
    planners = ["mpc"] + ([] if args.no_baseline else ["baseline"])
    print(f"stargazer bench session: scenarios {', '.join(names)}; speed on '{longest}' "
          f"({durations[longest]:.0f} s{'' if not quick else f', first {quick:g} s'}); planners {', '.join(planners)}",
          flush=True)

    results: dict[str, dict] = {}
    log_base = not getattr(args, "no_log_baseline", False)
    n_total = len(names) * len(planners) + (0 if args.no_video_run else 1) \
        + (0 if not log_base else 1 if args.no_video_run else 2)
    k = 0
    for name in [longest] + [n for n in names if n != longest]:
        for planner in planners:
            k += 1
            print(f"  [{k}/{n_total}] {name} / {planner} ...", file=sys.stderr, flush=True)
            results[f"{name}/{planner}"] = take(name, root / f"{name}-{planner}", planner, duration=quick, tree=args.tree)
    if not args.no_video_run:
        k += 1
        print(f"  [{k}/{n_total}] {longest} / mpc with 640x360 video at {args.fps:g} fps ...", file=sys.stderr, flush=True)
        results["video"] = take(longest, root / f"{longest}-video", "mpc", video=True, fps=args.fps,
                                duration=quick, tree=args.tree)
    if log_base:
        for key, video in (("log_base", False), ("log_base_video", True))[: 1 if args.no_video_run else 2]:
            k += 1
            print(f"  [{k}/{n_total}] {longest} / mpc without the foxglove.* channels"
                  f"{' with video' if video else ''} ...", file=sys.stderr, flush=True)
            results[key] = take(longest, root / f"{longest}-{key}", "mpc", video=video, fps=args.fps,
                                duration=quick, tree=args.tree, foxglove=False)

    # ---- speed table
    print("\nSpeed and memory (fresh process per take, --fast)")
    head = f"{'take':34s}{'session s':>10s}{'wall s':>8s}{'x real':>8s}{'target':>8s}{'peak RSS MB':>13s}"
    print(head + "\n" + "-" * len(head))
    speed_rows = [(f"{longest} ours, no video", results.get(f"{longest}/mpc"), TARGETS["rtf_no_video"])]
    if "baseline" in planners:
        speed_rows.append((f"{longest} baseline, no video", results.get(f"{longest}/baseline"), None))
    if "video" in results:
        speed_rows.append((f"{longest} ours, video 640x360@{args.fps:g}", results["video"], TARGETS["rtf_video"]))
    for label, m, target in speed_rows:
        if not m or "error" in m:
            print(f"{label:34s}  failed: {m.get('error') if m else 'missing'}")
            continue
        print(f"{label:34s}{m['duration_s']:>10.1f}{m['wall_s']:>8.1f}{m['realtime_factor']:>8.2f}"
              f"{'>= ' + format(target, 'g') if target else '':>8s}{_rss(m):>13.0f}")

    # ---- log size
    print(f"\nLog size (session.mcap, MB per minute of session): ours with the foxglove.* channels | "
          f"baseline without them (JSON channels only)")
    head = f"{'take':34s}{'ours':>10s}{'baseline':>10s}{'ratio':>8s}{'budget':>9s}{'x real ours | baseline':>24s}"
    print(head + "\n" + "-" * len(head))
    log_rows = [(f"{longest}, no video", results.get(f"{longest}/mpc"), results.get("log_base"), None)]
    if "video" in results:
        log_rows.append((f"{longest}, video {args.fps:g} fps", results["video"], results.get("log_base_video"),
                         TARGETS["log_mb_per_min"]))
    for label, m, b, budget in log_rows:
        mo = (m or {}).get("log_mb_per_min")
        mb = (b or {}).get("log_mb_per_min")
        ratio = f"{mo / mb:.2f}x" if mo and mb else "n/a"
        rtf = f"{_f((m or {}).get('realtime_factor'), '{:.2f}')} | {_f((b or {}).get('realtime_factor'), '{:.2f}')}"
        print(f"{label:34s}{_f(mo, '{:.2f}'):>10s}{_f(mb, '{:.2f}'):>10s}{ratio:>8s}"
              f"{'<= ' + format(budget, 'g') if budget else '':>9s}{rtf:>24s}")

    # ---- score table
    print("\nScores per scenario (ours | baseline); action fe = framing error of the action shot against the "
          "sensed hands (what the planner frames), true = against the simulated instructor's real hands")
    head = (f"{'scenario':12s}{'planner':>9s}{'agree':>8s}{'action fe p50':>15s}{'p95':>8s}{'true p50':>10s}"
            f"{'framing':>8s}{'angle':>7s}{'mods':>7s}{'false/min':>10s}{'violations':>11s}"
            f"{'recov.':>7s}{'solve p50':>10s}{'p99 ms':>8s}{'fails':>7s}{'x real':>8s}")
    print(head + "\n" + "-" * len(head))
    ok = True
    for name in names:
        for planner in planners:
            m = results.get(f"{name}/{planner}")
            if not m or "error" in m:
                print(f"{name:12s}{planner:>9s}  failed: {m.get('error') if m else 'missing'}")
                ok = ok and planner != "mpc"
                continue
            act = m.get("kinds", {}).get("action") or {}
            viol = sum(m["limits"].values())
            p = m["planner"]
            print(f"{name:12s}{planner:>9s}{_f(m.get('agreement')):>8s}{_f(act.get('framing_error_p50'), '{:.2%}'):>15s}"
                  f"{_f(act.get('framing_error_p95'), '{:.1%}'):>8s}{_f(act.get('framing_error_truth_p50'), '{:.2%}'):>10s}"
                  f"{_f(_mods(m).get('framing')):>8s}{_f(_mods(m).get('angle')):>7s}{_f(_mods(m).get('combined')):>7s}"
                  f"{_f(m.get('false_modifier_activations_per_min'), '{:.2f}'):>10s}"
                  f"{viol:>11d}{m['recoveries']:>7d}"
                  f"{_f(p.get('solve_ms_p50'), '{:.1f}'):>10s}{_f(p.get('solve_ms_p99'), '{:.1f}'):>8s}"
                  f"{p.get('failures', 0):>7d}{m['realtime_factor']:>8.2f}")
            if planner == "mpc":
                good = ((m.get("agreement") or 0) >= TARGETS["agreement"] and viol == 0 and m["recoveries"] == 0
                        and (_action_fe(m) if _action_fe(m) is not None else 1) <= TARGETS["action_fe_p50"])
                ok = ok and good

    kinds_ok = print_kinds(names, planners, results)
    action_ok = print_action(names, results) if "baseline" in planners else None
    footing_ok = print_action_footing(names, results) if "baseline" in planners else None

    # ---- targets
    checks = [("#14: every kind settled p50 <= 2 %, p95 <= 10 %, settle p95 <= 0.8 s, agreement >= 0.95",
               kinds_ok, "")]
    if action_ok is not None:
        checks.append(("#14: action framing p50 (truth) <= 0.5x the baseline's, camera jerk <= 0.5x", action_ok, ""))
        checks.append(("#14 at equal footing: action offset p50 at the true hands (mm) <= 0.5x the baseline's",
                       footing_ok, ""))
    m = results.get(f"{longest}/mpc") or {}
    if "error" not in m and m:
        checks.append((f"no video >= {TARGETS['rtf_no_video']:g}x real time", m["realtime_factor"] >= TARGETS["rtf_no_video"],
                       f"{m['realtime_factor']:.2f}x"))
    v = results.get("video")
    if v and "error" not in v:
        checks.append((f"640x360 video >= {TARGETS['rtf_video']:g}x real time", v["realtime_factor"] >= TARGETS["rtf_video"],
                       f"{v['realtime_factor']:.2f}x"))
        checks.append(("peak RSS <= 1.5 GB (video take, main + render worker)", _rss(v) <= TARGETS["rss_mb"],
                       f"{_rss(v):.0f} MB"))
        if v.get("log_mb_per_min") is not None:
            checks.append((f"video take's log <= {TARGETS['log_mb_per_min']:g} MB per minute (with the Foxglove scene)",
                           v["log_mb_per_min"] <= TARGETS["log_mb_per_min"], f"{v['log_mb_per_min']:.2f} MB/min"))
    ours = [results.get(f"{n}/mpc") for n in names]
    ours = [x for x in ours if x and "error" not in x]
    if ours:
        checks.append(("agreement >= 0.9 on every scenario", all((x.get("agreement") or 0) >= 0.9 for x in ours),
                       ", ".join(f"{_f(x.get('agreement'), '{:.2f}')}" for x in ours)))
        checks.append((f"modifier agreement >= {TARGETS['modifier_agreement']:g} on every scenario",
                       all((_mods(x).get("combined") or 0) >= TARGETS["modifier_agreement"] for x in ours),
                       ", ".join(_f(_mods(x).get("combined"), "{:.2f}") for x in ours)))
        checks.append(("no false modifier activation", all(x.get("false_modifier_activations", 1) == 0 for x in ours),
                       ", ".join(str(x.get("false_modifier_activations", "n/a")) for x in ours)))
        checks.append(("zero limit violations", all(sum(x["limits"].values()) == 0 for x in ours), ""))
        checks.append(("zero recoveries", all(x["recoveries"] == 0 for x in ours), ""))
        checks.append(("action framing error median <= 3 %",
                       all((_action_fe(x) if _action_fe(x) is not None else 1) <= 0.03 for x in ours),
                       ", ".join(_f(_action_fe(x), "{:.1%}") for x in ours)))
    print("\nTargets")
    for label, passed, value in checks:
        print(f"  [{'x' if passed else ' '}] {label}{': ' + value if value else ''}")
    all_ok = ok and all(p for _, p, _ in checks)

    if getattr(args, "json", None):
        slim = {k: {kk: vv for kk, vv in m.items() if kk not in ("transitions",)} for k, m in results.items()}
        Path(args.json).write_text(json.dumps({"scenarios": names, "speed_scenario": longest, "quick": quick,
                                               "targets": TARGETS, "results": slim,
                                               "checks": [{"target": a, "met": b, "value": c} for a, b, c in checks]},
                                              indent=2) + "\n")
    if tmp is not None:
        tmp.cleanup()
    return 0 if all_ok else 1
