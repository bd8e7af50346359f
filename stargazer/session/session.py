"""One take: cues -> director -> planner -> 1 kHz smoother -> safety checks -> backend, logged.

The loop runs on a session clock in 1 ms steps, so a take is deterministic given its seed
(``--fast`` runs as fast as the machine allows, ``--realtime`` paces the clock to the wall)::

    cfg = SessionConfig(tree="trees/stargazer.yaml", out="out", video=False)
    session = build_session(cfg, source=ScenarioSource("smoke", seed=0))
    result = session.run()            # writes out/session.mcap, out/metrics.json (+ video, timeline)
    result.metrics["agreement"]

Stages (each may be swapped, e.g. by the fault benchmark or a replay):

* every sensor frame from ``source.poll(t)`` -> ``detector.update(state)`` -> latest cues;
* the director ticks at ``director_rate`` (30 Hz) on the latest cues, with the previous
  planner feedback, and checks for tree edits (``poll_reload``) at each tick boundary;
* every planner period (0.1 s) the active request goes to ``planner.update``; its next
  waypoint becomes the smoother's target;
* every 1 ms the :class:`~stargazer.robot.guarded_stream.GuardedStream` (the same one the
  robot node runs) takes the smoother's sample through the limit gate (a violation never
  reaches the robot: the arm stops), the instructor keep-out (every 10 ms), the limit
  monitor and the command log, to the backend; its
  :class:`~stargazer.session.watchdog.Watchdog` stops the arm (jerk-limited) when the cues,
  the director or the planner stall, and lets it resume when they return;
* video frames are rendered at ``fps`` with the eased zoom (:mod:`.outputs.frames`);
* the monitor's live controls (pause, step, inject, reload: :mod:`.controls`) act at
  director-tick boundaries; :mod:`.schedule` says which stage runs at which 1 ms step.

Every stage is held to its contract in :mod:`.stages` (no-op defaults for what it does not do).

Exceptions from the detector, director, planner or backend are caught, logged on
``/session/event`` and the take goes on.
"""

from __future__ import annotations

import dataclasses
import json
import math
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from ..cues.cueset import Cues
from ..director.director import PlannerFeedback
from ..planner.framing import framing_error, framing_offset
from ..planner.request import PlannerInput
from ..robot.guarded_stream import GuardedStream
from ..robot.keepout import KeepOut
from .config import SessionConfig, SessionResult
from .controls import LiveControls
from .outputs.foxglove import FoxgloveScene
from .outputs.frames import Frames
from .outputs.log import SessionLog, plain
from .outputs.metrics import compute_metrics, scenario_expected_modifiers
from .progress import Progress
from .schedule import DT, Schedule
from .stages import as_backend, as_detector, as_director, as_monitor, as_planner, as_source
from .watchdog import Watchdog


__all__ = ["Session", "SessionConfig", "SessionResult", "DT"]


def _finite_state(state):
    """Drop joints that are not finite 3-vectors or are far outside the workcell (counted)."""
    joints = getattr(state, "joints", None)
    if joints is None:
        return state, 0
    try:  # fast path: every joint a finite 3-vector inside the workcell
        arr = np.array(list(joints.values()), float)
        if arr.shape == (len(joints), 3) and np.isfinite(arr).all() and (np.abs(arr) <= 10.0).all() \
                and math.isfinite(state.t):
            return state, 0
    except (TypeError, ValueError):
        pass
    bad = [k for k, v in joints.items()
           if np.shape(v) != (3,) or not np.all(np.isfinite(v)) or np.any(np.abs(np.asarray(v, float)) > 10.0)]
    if not bad and np.isfinite(state.t):
        return state, 0
    if not np.isfinite(state.t):
        return None, len(joints)
    keep = {k: v for k, v in joints.items() if k not in bad}
    return dataclasses.replace(state, joints=keep), len(bad)


class Session:
    """The run loop.  Build one with :func:`~stargazer.session.build.build_session`, or pass the stages yourself."""

    def __init__(self, config: SessionConfig, *, source, detector, director, planner, backend, kin=None,
                 monitor=None, shots=None):
        from ..robot.kinematics import NEUTRAL_Q, default_kinematics

        self.cfg = config
        self.source = source
        self.detector = detector
        self.director = director
        self.planner = planner
        self.backend = backend
        self.kin = kin or default_kinematics()
        self.monitor = monitor
        self.shots = shots
        self.out = Path(config.out)
        self.q0 = np.asarray(config.q0 if config.q0 is not None else NEUTRAL_Q, float)
        # metrics records kept in memory (small topics only)
        self.records: dict[str, list[dict]] = {k: [] for k in ("/director/shot", "/planner", "/expected", "/cues", "/session/event")}
        self.events = self.records["/session/event"]
        self.exceptions = 0
        self._err_counts: dict[str, int] = {}
        self._interrupted = False
        self.stream: GuardedStream | None = None
        #: the session clock (s), readable from other threads
        self.t_now = 0.0

    # the stages, held to their contracts (stages.py) however they are set: the fault bench and
    # the tests swap them after the session is built
    source = property(lambda self: self._source, lambda self, v: setattr(self, "_source", as_source(v)))
    detector = property(lambda self: self._detector, lambda self, v: setattr(self, "_detector", as_detector(v)))
    director = property(lambda self: self._director, lambda self, v: setattr(self, "_director", as_director(v)))
    planner = property(lambda self: self._planner, lambda self, v: setattr(self, "_planner", as_planner(v)))
    backend = property(lambda self: self._backend, lambda self, v: setattr(self, "_backend", as_backend(v)))
    monitor = property(lambda self: self._monitor, lambda self, v: setattr(self, "_monitor", as_monitor(v)))

    @property
    def smoother(self):
        """The guarded stream's smoother (its commanded state is what the planner starts from)."""
        return self.stream.smoother

    # ------------------------------------------------------------------ logging helpers
    def _emit(self, topic: str, msg: dict, keep: bool | dict = False) -> None:
        self.log.write(topic, msg)
        self.scene.observe(topic, msg)  # the foxglove.* mirror (skeletons, events, shots)
        if keep:
            self.records[topic].append(msg if keep is True else keep)

    def _event(self, t: float, kind: str, message: str, **extra) -> None:
        msg = {"t": round(t, 6), "kind": kind, "message": message, **extra}
        self._emit("/session/event", msg, keep=True)
        if self.monitor is not None:
            self._publish("event", msg)

    def _publish(self, kind: str, data) -> None:
        if self.monitor is None:
            return
        try:
            self.monitor.publish(kind, data)
        except Exception:  # a monitor problem never stops the take
            pass

    def _fault(self, t: float, where: str, err: BaseException) -> None:
        self.exceptions += 1
        self._err_counts[where] = self._err_counts.get(where, 0) + 1
        n = self._err_counts[where]
        if n <= 3 or n % 100 == 0:
            self._event(t, "error", f"{where}: {type(err).__name__}: {err}", where=where, count=n)

    # ------------------------------------------------------------------ stages
    def _director_tick(self, t: float) -> None:
        frames = []
        try:
            frames = self.source.poll(t)
        except Exception as err:
            self._fault(t, "source", err)
        provides_cues = self.source.provides_cues
        for f in frames:
            f, dropped = _finite_state(f)
            if dropped:
                self._dropped_joints += dropped
            if f is None:
                continue
            self._emit("/instructor", f.to_dict())
            if not provides_cues:
                try:
                    self._cues = self.detector.update(f, camera_position=self._camera_pos)
                except Exception as err:
                    self._fault(t, "detector", err)
                    continue
            self.watchdog.feed("cues", t)
        if provides_cues:
            c = self.source.cues_at(t)
            if c is not None:
                self._cues = c
                if abs(c.t - t) < 1.0 / self.cfg.director_rate + 1e-6:
                    self.watchdog.feed("cues", t)
        cues = self._cues
        if cues is None:
            cues = Cues(t=t)
        elif cues.t != t:
            cues = dataclasses.replace(cues, t=t)
        cues = self.controls.inject(cues, t)
        self._emit("/cues", cues.to_dict(), keep={"t": t, "flags": dict(cues.flags)})
        self.keepout.set_instructor(cues)

        exp = None
        try:
            exp = self.source.expected(t)
        except Exception as err:
            self._fault(t, "source", err)
        if exp != self._expected or t == 0.0:
            self._expected = exp
            self._emit("/expected", {"t": t, "shot": exp}, keep=True)

        # hot reload at the tick boundary: an edit never stops the take
        self._n_ticks += 1
        if self._n_ticks % 8 == 0:
            try:
                # a live take never waits for a parse; off the wall clock the edit lands at this
                # tick boundary, so a --fast take stays a function of its inputs
                res = self.director.poll_reload(wait=0.0 if self._paced else 2.0)
            except Exception as err:
                self._fault(t, "reload", err)
                res = None
            if res is not None and res is not False:
                errors = res if isinstance(res, (list, tuple)) else []
                if errors:
                    self._event(t, "reload_error", "; ".join(str(e) for e in errors))
                else:
                    self._event(t, "reload", "tree reloaded")
                    self._publish_tree()

        try:
            out = self.director.tick(cues, self._feedback)
        except Exception as err:
            self._fault(t, "director", err)
            return
        self._feedback = None
        self.watchdog.feed("director", t)
        self._dout = out
        sd = out.snapshot.to_dict()
        sd["t"] = t
        self._emit("/director/tick", sd)
        self._publish("tick", sd)
        if out.request is not None:
            self._request = out.request
        framing, angle = out.modifiers.framing, out.modifiers.angle
        movement = out.movement or "track"
        key = (out.shot, out.kind, framing, angle, movement)
        if key != self._shot_key:
            self._shot_key = key
            rec = {"t": t, "shot": out.shot, "kind": out.kind, "modifiers": {"framing": framing, "angle": angle},
                   "movement": movement, "cue": out.cue}
            self._shot_rec = rec
            self._emit("/director/shot", rec, keep=True)
            self._publish("shot", rec)
        if self.monitor is not None:
            self._publish("cues", cues.to_dict())

    def _planner_tick(self, t: float) -> None:
        stream = self.stream
        cur = stream.smoother.output()
        req = self._request
        status, solve_ms, res = "hold", 0.0, None
        if req is not None:
            if self._dout is not None and self._dout.request is None:
                req = dataclasses.replace(req, subject_velocity=np.zeros(3))  # subject lost: hold the framing
            self.keepout.set_request(req)
            try:
                res = self.planner.update(PlannerInput(t=t, q=cur.q, dq=cur.dq, request=req))
            except Exception as err:
                self._fault(t, "planner", err)
                res = None
                status = "error"
            if res is not None:
                status, solve_ms = res.status, float(res.solve_ms)
                if np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.dq)):
                    plan = res.trajectory
                    if plan is not None and len(plan) > 2 and self.planner.follows_horizon:
                        stream.follow(plan, res.dt)  # Ruckig tracks the planned horizon
                    else:
                        stream.set_target(res.q, res.dq)
                else:
                    status = "invalid"
            if status == "ok":
                self.watchdog.feed("planner", t)
            # the planner's own verdict when it gives one, else: failing 3 cycles running
            self._not_ok = 0 if status == "ok" else self._not_ok + 1
            infeasible = None if res is None else res.infeasible
            if infeasible is None:
                infeasible = self._not_ok >= 3
            self._feedback = PlannerFeedback(status=status, infeasible=bool(infeasible))
        else:
            self.watchdog.feed("planner", t)  # nothing to plan yet is not a stall

        # the actual camera pose, from the robot's state
        try:
            st = self.backend.state()
            q_meas, dq_meas = np.asarray(st.q, float), np.asarray(st.dq, float)
        except Exception as err:
            self._fault(t, "backend.state", err)
            q_meas, dq_meas = cur.q, cur.dq
        T = self.kin.camera_pose(q_meas)
        self._camera_pos = T[:3, 3].copy()
        self.source.observe_camera(self._camera_pos)  # a simulated instructor looks at the real lens
        err_actual = err_truth = off_truth = None
        if req is not None:
            err_actual = framing_error(T, req)
            p_truth = self._truth_point(t, req)
            if p_truth is not None:
                err_truth = framing_error(T, req, subject=p_truth)
                off_truth = framing_offset(T, req, subject=p_truth)
        rec = {
            "t": t, "status": status, "solve_ms": round(solve_ms, 4),
            "framing_error": None if res is None or not math.isfinite(res.framing_error) else round(float(res.framing_error), 6),
            "framing_error_actual": None if err_actual is None else round(float(err_actual), 6),
            "framing_error_truth": None if err_truth is None else round(float(err_truth), 6),
            # the same miss at equal footing (#14): metres at the true subject's depth, and over the
            # width the shot asks for (a camera standing farther back gains nothing)
            "framing_offset_truth_m": None if off_truth is None else round(off_truth.metres, 6),
            "framing_error_truth_shot": None if off_truth is None else round(off_truth.shot_width, 6),
            "q": None if res is None else np.round(res.q, 6).tolist(),
            "dq": None if res is None else np.round(res.dq, 6).tolist(),
            "camera_position": np.round(T[:3, 3], 5).tolist(),
            "cost": None if res is None or not math.isfinite(res.cost) else float(res.cost),
            "shot": None if self._dout is None else self._dout.shot,
        }
        self._emit("/planner", rec, keep={k: rec[k] for k in ("t", "status", "solve_ms", "framing_error_actual", "q",
                                                              "framing_error_truth", "framing_offset_truth_m",
                                                              "framing_error_truth_shot", "shot")})
        self._emit("/robot/state", {"t": t, "q": np.round(q_meas, 6).tolist(), "dq": np.round(dq_meas, 6).tolist()})
        self.scene.plan(t, req, res, q_meas, self.keepout)  # frustum, subject, horizon, keep-out (never raises)

    def _overlay_info(self) -> dict:
        rec = self._shot_rec or {}
        c = self._cues
        return {"shot": rec.get("shot"), "kind": rec.get("kind"),
                "framing": rec.get("modifiers", {}).get("framing", "normal"),
                "angle": rec.get("modifiers", {}).get("angle", "standard"),
                "movement": rec.get("movement", "track"),
                "point_left": bool(c is not None and c.flag("point_left")),
                "point_right": bool(c is not None and c.flag("point_right"))}

    def _publish_sensing(self, t: float) -> None:
        """The sensing camera's picture, what it sensed drawn on, for the monitor (a third of the video rate)."""
        try:
            img = self.source.preview()
            if img is None:
                return
            from ..sensing.draw import preview_jpeg

            jpg = preview_jpeg(img)
            if jpg is not None:
                self._publish("sensing", jpg)
        except Exception as err:  # a preview never stops the take
            self._fault(t, "sensing preview", err)

    def _publish_tree(self) -> None:
        if self.monitor is None:
            return
        try:
            self._publish("tree", self.director.tree_structure())
        except Exception:
            pass

    def _truth_point(self, t: float, req) -> np.ndarray | None:
        """Where the request's subject really is (simulated takes), else None."""
        try:
            truth = self.source.truth(t)
            if truth is None:
                return None
            from .outputs.truth import true_subject

            return true_subject(req, self._cues, truth, scene=self.source.scene)
        except Exception as err:  # scoring never stops the take
            self._fault(t, "truth", err)
            return None

    # ------------------------------------------------------------------ run
    def run(self) -> SessionResult:
        cfg = self.cfg
        self.out.mkdir(parents=True, exist_ok=True)
        outputs: dict[str, Path] = {"log": self.out / "session.mcap", "metrics": self.out / "metrics.json"}
        self.log = SessionLog(outputs["log"])
        self.scene = FoxgloveScene.for_session(self.log, self.kin, cfg, self.source, faults=self._fault)
        self._err_counts = {}
        duration = self.source.duration
        if cfg.duration is not None:
            duration = cfg.duration if duration is None else min(cfg.duration, duration)
        if duration is None:
            duration = float("inf")
        started = time.time()
        self._emit("/session/meta", {"t": 0.0, "tree": str(cfg.tree), "scenario": cfg.scenario_name,
                                     "source": self.source.name, "backend": cfg.backend,
                                     "planner": cfg.planner, "seed": cfg.seed, "started": started,
                                     "duration": None if math.isinf(duration) else duration,
                                     "fps": cfg.fps if cfg.video else None, "size": list(cfg.size),
                                     "detectors": cfg.detectors, "sensor": self.source.sensor_model()})

        self.outputs = outputs
        # a monitor elsewhere (the director node's, on the bus) draws its own preview
        monitor_frames = self.monitor is not None and self.monitor.wants_frames
        self.frames = Frames(cfg, self.out, emit=self._emit, faults=self._fault, events=self._event,
                             publish=self._publish, monitor_frames=monitor_frames, clock=lambda: self.t_now,
                             scene=self.scene, props=self.source.scene)
        try:
            self.frames.open(self.backend.name, outputs)
        except Exception:
            self.log.close()
            raise

        self.backend.start(self.q0)
        self.planner.reset(self.q0)
        self.watchdog = Watchdog(cfg.watchdog)
        self.keepout = KeepOut(cfg.keepout_head, cfg.keepout_hands)
        self.stream = GuardedStream(self.backend, self.kin, self.q0, dt=DT, keepout=self.keepout,
                                    watchdog=self.watchdog, events=self._event, faults=self._fault,
                                    write=self.log.write, log_commands=cfg.log_commands)
        self.controls = LiveControls(self.monitor, self.director, events=self._event)
        self._camera_pos = self.kin.camera_pose(self.q0)[:3, 3]
        self.source.observe_camera(self._camera_pos)
        self._cues = None
        self._dout = None
        self._request = None
        self._feedback = None
        self._shot_key = None
        self._shot_rec = None
        self._expected = object()
        self._not_ok = 0
        self.t_now = 0.0
        self._dropped_joints = 0
        self._n_ticks = -1
        self._publish_tree()

        n_steps = None if math.isinf(duration) else int(round(duration / DT))
        sched = Schedule(cfg.director_rate, self.planner.period, cfg.fps)
        paced = self._paced = cfg.realtime or self.source.live
        frame_budget = 1.0 / cfg.fps  # a live take this far behind the wall clock skips its next picture
        self._lag: list[float] = []  # seconds behind the wall clock at planner ticks (live takes)
        self._skips, self._skipped_s = 0, 0.0
        bar = Progress(None if n_steps is None else duration, label="session", enabled=cfg.progress)
        old_term = None
        try:
            old_term = signal.signal(signal.SIGTERM, self._on_term)
        except ValueError:  # not the main thread
            pass
        wall0 = time.perf_counter()
        completed = False
        i = 0
        try:
            while (n_steps is None or i < n_steps) and not self._interrupted:
                t = self.t_now = i * DT
                if sched.director(i):
                    paused = self.controls.wait(t, lambda: self._interrupted)
                    if paused:
                        wall0 += paused
                        self.source.rebase(t)  # a live source's stamps go on from here
                    self._director_tick(t)
                    self.scene.robot(t, self.stream.q)  # /tf at 30 Hz
                if sched.planner(i):
                    self._planner_tick(t)
                    if paced:
                        ahead = t - (time.perf_counter() - wall0)
                        if ahead > 0:
                            time.sleep(ahead)
                        self._lag.append(max(0.0, -ahead))
                        if -ahead > cfg.max_lag:  # far behind: the take goes on from now, not from the past
                            wall0 -= ahead
                            self._skips += 1
                            self._skipped_s += -ahead
                            self.source.rebase(t)
                            if self._skips == 1 or self._skips % 20 == 0:
                                self._event(t, "behind", f"the take was {-ahead:.2f} s behind the wall clock: it goes "
                                            f"on from now ({self._skips} skips, {self._skipped_s:.1f} s so far)",
                                            count=self._skips)
                    wall = time.perf_counter() - wall0
                    bar.update(t, note=f"{t / wall:.1f}x real time" if wall > 0 else "")
                frame_due = sched.frame(i)  # (advances the frame schedule: ask once per step)
                if frame_due and self.monitor is not None and self.monitor.wants_frames and sched.frames % 3 == 1:
                    self._publish_sensing(t)
                if frame_due:
                    # a live take keeps the wall clock: the pictures give, never the control loop or the cues
                    behind = paced and (time.perf_counter() - wall0) - t > frame_budget
                    if behind or (paced and self.frames.busy()):
                        self.frames.drop(t, sched.frames - 1, "behind the wall clock" if behind else "renderer busy")
                    else:
                        self.frames.frame(t, sched.frames - 1, q=self.stream.q, request=self._request,
                                          info=self._overlay_info(), source=self.source, backend=self.backend)
                self.stream.update(t + DT)
                i += 1
            completed = not self._interrupted
        except KeyboardInterrupt:
            self._interrupted = True
        finally:
            wall = time.perf_counter() - wall0
            t_end = i * DT
            if old_term is not None:
                signal.signal(signal.SIGTERM, old_term)
            bar.update(t_end, force=True)
            bar.close()
            if self._interrupted:
                self._event(t_end, "interrupted", "session interrupted; outputs cover what ran")
            self._finish(t_end, wall, outputs)
        return SessionResult(self.out, self.metrics, outputs, list(self.events), completed, self.exceptions,
                             self.records)

    def stop(self) -> None:
        """Ask a running take (e.g. in another thread) to end at the next 1 ms step; outputs are written."""
        self._interrupted = True

    def _on_term(self, signum, frame) -> None:
        self._interrupted = True

    def _finish(self, t_end: float, wall: float, outputs: dict) -> None:
        cfg = self.cfg
        stream = self.stream
        stopped_at_end = bool(stream.stopped)
        frames, worker_rss = self.frames.close(t_end)
        try:
            stream.finish(t_end)  # brake to rest, as the robot node does, before letting go
        except Exception as err:
            self._fault(t_end, "backend", err)
        try:
            self.backend.stop()
        except Exception as err:
            self._fault(t_end, "backend.stop", err)
        try:
            self.backend.close()
        except Exception as err:
            self._fault(t_end, "backend.close", err)
        extra = {
            "scenario": cfg.scenario_name, "tree": str(cfg.tree), "backend": cfg.backend, "planner_kind": cfg.planner,
            "seed": cfg.seed, "detectors": cfg.detectors, "sensor": self.source.sensor_model(),
            "video_frames": frames, "video_frames_dropped": self.frames.dropped, "render_worker_peak_rss_mb": worker_rss,
            "fps": cfg.fps if cfg.video else None, "exceptions_caught": self.exceptions,
            "errors_by_stage": dict(self._err_counts), "dropped_joints": self._dropped_joints,
            "gate_blocked": stream.gate.blocked, "smoother_rejected": stream.smoother.rejected,
            "arm_stopped_at_end": stopped_at_end, "completed": not self._interrupted,
            "limit_peaks": dict(stream.monitor.peak_ratio),
            "source_stats": plain(self.source.stats),
        }
        if self.frames.camera is not None:
            extra["camera"] = {"source": str(cfg.camera), "frames_held": self.frames.camera_held}
        if cfg.realtime or self.source.live:
            lag = np.asarray(self._lag or [0.0]) * 1000.0  # behind the wall clock at each planner tick
            extra["live"] = {"lag_ms_p50": round(float(np.percentile(lag, 50)), 2),
                             "lag_ms_p99": round(float(np.percentile(lag, 99)), 2),
                             "lag_ms_max": round(float(lag.max()), 2),
                             "clock_skips": self._skips, "skipped_s": round(self._skipped_s, 3),
                             "video_frames_dropped": self.frames.dropped}
        self.metrics = compute_metrics(self.records, duration=t_end, wall_s=wall, limits=stream.counts,
                                       settle_tolerance=cfg.settle_tolerance, extra=extra,
                                       expected_modifiers=scenario_expected_modifiers(self.source.scenario))
        self._emit("/session/event", {"t": t_end, "kind": "end", "message": f"session ended after {t_end:.2f} s"})
        self.log.close()
        outputs["metrics"].write_text(json.dumps(plain(self.metrics), indent=2) + "\n")
        if cfg.timeline:
            try:
                from .outputs.timeline import render_timeline

                outputs["timeline"] = self.out / "timeline.png"
                render_timeline(outputs["log"], outputs["timeline"], keyframes_from=outputs.get("video"))
            except ImportError:
                outputs.pop("timeline", None)
            except Exception as err:
                outputs.pop("timeline", None)
                print(f"warning: timeline not drawn: {type(err).__name__}: {err}", file=sys.stderr)
                traceback.print_exc(limit=3, file=sys.stderr)
        try:
            self.source.close()
        except Exception:
            pass
