"""Franka Panda backend through franky-control (libfranka), tested against franky-sim.

::

    from stargazer.robot.franky_backend import FrankyBackend

    arm = FrankyBackend("172.16.0.2", dynamics_factor=0.1, yes=False)   # asks before moving
    arm.start(NEUTRAL_Q)          # slow, safe joint move to the start configuration
    arm.command(q, dq)            # one 1 kHz smoother sample; paced: blocks when > ``buffer`` ahead
    arm.state()                   # measured JointState
    arm.stop()                    # jerk-limited stop (franky's own), then releases control

Two ways to move the arm, chosen by ``mode``:

* ``"stream"`` (default): our Ruckig samples (from :class:`~stargazer.robot.smoother.JointSmoother`)
  are played back on the robot's 1 kHz clock by a feeder thread into franky's
  ``JointImpedanceTrackingMotion`` (one controller for the whole take; each cycle's reference
  is the sample due, position and velocity).  franky 2 has no per-cycle joint-position
  callback in Python, and re-issuing ``JointMotion`` targets at a high rate preempts franky's
  Ruckig every time so it never gets up to speed (measured: ~0.3 rad lag).
* ``"waypoints"``: :meth:`send_waypoint` hands the planner's waypoint (q, dq) straight to
  franky's own Ruckig, configured with our limits; ``command`` is then not used.

``stargazer.robot.bench_franky`` measures which tracks better against franky-sim.

Safety: every sample passes a :class:`~stargazer.robot.limits_check.SafetyGate` with the arm's
limits before it is queued; franky reflexes and libfranka errors become :class:`BackendError`
with franky's message and a hint; :meth:`recover` runs franky's error recovery.  Without a
real-time kernel, libfranka refuses to run unless ``allow_no_realtime=True``
(``RealtimeConfig.Ignore``), which tests use against franky-sim.
"""

from __future__ import annotations

import collections
import gc
import re
import subprocess
import sys
import threading
import time
from typing import Callable

import numpy as np

from .backend import DEFAULT_FORCE_THRESHOLDS, DEFAULT_TORQUE_THRESHOLDS, BackendError, JointState
from .kinematics import Limits, default_kinematics
from .limits_check import SafetyGate
from .smoother import CAMERA_SCALE, SafetyScale


def _ask(prompt: str) -> bool:
    try:
        return input(prompt + " [y/N] ").strip().lower() in ("y", "yes")
    except EOFError:
        return False


def _describe(err: BaseException) -> str:
    msg = str(err) or type(err).__name__
    hint = ""
    if "reflex" in msg.lower() or "collision" in msg.lower():
        hint = " (the arm stopped itself: check for contact, then FrankyBackend.recover())"
    elif "realtime" in msg.lower() or "real-time" in msg.lower():
        hint = " (no real-time kernel: pass allow_no_realtime=True only for simulation or testing)"
    elif "network" in type(err).__name__.lower() or "tcp" in msg.lower() or "udp" in msg.lower():
        hint = " (is the robot reachable, FCI enabled and the brakes open?)"
    return f"{type(err).__name__}: {msg}{hint}"


def _connect(franky, host: str, rt, timeout: float):
    """``franky.Robot(host)``, or a :class:`BackendError` when it fails or gives no answer within
    ``timeout`` s: libfranka waits forever for a robot that another client still holds (a second
    client blocked a test run on franky-sim until CI's limit)."""
    box: dict = {}

    def attempt():
        try:
            box["robot"] = franky.Robot(host, realtime_config=rt)
        except Exception as err:  # franky raises its own exception types
            box["error"] = err

    th = threading.Thread(target=attempt, name="sg-franky-connect", daemon=True)
    th.start()
    th.join(timeout)
    if th.is_alive():
        raise BackendError(f"cannot connect to the Franka at {host}: no answer in {timeout:g} s "
                           "(is another client still connected to it?)")
    if "error" in box:
        raise BackendError(f"cannot connect to the Franka at {host}: {_describe(box['error'])}") from box["error"]
    return box["robot"]


class FrankyBackend:
    """A Franka arm as a :class:`~stargazer.robot.backend.Backend`."""

    name = "franka"

    def __init__(
        self,
        host: str,
        *,
        mode: str = "stream",
        dynamics_factor: float = 0.1,
        scale: SafetyScale = CAMERA_SCALE,
        torque_thresholds=DEFAULT_TORQUE_THRESHOLDS,
        force_thresholds=DEFAULT_FORCE_THRESHOLDS,
        allow_no_realtime: bool = False,
        yes: bool = False,
        confirm: Callable[[str], bool] | None = None,
        start_tolerance: float = 0.03,
        buffer: float = 0.05,
        feed_period: float = 0.002,
        stiffness=(600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0),
        kin=None,
        dt: float = 0.001,
        connect_timeout: float = 30.0,
    ):
        import franky  # only when a Franka is used

        if mode not in ("stream", "waypoints"):
            raise ValueError(f"mode must be 'stream' or 'waypoints', got {mode!r}")
        if not (0.0 < dynamics_factor <= 1.0):
            raise ValueError(f"dynamics_factor must be in (0, 1], got {dynamics_factor}")
        self._f = franky
        self.host = host
        self.mode = mode
        self.kin = kin or default_kinematics()
        self.arm_limits: Limits = self.kin.limits
        self.limits: Limits = scale.apply(self.arm_limits)  # what franky's Ruckig gets
        self.dynamics_factor = float(dynamics_factor)
        self.torque_thresholds = np.broadcast_to(np.asarray(torque_thresholds, float), (7,)).copy()
        self.force_thresholds = np.broadcast_to(np.asarray(force_thresholds, float), (6,)).copy()
        self.yes = yes
        self.confirm = confirm or _ask
        self.start_tolerance = start_tolerance
        self.buffer = buffer
        self.feed_period = feed_period
        self.dt = dt
        self.stiffness = np.broadcast_to(np.asarray(stiffness, float), (7,)).copy()
        self._tracking = None  # the JointImpedanceTrackingMotion while streaming
        self._gate = SafetyGate(self.arm_limits)
        self._queue: collections.deque = collections.deque()
        self._lock = threading.Lock()
        self._feeder: threading.Thread | None = None
        self._running = threading.Event()
        self._error: str | None = None
        self._next_index = 0  # index of the next sample command() receives
        self._last_sample: tuple[np.ndarray, np.ndarray] | None = None
        #: feeder statistics: cycles, underruns (queue empty while a sample was due), late samples skipped
        self.stats = {"cycles": 0, "underruns": 0, "sent": 0}
        #: set to a list to record (robot time, index of the sample sent) per feeder cycle
        self.trace: list | None = None
        rt = franky.RealtimeConfig.Ignore if allow_no_realtime else franky.RealtimeConfig.Enforce
        self.robot = _connect(franky, host, rt, connect_timeout)
        try:
            if self.robot.has_errors:
                self.robot.recover_from_errors()
            self.robot.set_collision_behavior(self.torque_thresholds.tolist(), self.force_thresholds.tolist())
            self._apply_limits()
        except Exception as err:
            raise BackendError(f"cannot configure the Franka at {host}: {_describe(err)}") from err

    # -- configuration -------------------------------------------------------------------
    def _apply_limits(self) -> None:
        r = self.robot
        r.joint_velocity_limit.set(np.minimum(self.limits.velocity, r.joint_velocity_limit.max).tolist())
        r.joint_acceleration_limit.set(np.minimum(self.limits.acceleration, r.joint_acceleration_limit.max).tolist())
        r.joint_jerk_limit.set(np.minimum(self.limits.jerk, r.joint_jerk_limit.max).tolist())
        r.relative_dynamics_factor = 1.0  # our limits already carry the camera scaling

    # -- Backend -------------------------------------------------------------------------
    def start(self, q0) -> None:
        """Slow, safe move to ``q0`` (asks first unless ``yes``), then get ready to stream."""
        q0 = np.asarray(q0, float)
        reason = self._gate.check(q0, np.zeros(7))
        if reason:
            raise BackendError(f"start configuration rejected: {reason}")
        self._halt_feeder()
        self._check_errors()
        q = self.state().q
        dist = float(np.abs(q0 - q).max())
        if dist > 1e-3 and not self.yes:
            msg = (f"Move the Franka at {self.host} to the start configuration "
                   f"(largest joint change {np.degrees(dist):.0f} deg, {self.dynamics_factor:.0%} of full speed)?")
            if not self.confirm(msg):
                raise BackendError("start move not confirmed; the arm did not move")
        f = self._f
        try:
            self.robot.move(f.JointMotion(q0.tolist(), relative_dynamics_factor=self.dynamics_factor))
        except Exception as err:
            self._error = _describe(err)
            raise BackendError(f"start move failed: {self._error}") from err
        deadline = time.monotonic() + 1.0
        while True:  # let the joint controllers settle
            reached = self.state().q
            err = float(np.abs(reached - q0).max())
            if err <= self.start_tolerance / 3 or time.monotonic() > deadline:
                break
            time.sleep(0.02)
        if err > self.start_tolerance:
            raise BackendError(f"start move ended {err:.3f} rad from the start configuration")
        with self._lock:
            self._queue.clear()
            self._last_sample = (q0.copy(), np.zeros(7))
        self._next_index = 0
        self._error = None
        if self.mode == "stream":
            f = self._f
            try:
                self._tracking = f.JointImpedanceTrackingMotion(
                    stiffness=self.stiffness, compensate_coriolis=True,
                    lower_joint_limits=self.arm_limits.lower, upper_joint_limits=self.arm_limits.upper)
                self._tracking.set_reference(f.JointReference(q=reached))
                self.robot.move(self._tracking, asynchronous=True)
            except Exception as err:
                self._error = _describe(err)
                raise BackendError(f"cannot start streaming: {self._error}") from err
            self._running.set()
            self._feeder = threading.Thread(target=self._feed, name="franky-feeder", daemon=True)
            self._feeder.start()

    def command(self, q, dq) -> None:
        """Queue one 1 kHz sample.  Blocks while the queue holds more than ``buffer`` seconds."""
        self._check_errors()
        if self.mode != "stream":
            raise BackendError("command() streams samples; in 'waypoints' mode use send_waypoint()")
        if not self._running.is_set():
            raise BackendError("the arm is not streaming: call start() first")
        q = np.asarray(q, float)
        dq = np.asarray(dq, float)
        reason = self._gate.check(q, dq)
        if reason:
            raise BackendError(f"command rejected: {reason}")
        while True:
            with self._lock:
                ahead = len(self._queue) * self.dt
                if ahead < self.buffer:
                    self._queue.append((q.copy(), dq.copy()))
                    self._next_index += 1
                    return
            time.sleep(min(0.002, self.buffer / 4))
            self._check_errors()

    def send_waypoint(self, q, dq=None) -> None:
        """Hand the planner's next waypoint to franky's own Ruckig (our limits); returns at once."""
        self._check_errors()
        q = np.asarray(q, float)
        dq = np.zeros(7) if dq is None else np.asarray(dq, float)
        q = np.clip(q, self.limits.lower, self.limits.upper)
        dq = np.clip(dq, -self.limits.velocity, self.limits.velocity)
        reason = self._gate.check(q, dq)
        if reason:
            raise BackendError(f"waypoint rejected: {reason}")
        self._move_async(q, dq)

    def state(self) -> JointState:
        self._require_open()
        try:
            st = self.robot.state  # one read: time, positions and velocities of the same cycle
            return JointState(float(st.time.to_sec()), np.array(st.q, float), np.array(st.dq, float))
        except Exception as err:
            raise BackendError(f"cannot read the joint state: {_describe(err)}") from err

    def render(self, fov_deg: float = 60.0, width: int = 640, height: int = 360):
        """A real arm has no renderer: the video comes from :mod:`stargazer.robot.camera_capture`."""
        return None

    def set_instructor(self, state) -> None:
        """Nothing to pose on a real robot."""

    def stop(self) -> None:
        """Clean stop, never raises: brake along a jerk-limited path, then release control.

        Streaming: queued samples are dropped and our smoother brakes from the last sample
        sent (Ruckig, our limits), then franky's ``TorqueStopMotion`` ends the controller.
        Waypoints: franky's ``JointStopMotion``.
        """
        if self.robot is None:  # closed
            return
        if self._running.is_set() and self._last_sample is not None:
            from .smoother import NO_SCALE, JointSmoother

            with self._lock:
                self._queue.clear()
                q, dq = self._last_sample
            sm = JointSmoother(self.limits, q, dt=self.dt, scale=NO_SCALE)
            sm.reset(q, dq)
            sm.stop()
            tail = []
            while not sm.at_rest and len(tail) < 5000:
                o = sm.update()
                tail.append((o.q, o.dq))
            with self._lock:
                self._queue.extend(tail)
            deadline = time.monotonic() + 5.0 + len(tail) * self.dt * 3
            while self._queue and self._running.is_set() and time.monotonic() < deadline:
                time.sleep(0.005)
        self._halt_feeder()
        f = self._f
        try:
            if self.robot.is_in_control:
                stop = f.TorqueStopMotion() if self._tracking is not None else f.JointStopMotion()
                self.robot.move(stop, asynchronous=True)
            self.robot.join_motion(5.0)
        except Exception as err:  # preemption of the running motion is expected here
            if "preempted" not in str(err):
                self._error = _describe(err)
        self._tracking = None

    def recover(self) -> bool:
        """franky's automatic error recovery (after a reflex); True when the arm is ready again."""
        self._require_open()
        self._halt_feeder()
        try:
            ok = bool(self.robot.recover_from_errors())
        except Exception as err:
            raise BackendError(f"error recovery failed: {_describe(err)}") from err
        if ok:
            self._error = None
        return ok

    def close(self) -> None:
        """Stop, then let go of the connection (libfranka serves one client: another may connect)."""
        if self.robot is None:
            return
        self.stop()
        self.robot = None
        gc.collect()  # libfranka disconnects when franky's Robot is freed

    def __enter__(self) -> "FrankyBackend":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def error(self) -> str | None:
        """The last franky error (reflex, network, planner), or None."""
        return self._error

    # -- internals -----------------------------------------------------------------------
    def _require_open(self) -> None:
        if self.robot is None:
            raise BackendError("the Franka connection is closed")

    def _check_errors(self) -> None:
        self._require_open()
        if self._error is not None:
            raise BackendError(f"the Franka reported an error: {self._error}")
        try:
            bad = self.robot.has_errors
        except Exception as err:
            raise BackendError(f"lost the Franka: {_describe(err)}") from err
        if bad:
            self._error = "the robot is in an error state (reflex or limit violation)"
            raise BackendError(f"the Franka reported an error: {self._error}; call recover()")

    def _move_async(self, q: np.ndarray, dq: np.ndarray) -> None:
        f = self._f
        try:
            self.robot.move(f.JointMotion(f.JointState(q.tolist(), dq.tolist()), return_when_finished=False),
                            asynchronous=True)
        except Exception as err:
            self._error = _describe(err)
            raise BackendError(f"the Franka refused the motion: {self._error}") from err

    def _halt_feeder(self) -> None:
        self._running.clear()
        if self._feeder is not None:
            self._feeder.join(timeout=1.0)
            self._feeder = None

    def _robot_time(self) -> float:
        return float(self.robot.state.time.to_sec())

    def _feed(self) -> None:
        """Play the queue back at 1 kHz of the *robot's* clock; every cycle send the sample due now.

        The robot's clock (``RobotState.time``) is what franky's controller runs on; a simulator
        slower than real time stretches it, and so does an empty queue (the stream waits).
        """
        played = 0
        start: float | None = None
        while self._running.is_set():
            cycle = time.perf_counter()
            try:
                rt = self._robot_time()
            except Exception as err:
                self._error = _describe(err)
                break
            sample = None
            with self._lock:
                if start is None and self._queue:
                    start = rt - self.dt  # the first sample is due now
                if start is not None:
                    due = int(round((rt - start) / self.dt))
                    while played < due and self._queue:
                        sample = self._queue.popleft()
                        played += 1
                    if played < due:
                        self.stats["underruns"] += 1
                        start = rt - played * self.dt  # wait for the producer
            if sample is not None:
                self._last_sample = sample
                if self.trace is not None:
                    self.trace.append((rt, played - 1))
                try:
                    self._tracking.set_reference(self._f.JointReference(q=sample[0], dq=sample[1]))
                    self.stats["sent"] += 1
                except Exception as err:
                    self._error = _describe(err)
                    self._running.clear()
                    break
            self.stats["cycles"] += 1
            time.sleep(max(0.0, self.feed_period - (time.perf_counter() - cycle)))


class FrankySim:
    """Run ``franky-sim -s mujoco`` on a free loopback address (for tests and benchmarks)::

        with FrankySim() as sim:
            arm = FrankyBackend(sim.host, allow_no_realtime=True, yes=True)

    With ``hostname=None`` franky-sim binds the first free 127.x.y.z itself, so parallel
    test workers never collide; the address is read from its output.
    """

    def __init__(self, hostname: str | None = None, simulator: str = "mujoco", timeout: float = 60.0):
        self.hostname = hostname
        self.simulator = simulator
        self.timeout = timeout
        self.proc: subprocess.Popen | None = None
        self.host: str | None = None
        self.output: list[str] = []

    def start(self) -> "FrankySim":
        import shutil

        exe = shutil.which("franky-sim") or str(__import__("pathlib").Path(sys.executable).with_name("franky-sim"))
        cmd = [exe, "-s", self.simulator]
        if self.hostname:
            cmd += ["--hostname", self.hostname]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        deadline = time.monotonic() + self.timeout
        assert self.proc.stdout is not None
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                if self.proc.poll() is not None:
                    break
                continue
            self.output.append(line.rstrip())
            m = re.search(r"using '([^']+)' as the robot IP", line)
            if m:
                self.host = m.group(1)
                threading.Thread(target=self._drain, daemon=True).start()
                return self
        self.stop()
        raise RuntimeError("franky-sim did not start:\n" + "\n".join(self.output[-20:]))

    def _drain(self) -> None:
        for line in self.proc.stdout:  # keep the pipe from filling up
            if len(self.output) < 1000:
                self.output.append(line.rstrip())

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self.proc = None

    def __enter__(self) -> "FrankySim":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
