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
* every 1 ms the smoother's sample is checked by the :class:`~stargazer.robot.limits_check.
  SafetyGate` (a violation never reaches the robot: the arm stops), observed by the
  :class:`~stargazer.robot.limits_check.LimitMonitor`, checked against the instructor
  keep-out (every 10 ms) and sent to the backend;
* the :class:`~stargazer.session.watchdog.Watchdog` stops the arm (jerk-limited) when the
  cues, the director or the planner stall, and lets it resume when they return;
* video frames are rendered at ``fps`` with the eased zoom.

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .batch_limits import BatchLimitMonitor
from .log import SessionLog
from .metrics import compute_metrics
from .preview import ZOOM_TAU, ease_zoom
from .progress import Progress
from .watchdog import KeepOut, Watchdog, WatchdogConfig

DT = 0.001


@dataclass
class SessionConfig:
    tree: str | Path = "trees/stargazer.yaml"
    out: str | Path = "stargazer-out"
    backend: str = "pybullet"
    realtime: bool = False
    video: bool = True
    #: also write video_overlay.mp4 with the camera-monitor overlay
    overlay: bool = True
    fps: float = 15.0
    size: tuple[int, int] = (640, 360)
    seed: int = 0
    #: "mpc" (ours) or "baseline" (the paper's single-step SLSQP)
    planner: str = "mpc"
    #: stop after this many seconds (default: the source's duration)
    duration: float | None = None
    director_rate: float = 30.0
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    keepout_head: float = 0.25
    keepout_hands: float = 0.08
    settle_tolerance: float = 0.05
    #: time constant (s) of the eased digital zoom
    zoom_tau: float = ZOOM_TAU
    timeline: bool = True
    progress: bool = True
    monitor_port: int | None = None
    q0: Any = None
    robot_host: str | None = None
    yes: bool = False
    #: run libfranka without a real-time kernel (RealtimeConfig.Ignore; simulators, tests)
    allow_no_realtime: bool = False
    #: fraction of the arm's dynamics the Franka's own start-up move may use
    dynamics_factor: float = 0.1
    #: Franka collision thresholds (7 joint torques in Nm, 6 Cartesian force/torque values); None = the backend's defaults
    collision_torque: tuple[float, ...] | None = None
    collision_force: tuple[float, ...] | None = None
    #: log every 1 kHz command sample (batched per planner period)
    log_commands: bool = True
    #: render video in a second process (default: yes for the PyBullet backend)
    render_process: bool | None = None
    scenario_name: str | None = None
    #: a real camera for the video instead of the backend's render: a device index, a stream URL
    #: or a video file (OpenCV capture; zoom is a digital crop, eased over ``camera_zoom_time`` s)
    camera: str | int | None = None
    #: a YAML file overriding ``stargazer/cues/detectors.yaml`` (only the parameters it names)
    detectors: str | None = None
    camera_zoom_time: float = 0.6


@dataclass
class SessionResult:
    out: Path
    metrics: dict
    outputs: dict[str, Path]
    events: list[dict]
    completed: bool
    exceptions: int = 0
    #: the small topics kept in memory for the metrics ({topic: [message, ...]})
    records: dict = field(default_factory=dict)


def _fov_deg(zoom: float) -> float:
    from ..planner.request import fov_at

    return math.degrees(fov_at(zoom))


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
    """The run loop.  Build one with :func:`build_session`, or pass the stages yourself."""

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
        self._stops: dict[str, float] = {}
        self._interrupted = False
        #: the session clock (s), readable from other threads
        self.t_now = 0.0

    # ------------------------------------------------------------------ logging helpers
    def _emit(self, topic: str, msg: dict, keep: bool | dict = False) -> None:
        self.log.write(topic, msg)
        if keep:
            self.records[topic].append(msg if keep is True else keep)

    def _event(self, t: float, kind: str, message: str, **extra) -> None:
        msg = {"t": round(t, 6), "kind": kind, "message": message, **extra}
        self._emit("/session/event", msg, keep=True)
        if self.monitor is not None:
            self._publish("event", msg)

    def _publish(self, kind: str, data) -> None:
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

    # ------------------------------------------------------------------ stop / resume
    def _stop(self, t: float, reason: str, message: str) -> None:
        if reason not in self._stops:
            self._stops[reason] = t
            if not self.smoother.stopped:
                self.smoother.stop()
                self._event(t, "stop", f"{reason}: {message}", reason=reason)
            else:
                self._event(t, "hold", f"{reason}: {message}", reason=reason)

    def _check_resume(self, t: float) -> None:
        if not self._stops:
            return
        for reason in list(self._stops):
            since = self._stops[reason]
            if reason == "watchdog":
                clear = self.watchdog.may_resume(t)
            elif reason == "keepout":
                qt, _ = self.smoother.target
                p = self.kin.camera_pose(qt)[:3, 3]
                clear = t - since >= 0.3 and self.keepout.violation(p, None) is None
            elif reason == "backend":
                clear = self._backend_ok_since is not None and t - self._backend_ok_since >= 0.2 and t - since >= 0.2
            else:  # safety gate
                clear = t - since >= 0.5 and self.smoother.at_rest
            if clear:
                del self._stops[reason]
        if not self._stops and self.smoother.stopped:
            self.smoother.resume()
            self._event(t, "resume", "arm resumed")

    # ------------------------------------------------------------------ stages
    def _director_tick(self, t: float) -> None:
        frames = []
        try:
            frames = self.source.poll(t)
        except Exception as err:
            self._fault(t, "source", err)
        for f in frames:
            f, dropped = _finite_state(f)
            if dropped:
                self._dropped_joints += dropped
            if f is None:
                continue
            self._emit("/instructor", f.to_dict())
            if not self._source_cues:
                try:
                    if self._det_camera:
                        self._cues = self.detector.update(f, camera_position=self._camera_pos)
                    else:
                        self._cues = self.detector.update(f)
                except Exception as err:
                    self._fault(t, "detector", err)
                    continue
            self.watchdog.feed("cues", t)
        if self._source_cues:
            c = self.source.cues_at(t)
            if c is not None:
                self._cues = c
                if abs(c.t - t) < 1.0 / self.cfg.director_rate + 1e-6:
                    self.watchdog.feed("cues", t)
        cues = self._cues
        if cues is None:
            from ..cues.cueset import Cues

            cues = Cues(t=t)
        elif cues.t != t:
            cues = dataclasses.replace(cues, t=t)
        if self._injected:
            flags = dict(cues.flags)
            for name, until in list(self._injected.items()):
                if t <= until:
                    flags[name] = True
                else:
                    del self._injected[name]
            cues = dataclasses.replace(cues, flags=flags)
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
        poll = getattr(self.director, "poll_reload", None)
        self._n_ticks += 1
        if poll is not None and self._n_ticks % 8 == 0:
            try:
                res = poll()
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
        snap = getattr(out, "snapshot", None)
        if snap is not None:
            sd = snap.to_dict() if hasattr(snap, "to_dict") else dict(snap)
            sd["t"] = t
            self._emit("/director/tick", sd)
            if self.monitor is not None:
                self._publish("tick", sd)
        if out.request is not None:
            self._request = out.request
        mods = getattr(out, "modifiers", None)
        framing = getattr(mods, "framing", "normal")
        angle = getattr(mods, "angle", "standard")
        movement = getattr(out, "movement", None) or getattr(out.request, "movement", None) or "track"
        key = (out.shot, out.kind, framing, angle, movement)
        if key != self._shot_key:
            self._shot_key = key
            rec = {"t": t, "shot": out.shot, "kind": out.kind, "modifiers": {"framing": framing, "angle": angle},
                   "movement": movement, "cue": getattr(out, "cue", None)}
            self._shot_rec = rec
            self._emit("/director/shot", rec, keep=True)
            if self.monitor is not None:
                self._publish("shot", rec)
        if self.monitor is not None:
            self._publish("cues", cues.to_dict())

    def _planner_tick(self, t: float) -> None:
        sm = self.smoother
        cur = sm.output()
        req = self._request
        status, solve_ms, res = "hold", 0.0, None
        if req is not None:
            if self._dout is not None and self._dout.request is None:
                req = dataclasses.replace(req, subject_velocity=np.zeros(3))  # subject lost: hold the framing
            self.keepout.set_request(req)
            from ..planner.request import PlannerInput

            try:
                res = self.planner.update(PlannerInput(t=t, q=cur.q, dq=cur.dq, request=req))
            except Exception as err:
                self._fault(t, "planner", err)
                res = None
                status = "error"
            if res is not None:
                status, solve_ms = res.status, float(res.solve_ms)
                if np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.dq)):
                    plan = getattr(res, "trajectory", None)
                    if plan is not None and len(plan) > 2 and self.cfg.planner != "baseline":
                        sm.follow(plan, res.dt)  # Ruckig tracks the planned horizon
                    else:
                        sm.set_target(res.q, res.dq)
                else:
                    status = "invalid"
            if status == "ok":
                self.watchdog.feed("planner", t)
            # the planner's own verdict when it gives one, else: failing 3 cycles running
            self._not_ok = 0 if status == "ok" else self._not_ok + 1
            infeasible = getattr(res, "infeasible", None)
            if infeasible is None:
                infeasible = self._not_ok >= 3
            try:
                from ..director.director import PlannerFeedback

                self._feedback = PlannerFeedback(status=status, infeasible=bool(infeasible))
            except Exception:
                self._feedback = None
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
        err_actual = err_truth = None
        if req is not None:
            from ..planner.framing import framing_error

            err_actual = framing_error(T, req)
            err_truth = self._truth_error(t, T, req)
        rec = {
            "t": t, "status": status, "solve_ms": round(solve_ms, 4),
            "framing_error": None if res is None or not math.isfinite(res.framing_error) else round(float(res.framing_error), 6),
            "framing_error_actual": None if err_actual is None else round(float(err_actual), 6),
            "framing_error_truth": None if err_truth is None else round(float(err_truth), 6),
            "q": None if res is None else np.round(res.q, 6).tolist(),
            "dq": None if res is None else np.round(res.dq, 6).tolist(),
            "camera_position": np.round(T[:3, 3], 5).tolist(),
            "cost": None if res is None or not math.isfinite(res.cost) else float(res.cost),
            "shot": None if self._dout is None else self._dout.shot,
        }
        self._emit("/planner", rec, keep={k: rec[k] for k in ("t", "status", "solve_ms", "framing_error_actual",
                                                              "framing_error_truth", "shot")})
        self._emit("/robot/state", {"t": t, "q": np.round(q_meas, 6).tolist(), "dq": np.round(dq_meas, 6).tolist()})
        self._flush_batch()
        self._batch_t = t + DT

        stalled = self.watchdog.stalled(t)
        if stalled:
            self._stop(t, "watchdog", "no input from " + ", ".join(stalled))
        self._check_resume(t)

    def _flush_batch(self) -> None:
        if self._batch_q:
            self.limit_monitor.observe_batch(self._batch_q)
            if self.cfg.log_commands:
                self._emit("/robot/command", {"t": self._batch_t, "dt": DT,
                                              "q": np.round(np.array(self._batch_q), 6).tolist(),
                                              "dq": np.round(np.array(self._batch_dq), 6).tolist()})
            self._batch_q, self._batch_dq = [], []

    def _control_step(self, i: int, t: float) -> None:
        if self._backend_failed:
            if i % 10 == 0:
                self._resync(t)
            return
        out = self.smoother.update()
        q, dq = out.q, out.dq
        if not self.gate.passes(q, dq):
            reason = self.gate.check(q, dq) or "command outside the limits"
            self._stop(t, "safety", reason)
            return  # never reaches the robot
        if i % 10 == 0:
            p = self.kin.camera_pose(q)[:3, 3]
            if self._cam_prev is not None:
                viol = self.keepout.violation(p, (p - self._cam_prev) / (10 * DT))
                if viol:
                    self._stop(t, "keepout", viol)
            self._cam_prev = p
        self._batch_q.append(q)
        self._batch_dq.append(dq)
        self._last_sent = q
        try:
            self.backend.command(q, dq)
        except Exception as err:
            self._backend_failed = True
            self._backend_ok_since = None
            self._fault(t, "backend", err)
            self._stop(t, "backend", f"{type(err).__name__}: {err}")
            recover = getattr(self.backend, "recover", None)
            if callable(recover):
                try:
                    recover()
                except Exception as err2:
                    self._fault(t, "backend.recover", err2)

    def _resync(self, t: float) -> None:
        """After a backend failure: once it answers, restart the stream from where the arm really is.

        The arm (or its own reflex) stopped while we could not command it, so the smoother is
        rebuilt at rest at the measured position; the limit monitor's history restarts there.
        """
        from ..robot.smoother import JointSmoother

        try:
            st = self.backend.state()
            q = np.asarray(st.q, float)
            zero = np.zeros_like(q)
            if not self.gate.passes(q, zero):
                return
            self.backend.command(q, zero)
        except Exception as err:
            self._fault(t, "backend", err)
            return
        target_q, target_dq = self.smoother.target
        sm = JointSmoother(self.kin.limits, q, dt=DT)
        sm.set_target(target_q, target_dq)
        sm.stop()
        self.smoother = sm
        self._flush_batch()
        self.limit_monitor.reset()
        self._batch_q.append(q)
        self._batch_dq.append(zero)
        self.limit_monitor.observe_batch([q])
        self._batch_q, self._batch_dq = [], []
        self._last_sent = q
        self._cam_prev = None
        self._backend_failed = False
        self._backend_ok_since = t
        self._event(t, "recover", "backend answers again: stream restarted at the measured position")

    def _frame(self, t: float, index: int) -> None:
        # a monitor elsewhere (the director node's, on the bus) draws its own preview
        monitor_frames = self.monitor is not None and getattr(self.monitor, "wants_frames", True)
        if not (self.recorder or self.render_worker or monitor_frames):
            return  # the avatar only matters for pictures
        want_jpeg = monitor_frames and index % 2 == 0
        if self.recorder is None and self.render_worker is None and not want_jpeg and self.camera is None:
            return
        if self.camera is not None:
            self._camera_frame(t, index, want_jpeg)
            return
        truth = None
        try:
            truth = self.source.truth(t)
        except Exception as err:
            self._fault(t, "source", err)
        truth_d = None if truth is None else truth.to_dict()
        if truth_d is not None:
            self._emit("/instructor/truth", truth_d)
        req = self._request
        target_zoom = float(getattr(req, "zoom", 1.0) or 1.0)
        self._zoom = ease_zoom(self._zoom, target_zoom, 1.0 / self.cfg.fps, self.cfg.zoom_tau)
        fov = _fov_deg(self._zoom)
        info = self._overlay_info()
        if self.recorder is not None or self.render_worker is not None:
            self._emit("/camera/frame", {"t": t, "index": index, "zoom": round(self._zoom, 4)})
        if self.render_worker is not None:
            try:
                self.render_worker.submit(index, t, self._last_sent, truth_d, fov, info, want_jpeg=want_jpeg)
                for _, jpg in self.render_worker.poll_jpegs():
                    self._publish("frame", jpg)
                return
            except Exception as err:  # the worker died: render here from now on
                self._fault(t, "render worker", err)
                self.render_worker = None
                if self.cfg.video and self.recorder is None:
                    self._open_recorders(suffix="_rest")
        if truth is not None:
            try:
                self.backend.set_instructor(truth)
            except Exception as err:
                self._fault(t, "backend.set_instructor", err)
        try:
            w, h = self.cfg.size
            img = self.backend.render(fov_deg=fov, width=w, height=h)
        except Exception as err:
            self._fault(t, "backend.render", err)
            img = None
        if img is None:
            img = np.zeros((self.cfg.size[1], self.cfg.size[0], 3), np.uint8)
        self._write_picture(img, t, info, want_jpeg)

    def _camera_frame(self, t: float, index: int, want_jpeg: bool) -> None:
        """A video frame from the real camera: the shot's zoom drives the eased digital crop."""
        cam = self.camera
        target = float(getattr(self._request, "zoom", 1.0) or 1.0)
        fr, source_t = None, None
        try:
            cam.set_zoom(target)
            fr = cam.read()
            if fr is not None:
                pos = float(cam.cap.get(cam._cv2.CAP_PROP_POS_MSEC))
                source_t = round(pos / 1000.0, 6) if math.isfinite(pos) and pos >= 0 else None
        except Exception as err:
            self._fault(t, "camera", err)
            fr = None
        if fr is None:  # the source ended or a grab failed: hold the last picture, the video goes on
            self._camera_held += 1
            if self._camera_held == 1 or self._camera_held % 100 == 0:
                self._event(t, "camera", f"camera gave no frame ({self._camera_held} so far): holding the last one",
                            count=self._camera_held)
            img = self._camera_last
            if img is None:
                img = np.zeros((self.cfg.size[1], self.cfg.size[0], 3), np.uint8)
            zoom = cam.zoom.value(t)
        else:
            img, zoom = fr.image, fr.zoom
            self._camera_last = img
        self._zoom = zoom
        self._emit("/camera/frame", {"t": t, "index": index, "zoom": round(zoom, 4), "source_t": source_t,
                                     "source_index": None if fr is None else fr.index})
        self._write_picture(img, t, self._overlay_info(), want_jpeg)

    def _write_picture(self, img, t: float, info: dict, want_jpeg: bool) -> None:
        if self.recorder is not None:
            self.recorder.write(img, t)
            if self.overlay_recorder is not None:
                from .video import draw_overlay

                self.overlay_recorder.write(draw_overlay(img, info), t)
        if want_jpeg:  # the bare picture: the monitor page draws its own live widgets over it
            try:
                import cv2

                ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(np.ascontiguousarray(img, np.uint8), cv2.COLOR_RGB2BGR),
                                       [cv2.IMWRITE_JPEG_QUALITY, 70])
                if ok:
                    self._publish("frame", jpg.tobytes())
            except Exception:
                pass

    def _open_recorders(self, suffix: str = "") -> None:
        from .video import VideoRecorder

        cfg = self.cfg
        self.outputs["video"] = self.out / f"video{suffix}.mp4"
        self.recorder = VideoRecorder(self.outputs["video"], fps=cfg.fps, size=tuple(cfg.size))
        if cfg.overlay:
            self.outputs["video_overlay"] = self.out / f"video_overlay{suffix}.mp4"
            self.overlay_recorder = VideoRecorder(self.outputs["video_overlay"], fps=cfg.fps, size=tuple(cfg.size))

    def _overlay_info(self) -> dict:
        rec = self._shot_rec or {}
        c = self._cues
        return {"shot": rec.get("shot"), "kind": rec.get("kind"),
                "framing": rec.get("modifiers", {}).get("framing", "normal"),
                "angle": rec.get("modifiers", {}).get("angle", "standard"),
                "movement": rec.get("movement", "track"),
                "point_left": bool(c is not None and c.flag("point_left")),
                "point_right": bool(c is not None and c.flag("point_right"))}

    def _publish_tree(self) -> None:
        if self.monitor is None:
            return
        try:
            self._publish("tree", self.director.tree_structure())
        except Exception:
            pass

    def _truth_error(self, t: float, camera_T, req) -> float | None:
        """Framing error against where the subject really is (simulated takes), else None."""
        truth_of = getattr(self.source, "truth", None)
        if truth_of is None:
            return None
        try:
            from ..planner.framing import framing_error
            from .truth import true_subject

            p = true_subject(req, self._cues, truth_of(t))
            return None if p is None else framing_error(camera_T, req, subject=p)
        except Exception as err:  # scoring never stops the take
            self._fault(t, "truth", err)
            return None

    def _sensor_model(self) -> dict | None:
        """The simulated sensors' settings (a scenario source), for the log and metrics."""
        model = getattr(getattr(self.source, "instructor", None), "sensor", None)
        if model is None or not dataclasses.is_dataclass(model):
            return None
        return dataclasses.asdict(model)

    # ------------------------------------------------------------------ monitor controls
    def _controls(self, t: float) -> None:
        try:
            controls = self.monitor.controls()
        except Exception:
            return
        for c in controls:
            kind = getattr(c, "kind", None) or (c.get("kind") if isinstance(c, dict) else str(c))
            arg = lambda k, d=None: getattr(c, k, None) if not isinstance(c, dict) else c.get(k, d)  # noqa: E731
            if kind == "pause":
                self._paused = True
            elif kind in ("resume", "play"):
                self._paused = False
            elif kind == "step":
                self._paused = True
                self._step_ticks += int(arg("n") or 1)
            elif kind in ("inject", "inject_cue", "cue"):
                name = arg("cue") or arg("name")
                if name:
                    self._injected[str(name)] = t + float(arg("duration") or 1.0)
                    self._event(t, "inject", f"cue {name} injected")
            elif kind == "reload":
                try:
                    errors = self.director.reload()
                except Exception as err:
                    errors = [str(err)]
                if errors:
                    self._event(t, "reload_error", "; ".join(map(str, errors)))
                else:
                    self._event(t, "reload", "tree reloaded (monitor)")
                    self._publish_tree()

    # ------------------------------------------------------------------ run
    def run(self) -> SessionResult:
        from ..robot.limits_check import SafetyGate
        from ..robot.smoother import JointSmoother

        cfg = self.cfg
        self.out.mkdir(parents=True, exist_ok=True)
        outputs: dict[str, Path] = {"log": self.out / "session.mcap", "metrics": self.out / "metrics.json"}
        self.log = SessionLog(outputs["log"])
        self._err_counts: dict[str, int] = {}
        duration = self.source.duration
        if cfg.duration is not None:
            duration = cfg.duration if duration is None else min(cfg.duration, duration)
        if duration is None:
            duration = float("inf")
        started = time.time()
        self._emit("/session/meta", {"t": 0.0, "tree": str(cfg.tree), "scenario": cfg.scenario_name,
                                     "source": getattr(self.source, "name", "?"), "backend": cfg.backend,
                                     "planner": cfg.planner, "seed": cfg.seed, "started": started,
                                     "duration": None if math.isinf(duration) else duration,
                                     "fps": cfg.fps if cfg.video else None, "size": list(cfg.size),
                                     "detectors": cfg.detectors, "sensor": self._sensor_model()})

        self.outputs = outputs
        self.recorder = self.overlay_recorder = self.render_worker = None
        self.camera = None
        self._camera_last = None
        if cfg.camera is not None and (cfg.video or self.monitor is not None):
            from ..robot.camera_capture import CameraCapture

            # stamped on the session clock; raises OSError (one-line CLI error) if it cannot open
            try:
                self.camera = CameraCapture(cfg.camera, size=tuple(cfg.size), zoom_time=cfg.camera_zoom_time,
                                            clock=lambda: self.t_now)
            except Exception:
                self.log.close()
                raise
            self._camera_held = 0
            self._event(0.0, "camera", f"video from camera {cfg.camera!r} (not the {cfg.backend} render)",
                        source=str(cfg.camera))
        if cfg.video:
            use_worker = cfg.render_process
            if use_worker is None:
                use_worker = getattr(self.backend, "name", "") == "pybullet"
            if self.camera is not None:
                use_worker = False  # the pictures come from the camera
            if use_worker:
                try:
                    from .render import RenderWorker

                    self.render_worker = RenderWorker(self.out, fps=cfg.fps, size=tuple(cfg.size), overlay=cfg.overlay)
                    outputs["video"] = self.out / "video.mp4"
                    if cfg.overlay:
                        outputs["video_overlay"] = self.out / "video_overlay.mp4"
                except Exception as err:
                    self._fault(0.0, "render worker", err)
                    self.render_worker = None
            if self.render_worker is None:
                self._open_recorders()

        limits = self.kin.limits
        self.backend.start(self.q0)
        self.planner.reset(self.q0)
        self.smoother = JointSmoother(limits, self.q0, dt=DT)
        self.limit_monitor = BatchLimitMonitor(limits, dt=DT)
        self.gate = SafetyGate(limits)
        self.watchdog = Watchdog(cfg.watchdog)
        self.keepout = KeepOut(cfg.keepout_head, cfg.keepout_hands)
        self._source_cues = bool(getattr(self.source, "provides_cues", False))
        import inspect

        try:
            self._det_camera = "camera_position" in inspect.signature(self.detector.update).parameters
        except (TypeError, ValueError, AttributeError):
            self._det_camera = False
        self._camera_pos = self.kin.camera_pose(self.q0)[:3, 3]
        self._cues = None
        self._dout = None
        self._request = None
        self._feedback = None
        self._shot_key = None
        self._shot_rec = None
        self._expected = object()
        self._injected: dict[str, float] = {}
        self._batch_q, self._batch_dq, self._batch_t = [], [], DT
        self._cam_prev = None
        self._last_sent = self.q0.copy()
        self._backend_ok_since = 0.0
        self._backend_failed = False
        self._not_ok = 0
        self.t_now = 0.0
        self._dropped_joints = 0
        self._zoom = 1.0
        self._paused = False
        self._step_ticks = 0
        self._n_ticks = -1
        if self.monitor is not None:
            self._publish_tree()

        n_steps = None if math.isinf(duration) else int(round(duration / DT))
        plan_every = int(round(getattr(getattr(self.planner, "config", None), "dt", 0.1) / DT)) or 100
        rate = cfg.director_rate
        next_dir, n_dir = 0, 0
        next_frame, n_frame = 0, 0
        frame_rate = cfg.fps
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
                if i == next_dir:
                    if self.monitor is not None:
                        self._controls(t)
                        while self._paused and self._step_ticks == 0 and not self._interrupted:
                            time.sleep(0.05)
                            self._controls(t)
                            wall0 += 0.05  # paused time is not session time
                        if self._step_ticks:
                            self._step_ticks -= 1
                    self._director_tick(t)
                    n_dir += 1
                    next_dir = int(round(n_dir * 1000.0 / rate))
                if i % plan_every == 0:
                    self._planner_tick(t)
                    if cfg.realtime or getattr(self.source, "live", False):
                        lag = t - (time.perf_counter() - wall0)
                        if lag > 0:
                            time.sleep(lag)
                    wall = time.perf_counter() - wall0
                    bar.update(t, note=f"{t / wall:.1f}x real time" if wall > 0 else "")
                if i == next_frame:
                    self._frame(t, n_frame)
                    n_frame += 1
                    next_frame = int(round(n_frame * 1000.0 / frame_rate))
                self._control_step(i, t + DT)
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
            self._finish(t_end, wall, outputs, started)
        return SessionResult(self.out, self.metrics, outputs, list(self.events), completed, self.exceptions,
                             self.records)

    def stop(self) -> None:
        """Ask a running take (e.g. in another thread) to end at the next 1 ms step; outputs are written."""
        self._interrupted = True

    def _on_term(self, signum, frame) -> None:
        self._interrupted = True

    def _finish(self, t_end: float, wall: float, outputs: dict, started: float) -> None:
        cfg = self.cfg
        self._flush_batch()
        frames = None
        worker_rss = None
        if self.render_worker is not None:
            try:
                frames = self.render_worker.close()
                worker_rss = self.render_worker.peak_rss_mb
                for e in self.render_worker.errors[:5]:
                    self._event(t_end, "error", f"render worker: {e}")
            except Exception as err:
                self._fault(t_end, "render worker", err)
        elif self.recorder is not None:
            frames = self.recorder.frames
        if self.camera is not None:
            try:
                self.camera.close()
            except Exception as err:
                self._fault(t_end, "camera", err)
        for closer in (self.recorder, self.overlay_recorder):
            if closer is not None:
                try:
                    closer.close()
                except Exception as err:
                    self._fault(t_end, "video", err)
        try:
            self.backend.stop()
        except Exception as err:
            self._fault(t_end, "backend.stop", err)
        close = getattr(self.backend, "close", None)
        if close is not None:
            try:
                close()
            except Exception as err:
                self._fault(t_end, "backend.close", err)
        extra = {
            "scenario": cfg.scenario_name, "tree": str(cfg.tree), "backend": cfg.backend, "planner_kind": cfg.planner,
            "seed": cfg.seed, "detectors": cfg.detectors, "sensor": self._sensor_model(),
            "video_frames": frames, "render_worker_peak_rss_mb": worker_rss,
            "fps": cfg.fps if cfg.video else None, "exceptions_caught": self.exceptions,
            "errors_by_stage": dict(self._err_counts), "dropped_joints": self._dropped_joints,
            "gate_blocked": self.gate.blocked, "smoother_rejected": getattr(self.smoother, "rejected", 0),
            "arm_stopped_at_end": bool(self.smoother.stopped), "completed": not self._interrupted,
            "limit_peaks": dict(getattr(self.limit_monitor, "peak_ratio", {})),
            "source_stats": _jsonable(getattr(self.source, "stats", {})),
        }
        if self.camera is not None:
            extra["camera"] = {"source": str(cfg.camera), "frames_held": self._camera_held}
        self.metrics = compute_metrics(self.records, duration=t_end, wall_s=wall, limits=self.limit_monitor.counts,
                                       settle_tolerance=cfg.settle_tolerance, extra=extra)
        self._emit("/session/event", {"t": t_end, "kind": "end", "message": f"session ended after {t_end:.2f} s"})
        self.log.close()
        outputs["metrics"].write_text(json.dumps(_jsonable(self.metrics), indent=2) + "\n")
        if cfg.timeline:
            try:
                from .timeline import render_timeline

                outputs["timeline"] = self.out / "timeline.png"
                render_timeline(outputs["log"], outputs["timeline"],
                                keyframes_from=outputs.get("video"))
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


def _jsonable(v):
    from .log import plain

    return plain(v)


# ---------------------------------------------------------------------- construction
def make_backend(name: str, cfg: SessionConfig):
    """The backend ``--backend`` names."""
    from ..errors import UserError

    if name == "pybullet":
        from ..robot.pybullet_backend import PyBulletBackend

        # with the render worker (or no video) this instance never draws: no GL context needed
        draws = cfg.video and cfg.render_process is False and cfg.camera is None
        return PyBulletBackend(render_size=tuple(cfg.size), egl=draws)
    if name == "franka":
        try:
            from ..robot.franky_backend import FrankyBackend
        except ImportError as err:
            raise UserError(f"the franka backend is not available in this build ({err})") from None
        if not cfg.robot_host:
            raise UserError("--backend franka needs --robot-host HOST")
        extra = {}
        if cfg.collision_torque is not None:
            extra["torque_thresholds"] = tuple(cfg.collision_torque)
        if cfg.collision_force is not None:
            extra["force_thresholds"] = tuple(cfg.collision_force)
        return FrankyBackend(cfg.robot_host, yes=cfg.yes, allow_no_realtime=cfg.allow_no_realtime,
                             dynamics_factor=cfg.dynamics_factor, **extra)
    raise UserError(f"unknown backend '{name}' (use pybullet or franka)")


def make_planner(name: str, kin, realtime: bool = True):
    """Our planner or the baseline.  Off the wall clock (``realtime=False``) a slow solve is not a
    timeout: the take then depends only on its inputs (replays are exact, load does not matter)."""
    from ..errors import UserError

    if name in ("mpc", "ours"):
        from ..planner.mpc import CameraPlanner, PlannerConfig

        config = PlannerConfig() if realtime else PlannerConfig(time_limit=10.0)
        return CameraPlanner(kin=kin, config=config)
    if name == "baseline":
        from ..planner.baseline import BaselinePlanner

        return BaselinePlanner(kin=kin)
    raise UserError(f"unknown planner '{name}' (use mpc or baseline)")


def build_session(cfg: SessionConfig, source=None, *, backend=None, planner=None, director=None, detector=None,
                  monitor=None) -> Session:
    """A :class:`Session` with the real stages; any of them may be passed in instead."""
    from ..robot.kinematics import default_kinematics
    from .sources import ScenarioSource

    kin = default_kinematics()
    if not Path(cfg.tree).exists():
        from .cli_run import resolve_tree

        cfg.tree = str(resolve_tree(str(cfg.tree)))
    if source is None:
        source = ScenarioSource(cfg.scenario_name or "smoke", seed=cfg.seed)
    if cfg.scenario_name is None:
        cfg.scenario_name = getattr(source, "scenario", None) if isinstance(getattr(source, "scenario", None), str) \
            else getattr(source, "name", None)
    shots = None
    if director is None:
        from ..director.director import Director
        from ..shots.library import ShotLibrary

        shots = ShotLibrary.load()
        director = Director.load(cfg.tree, shots)
        watch = getattr(director, "watch", None)
        if watch is not None:
            try:
                watch()
            except Exception:
                pass
    if detector is None and not getattr(source, "provides_cues", False):
        from ..cues.detectors import CueDetector

        intent = None
        try:  # load the speech model now, not at the first utterance in the middle of the take
            from ..cues.speech import IntentClassifier

            intent = IntentClassifier.load_default()
            intent.classify("take a closer look")
        except Exception as err:
            print(f"warning: speech intent model not preloaded ({type(err).__name__}: {err})", file=sys.stderr)
            intent = None
        detector = CueDetector(cfg.detectors, intent_classifier=intent)
    if planner is None:
        live = cfg.realtime or bool(getattr(source, "live", False)) or cfg.backend == "franka"
        planner = make_planner(cfg.planner, kin, realtime=live)
    if backend is None:
        backend = make_backend(cfg.backend, cfg)
    return Session(cfg, source=source, detector=detector, director=director, planner=planner, backend=backend,
                   kin=kin, monitor=monitor, shots=shots)
