"""Scores of one take, computed from its log records (``metrics.json``).

Works on the records of a running session or on a finished log, so a replay or a log from
another machine is scored the same way::

    from stargazer.session.outputs.log import read_topics
    m = compute_metrics(read_topics("out/session.mcap"), duration=60.0, wall_s=9.5,
                        limits={"position_violations": 0, ...})
    m["agreement"], m["shots"]["action"]["framing_error_p50"], m["transitions"][0]["latency_s"]

What is measured:

* ``shots`` / ``kinds``: time each shot (shot kind) was active and the framing error of the
  *actual* camera pose (``/planner`` ``framing_error_actual``), p50/p95, fraction of width,
  against the sensed subject the planner framed; in a simulated take also
  ``framing_error_truth_p50/p95``, against where the subject really was (sensor noise and
  latency included: what the viewer sees), and beside it, at equal footing whatever distance the
  camera keeps (#14), ``framing_offset_truth_m_p50/p95`` (the true subject's distance from the
  ray it should lie on, in metres at its depth) and ``framing_error_truth_shot_p50/p95`` (that
  over the frame's width at the shot's own distance; :func:`~stargazer.planner.framing.framing_offset`);
  ``framing_error_settled_p50/p95`` (and ``framing_error_truth_settled_p50/p95``) count only
  the samples after the shot has settled (from ``settle_s`` after its change on; a shot that
  never settles counts from ``SETTLE_TARGET_S`` on), and ``settle_s_p50/p95`` its entries;
* ``transitions``: every shot change with the cue that caused it, ``latency_s`` from that
  cue's rising edge in ``/cues`` to the change, and ``settle_s`` from the change to the first
  framing error within ``settle_tolerance``.  A change whose cue last rose before the previous
  shot began (typically back into a shot that was left while its cue stayed on) is a
  ``reentry``: its latency runs from the previous shot's start, not from that old edge;
* ``agreement``: fraction of the take in which the active shot kind (or name) matches the
  scenario's expected shot (``/expected``);
* ``modifier_agreement`` (when the scenario's expected modifiers are known: the
  ``expected_modifiers`` argument, :meth:`~stargazer.sim.scenario.Scenario.expected_modifier_intervals`):
  fraction of the take in which the framing, the angle, and both together match the expected
  ones; ``false_modifier_activations`` / ``false_modifier_activations_per_min``: times the take
  went tight or high where the scenario never asked for it (see :func:`modifier_agreement`);
* ``high_angle``: every interval with the ``high`` angle modifier, the camera's pitch below the
  horizontal (degrees, from the planner's joint solution) p50 and max, the framing error from
  :data:`HIGH_SETTLE_S` into the interval on (``framing_error_p50/p95``, and
  ``framing_error_truth_p50/p95`` in simulated takes), and ``pitch_deg_p50`` of the rest of the
  take beside them (``high_angle_otherwise_pitch_deg_p50``);
* ``planner``: solve time p50/p99, failures (status other than ``ok``);
* ``limits``: 1 kHz limit violations (from :class:`~stargazer.robot.limits_check.LimitMonitor`);
* ``recoveries``: times the arm had to stop (``/session/event`` kind ``stop``), by reason.
"""

from __future__ import annotations

import bisect
import math
import resource
import sys
from typing import Iterable, Mapping

import numpy as np

SETTLE_TOLERANCE = 0.05
#: a shot that never settles is scored from this long after its change on
SETTLE_TARGET_S = 0.8


def _pct(values: Iterable[float], q: float) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def peak_rss_mb() -> float:
    """Peak resident memory of this process (MB)."""
    ru = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return ru / (1024.0 * 1024.0) if sys.platform == "darwin" else ru / 1024.0


def shot_intervals(shots: list[dict], duration: float) -> list[tuple[float, float, dict]]:
    """``[(t0, t1, shot record)]`` from the ``/director/shot`` change records."""
    out = []
    for i, rec in enumerate(shots):
        t0 = float(rec["t"])
        t1 = float(shots[i + 1]["t"]) if i + 1 < len(shots) else max(duration, t0)
        if t1 > t0 or i + 1 == len(shots):
            out.append((t0, t1, rec))
    return out


#: modifier values that are an activation (a cue changed the shot), per modifier
ACTIVE_MODIFIERS = {"framing": "tight", "angle": "high"}
#: seconds an activation may start before or end after the expected interval of the same value
ACTIVATION_TOLERANCE_S = 1.0


def _mod_runs(intervals) -> list[tuple[float, float, str]]:
    """Merged ``(t0, t1, value)`` runs of one modifier."""
    out: list[list] = []
    for t0, t1, v in intervals:
        if out and out[-1][2] == v and abs(out[-1][1] - t0) < 1e-9:
            out[-1][1] = t1
        elif t1 > t0:
            out.append([t0, t1, v])
    return [tuple(r) for r in out]


def modifier_agreement(shots: list[dict], expected: list, duration: float, step: float = 0.01,
                       tolerance_s: float = ACTIVATION_TOLERANCE_S) -> dict:
    """Framing and angle of the take against the scenario's expected modifiers.

    ``shots`` are ``/director/shot`` records (``modifiers: {framing, angle}``), ``expected`` is
    ``[(t0, t1, (framing, angle))]`` (:meth:`Scenario.expected_modifier_intervals`)::

        m = modifier_agreement(records["/director/shot"], scenario.expected_modifier_intervals(), 60.0)
        m["framing"], m["angle"], m["combined"], m["false_activations"]

    Agreement is the fraction of 10 ms samples where the value matches.  An *activation* is a
    run of ``tight`` framing or ``high`` angle in the take; it is false when it overlaps no
    expected run of the same value widened by ``tolerance_s`` on each side (a late or early
    switch is an agreement loss, not a false activation).
    """
    duration = float(duration)
    ivs = shot_intervals(shots, duration)
    actual = {k: [(a, b, (r.get("modifiers") or {}).get(k, "normal" if k == "framing" else "standard"))
                  for a, b, r in ivs] for k in ACTIVE_MODIFIERS}
    want = {"framing": [(a, b, v[0]) for a, b, v in expected], "angle": [(a, b, v[1]) for a, b, v in expected]}
    grid = np.arange(0.0, duration, step)
    out: dict = {}
    hits = {}
    for k in ACTIVE_MODIFIERS:
        at, av = [a for a, _, _ in actual[k]], [v for _, _, v in actual[k]]
        wt, wv = [a for a, _, _ in want[k]], [v for _, _, v in want[k]]
        hits[k] = np.array([_step_lookup(at, av, t) == _step_lookup(wt, wv, t) for t in grid], bool)
        out[k] = float(hits[k].mean()) if len(grid) else None
    out["combined"] = float((hits["framing"] & hits["angle"]).mean()) if len(grid) else None
    false = []
    for k, active in ACTIVE_MODIFIERS.items():
        expected_on = [(a - tolerance_s, b + tolerance_s) for a, b, v in _mod_runs(want[k]) if v == active]
        for a, b, v in _mod_runs(actual[k]):
            if v == active and not any(lo < b and a < hi for lo, hi in expected_on):
                false.append({"t": round(a, 3), "modifier": k, "value": v, "duration_s": round(b - a, 3)})
    minutes = duration / 60.0
    out["false_activations"] = len(false)
    out["false_activations_per_min"] = len(false) / minutes if minutes > 0 else None
    out["false"] = sorted(false, key=lambda f: f["t"])
    return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in out.items()}


def modifier_fields(shots: list[dict], expected: list, duration: float) -> dict:
    """The ``metrics.json`` keys of :func:`modifier_agreement`: ``modifier_agreement``
    (framing, angle, combined), ``false_modifier_activations``, ``..._per_min``, ``..._list``."""
    mods = modifier_agreement(shots, expected, duration)
    return {"modifier_agreement": {k: mods[k] for k in ("framing", "angle", "combined")},
            "false_modifier_activations": mods["false_activations"],
            "false_modifier_activations_per_min": mods["false_activations_per_min"],
            "false_modifier_activation_list": mods["false"]}


def scenario_expected_modifiers(scenario) -> list | None:
    """The expected ``(t0, t1, (framing, angle))`` of a scenario (a :class:`Scenario`, a bundled
    name or a path, e.g. a log's ``/session/meta`` ``scenario``), or None if it cannot be loaded."""
    if scenario is None:
        return None
    try:
        from ...sim.scenario import Scenario

        sc = scenario if hasattr(scenario, "expected_modifier_intervals") else Scenario.load(str(scenario))
        return sc.expected_modifier_intervals()
    except Exception:  # not a scenario take (UDP, replay of a foreign log): nothing to compare
        return None


def _step_lookup(times: list[float], values: list, t: float):
    i = bisect.bisect_right(times, t + 1e-9) - 1
    return values[i] if i >= 0 else None


def _rising_edges(cues: list[dict]) -> dict[str, list[float]]:
    edges: dict[str, list[float]] = {}
    prev: dict[str, bool] = {}
    for c in cues:
        flags = c.get("flags", {}) or {}
        for name in set(flags) | set(prev):
            now = bool(flags.get(name, False))
            if now and not prev.get(name, False):
                edges.setdefault(name, []).append(float(c["t"]))
            prev[name] = now
    return edges


def _cue_fired(edges: dict[str, list[float]], cue: str | None, t: float) -> float | None:
    if not cue:
        return None
    # the director names a cause like "raise_hand for 1s" or "point debounce 0.3s": its first word
    names = [cue.split()[0]] if cue.split() else [cue]
    best = None
    for n in names:
        ts = edges.get(n)
        if not ts:
            continue
        i = bisect.bisect_right(ts, t + 1e-9) - 1
        if i >= 0 and (best is None or ts[i] > best):
            best = ts[i]
    return best


def _pitch_deg(kin, q) -> float | None:
    try:
        z = kin.camera_pose(np.asarray(q, float))[:3, 2]
    except Exception:
        return None
    return float(np.degrees(np.arcsin(np.clip(-z[2], -1.0, 1.0))))


#: seconds into a high-angle interval before its framing error counts (the camera is climbing)
HIGH_SETTLE_S = 1.0


def _high_angle(intervals, planner, ptimes) -> tuple[list[dict], float | None]:
    """The camera's pitch over each ``high``-angle interval, and its median elsewhere."""
    spans: list[list[float]] = []
    for t0, t1, rec in intervals:
        if (rec.get("modifiers") or {}).get("angle") == "high":
            if spans and abs(spans[-1][1] - t0) < 1e-9:
                spans[-1][1] = t1
            else:
                spans.append([t0, t1])
    if not planner or not any(p.get("q") is not None for p in planner):
        return [], None
    from ...robot.kinematics import default_kinematics

    kin = default_kinematics()
    out = []
    for t0, t1 in spans:
        i0, i1 = bisect.bisect_left(ptimes, t0 - 1e-9), bisect.bisect_left(ptimes, t1 - 1e-9)
        pitch = [_pitch_deg(kin, planner[i]["q"]) for i in range(i0, i1) if planner[i].get("q") is not None]
        rec = {"t0": round(t0, 3), "t1": round(t1, 3), "pitch_deg_p50": _pct(pitch, 50),
               "pitch_deg_max": max((x for x in pitch if x is not None), default=None)}
        # is the subject still framed up there?  (after the camera has had HIGH_SETTLE_S to climb)
        s0 = bisect.bisect_left(ptimes, t0 + HIGH_SETTLE_S - 1e-9)
        for key, field in (("framing_error", "framing_error_actual"), ("framing_error_truth", "framing_error_truth")):
            errs = [planner[i].get(field) for i in range(s0, i1)]
            if any(e is not None for e in errs):
                rec[f"{key}_p50"], rec[f"{key}_p95"] = _pct(errs, 50), _pct(errs, 95)
        out.append(rec)
    rest = [i for i, t in enumerate(ptimes) if not any(a <= t < b for a, b in spans)][::10]  # a sample a second
    other = _pct([_pitch_deg(kin, planner[i]["q"]) for i in rest if planner[i].get("q") is not None], 50)
    return out, other


def camera_jerk(commands: list[dict], shots: list[dict], duration: float) -> dict:
    """RMS camera jerk (m/s^3) of the commanded 1 kHz stream, over the take and per shot kind.

    ``commands`` are ``/robot/command`` batches (``t`` of the first sample, ``dt``, ``q``: the
    joint positions sent, rounded to 1e-9 rad), ``shots`` the ``/director/shot`` records; the
    camera position comes from the forward kinematics of every sample, its third difference
    over ``dt^3`` is the jerk (the rounding adds about 1 m/s^3 of noise, against tens of m/s^3
    while the camera moves).  Samples after ``duration`` (the brake to rest at the end) are left
    out, as are the 3 samples after a gap in the stream (a stop the arm did not command)::

        j = camera_jerk(topics["/robot/command"], topics["/director/shot"], 60.0)
        j["rms"], j["kinds"]["action"]
    """
    ts, qs = [], []
    for b in commands:
        q = np.asarray(b.get("q") or [], float)
        if q.ndim != 2 or not len(q):
            continue
        dt = float(b.get("dt") or 0.001)
        ts.append(float(b["t"]) + dt * np.arange(len(q)))
        qs.append(q)
    if not qs:
        return {"rms": None, "kinds": {}}
    t = np.concatenate(ts)
    q = np.concatenate(qs)
    keep = t <= duration + 1e-9
    t, q = t[keep], q[keep]
    if len(t) < 4:
        return {"rms": None, "kinds": {}}
    from ...planner.casadi_fk import CameraFK
    from ...robot.kinematics import default_kinematics

    fk = CameraFK(default_kinematics()).function
    x = np.array(fk.map(len(q))(q.T)[0]).T  # (n, 3) camera positions
    dt = float(np.median(np.diff(t)))
    jerk = np.diff(x, n=3, axis=0) / dt**3
    jt = t[3:]
    gaps = np.abs(np.diff(t) - dt) > 1e-6  # a gap between samples i and i+1
    bad = np.zeros(len(jt), bool)
    for k in np.nonzero(gaps)[0]:  # jerk rows k-2 .. k use the pair (k, k+1)
        bad[max(k - 2, 0):k + 1] = True
    j2 = np.sum(jerk**2, axis=1)
    out = {"rms": float(math.sqrt(np.mean(j2[~bad]))) if np.any(~bad) else None, "kinds": {}}
    for t0, t1, rec in shot_intervals(shots, duration):
        sel = (jt >= t0) & (jt < t1) & ~bad
        e = out["kinds"].setdefault(rec.get("kind", "?"), [0.0, 0])
        e[0] += float(np.sum(j2[sel]))
        e[1] += int(np.sum(sel))
    out["kinds"] = {k: (math.sqrt(s / n) if n else None) for k, (s, n) in out["kinds"].items()}
    return out


def compute_metrics(
    records: Mapping[str, list[dict]],
    *,
    duration: float,
    wall_s: float | None = None,
    limits: Mapping[str, int] | None = None,
    settle_tolerance: float = SETTLE_TOLERANCE,
    extra: Mapping | None = None,
    expected_modifiers: list | None = None,
) -> dict:
    shots = list(records.get("/director/shot", []))
    planner = list(records.get("/planner", []))
    expected = list(records.get("/expected", []))
    cues = list(records.get("/cues", []))
    events = list(records.get("/session/event", []))
    duration = float(duration)

    intervals = shot_intervals(shots, duration)
    ptimes = [float(p["t"]) for p in planner]

    # shot changes, each with the time it took to settle
    changes = [iv for k, iv in enumerate(intervals) if k == 0 or iv[2].get("shot") != intervals[k - 1][2].get("shot")]
    settles: list[float | None] = []
    for i, (t0, _, rec) in enumerate(changes):
        t1 = changes[i + 1][0] if i + 1 < len(changes) else duration
        settle = None
        j = bisect.bisect_left(ptimes, t0 - 1e-9)
        while j < len(planner) and ptimes[j] < t1 - 1e-9:  # the next shot's first sample is not this one's
            err = planner[j].get("framing_error_actual")
            if err is not None and err <= settle_tolerance:
                settle = round(ptimes[j] - t0, 4)
                break
            j += 1
        settles.append(settle)
    change_t = [c[0] for c in changes]

    # planner samples, grouped by the shot that was active
    per_shot: dict[str, dict] = {}
    per_kind: dict[str, dict] = {}
    for t0, t1, rec in intervals:
        k = bisect.bisect_right(change_t, t0 + 1e-9) - 1
        settle = settles[k] if k >= 0 else None
        settled_from = (change_t[k] if k >= 0 else t0) + (settle if settle is not None else SETTLE_TARGET_S)
        for key, table in ((rec.get("shot", "?"), per_shot), (rec.get("kind", "?"), per_kind)):
            e = table.setdefault(key, {"time_s": 0.0, "_err": [], "_truth": [], "_serr": [], "_struth": [],
                                       "_settle": [], "_off": [], "_shotw": []})
            e["time_s"] += t1 - t0
            i0, i1 = bisect.bisect_left(ptimes, t0 - 1e-9), bisect.bisect_left(ptimes, t1 - 1e-9)
            e["_err"].extend(planner[i].get("framing_error_actual") for i in range(i0, i1))
            e["_truth"].extend(planner[i].get("framing_error_truth") for i in range(i0, i1))
            e["_off"].extend(planner[i].get("framing_offset_truth_m") for i in range(i0, i1))
            e["_shotw"].extend(planner[i].get("framing_error_truth_shot") for i in range(i0, i1))
            s0 = max(i0, bisect.bisect_left(ptimes, settled_from - 1e-9))
            e["_serr"].extend(planner[i].get("framing_error_actual") for i in range(s0, i1))
            e["_struth"].extend(planner[i].get("framing_error_truth") for i in range(s0, i1))
            if k >= 0 and abs(change_t[k] - t0) < 1e-9 and k > 0:
                e["_settle"].append(settle if settle is not None else t1 - t0)
    for table in (per_shot, per_kind):
        for e in table.values():
            errs, truth = e.pop("_err"), e.pop("_truth")
            serr, struth, sett = e.pop("_serr"), e.pop("_struth"), e.pop("_settle")
            off, shotw = e.pop("_off"), e.pop("_shotw")
            e["time_s"] = round(e["time_s"], 4)
            e["framing_error_p50"] = _pct(errs, 50)
            e["framing_error_p95"] = _pct(errs, 95)
            e["framing_error_settled_p50"] = _pct(serr, 50)
            e["framing_error_settled_p95"] = _pct(serr, 95)
            e["settle_s_p50"] = _pct(sett, 50)
            e["settle_s_p95"] = _pct(sett, 95)
            e["samples"] = sum(1 for x in errs if x is not None)
            if any(x is not None for x in truth):  # a simulated take: against the true subject too
                e["framing_error_truth_p50"] = _pct(truth, 50)
                e["framing_error_truth_p95"] = _pct(truth, 95)
                e["framing_error_truth_settled_p50"] = _pct(struth, 50)
                e["framing_error_truth_settled_p95"] = _pct(struth, 95)
            if any(x is not None for x in off):  # the same, at equal footing (see the module's doc)
                e["framing_offset_truth_m_p50"] = _pct(off, 50)
                e["framing_offset_truth_m_p95"] = _pct(off, 95)
                e["framing_error_truth_shot_p50"] = _pct(shotw, 50)
                e["framing_error_truth_shot_p95"] = _pct(shotw, 95)

    # transitions
    edges = _rising_edges(cues)
    transitions = []
    for i in range(1, len(changes)):
        t0, _, rec = changes[i]
        prev = changes[i - 1][2]
        cue = rec.get("cue")
        fired = _cue_fired(edges, cue, t0)
        reentry = False
        if fired is not None and fired < changes[i - 1][0] - 1e-9:
            # the cue rose before the previous shot began and has not risen since: this change
            # answers the previous shot ending (a re-entry), not that old edge
            fired, reentry = changes[i - 1][0], True
        transitions.append({
            "t": round(t0, 4), "cue": cue, "from": prev.get("shot"), "to": rec.get("shot"),
            "from_kind": prev.get("kind"), "to_kind": rec.get("kind"),
            "latency_s": None if fired is None else round(t0 - fired, 4),
            "settle_s": settles[i],
            **({"reentry": True} if reentry else {}),
        })

    # agreement with the scenario's expected shots, sampled every 10 ms
    agreement = None
    if expected and intervals:
        et = [float(e["t"]) for e in expected]
        ev = [e.get("shot") for e in expected]
        st = [iv[0] for iv in intervals]
        sv = [iv[2] for iv in intervals]
        grid = np.arange(0.0, duration, 0.01)
        hit = n = 0
        for t in grid:
            want = _step_lookup(et, ev, t)
            if want is None:
                continue
            have = _step_lookup(st, sv, t)
            n += 1
            if have is not None and want in (have.get("kind"), have.get("shot")):
                hit += 1
        agreement = hit / n if n else None

    high, otherwise = _high_angle(intervals, planner, ptimes)

    solve = [float(p.get("solve_ms") or 0.0) for p in planner]
    statuses: dict[str, int] = {}
    for p in planner:
        statuses[p.get("status", "?")] = statuses.get(p.get("status", "?"), 0) + 1

    stops = [e for e in events if e.get("kind") == "stop"]
    by_reason: dict[str, int] = {}
    for e in stops:
        r = e.get("reason") or str(e.get("message", "")).split(":")[0]
        by_reason[r] = by_reason.get(r, 0) + 1

    lim = {k: int(v) for k, v in (limits or {}).items()}
    for k in ("position", "velocity", "acceleration", "jerk"):
        lim.setdefault(f"{k}_violations", 0)

    out = {
        "duration_s": round(duration, 4),
        "wall_s": None if wall_s is None else round(float(wall_s), 3),
        "realtime_factor": None if not wall_s else round(duration / float(wall_s), 3),
        "agreement": None if agreement is None else round(agreement, 4),
        "shots": per_shot,
        "kinds": per_kind,
        "transitions": transitions,
        "high_angle": high,
        "high_angle_otherwise_pitch_deg_p50": otherwise,
        "planner": {
            "solve_ms_p50": _pct(solve, 50),
            "solve_ms_p99": _pct(solve, 99),
            "failures": sum(v for k, v in statuses.items() if k not in ("ok", "hold")),
            "statuses": statuses,
            "updates": len(planner),
        },
        "limits": lim,
        "recoveries": len(stops),
        "recoveries_by_reason": by_reason,
        "events": {k: sum(1 for e in events if e.get("kind") == k) for k in sorted({e.get("kind") for e in events})},
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }
    if expected_modifiers is not None:
        out.update(modifier_fields(shots, expected_modifiers, duration))
    if extra:
        out.update(extra)
    return out
