"""A kinematic instructor at the workbench, driven by a :class:`~stargazer.sim.scenario.Scenario`.

The instructor stands behind the far table edge facing the robot (-x).  Each timeline action
becomes keyframes for the body (position, torso yaw) and for each hand (wrist position, finger
direction, palm normal and a :class:`~stargazer.sim.hand.HandPose`); between keyframes the
hands move along minimum-jerk paths, so speeds and accelerations are human-like.  Elbows come
from two-link inverse kinematics; the Kinect-style ``hand_tip`` is the fingertip farthest from
the wrist.  Hand landmarks are the 21 hand points projected by the virtual gesture
:class:`~stargazer.sim.hand.Webcam`::

    sim = SimulatedInstructor(Scenario.load("smoke"), sensor=SensorModel(), seed=0)
    sim.truth(3.0)          # noise-free InstructorState (for the avatar)
    frames = sim.sense(3.0) # sensor frames that arrived by t = 3.0 s (30 Hz, jitter, dropouts)
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from ..cues.state import InstructorState, Utterance
from .hand import POSES, HandPose, Webcam, aim_hand, hand_points
from .scenario import Scenario
from .sensor import SensorModel

SIDES = ("left", "right")
UPPER_ARM, FOREARM = 0.30, 0.27
#: a held point's fingertip stops this far short of its target, along the finger (the paper's
#: pointing focus distance: a ``point`` at a target puts the paper's focus on it)
FOCUS = 0.12
#: body-frame joint offsets (forward, left, up) from the spine base
_BODY = {
    "spine_base": (0.0, 0.0, 0.0), "spine_mid": (-0.02, 0.0, 0.30), "neck": (-0.04, 0.0, 0.56),
    "head": (-0.06, 0.0, 0.73), "shoulder_left": (-0.04, 0.19, 0.51), "shoulder_right": (-0.04, -0.19, 0.51),
}


def _unit(v):
    v = np.asarray(v, float)
    n = float(np.sqrt(v @ v))
    return v / n if n > 1e-12 else v


def _minjerk(s: float) -> float:
    s = min(1.0, max(0.0, s))
    return s * s * s * (10 - 15 * s + 6 * s * s)


@dataclass
class HandKey:
    t: float
    wrist: np.ndarray
    forward: np.ndarray
    palm: np.ndarray
    pose: HandPose
    #: reach this key at constant speed from the previous one (sweeps), not minimum-jerk
    linear: bool = False


class _Track:
    """Keyframes of one quantity, interpolated with minimum-jerk blends."""

    def __init__(self) -> None:
        self.keys: list = []
        self.times: list[float] = []

    def add(self, key) -> None:
        if self.times and key.t < self.times[-1]:
            key.t = self.times[-1]
        self.keys.append(key)
        self.times.append(key.t)

    def last(self):
        return self.keys[-1]

    def at(self, t: float):
        i = bisect.bisect_right(self.times, t)
        if i == 0:
            return self.keys[0], self.keys[0], 0.0
        if i >= len(self.keys):
            return self.keys[-1], self.keys[-1], 0.0
        a, b = self.keys[i - 1], self.keys[i]
        span = b.t - a.t
        if span <= 1e-9:
            return a, b, 1.0
        u = (t - a.t) / span
        return a, b, u if getattr(b, "linear", False) else _minjerk(u)


@dataclass
class BodyKey:
    t: float
    pos: np.ndarray  # ground-plane spine base (x, y)
    yaw: float       # radians, 0 = facing -x, positive = turning towards +y... (counter-clockwise seen from above)


class SimulatedInstructor:
    """Noise-free instructor motion (:meth:`truth`) and what the sensors report (:meth:`sense`)."""

    def __init__(self, scenario: Scenario, sensor: SensorModel | None = None, seed: int = 0,
                 webcam: Webcam | None = None):
        self.scenario = scenario
        self.sensor = sensor if sensor is not None else SensorModel()
        self.seed = seed
        self.webcam = webcam or Webcam.default()
        self._rng = np.random.default_rng([scenario.seed, seed])
        self.body = _Track()
        self.hands = {s: _Track() for s in SIDES}
        self.tremor: dict[str, list[tuple[float, float, float, float]]] = {s: [] for s in SIDES}
        self._look: list[tuple[float, float]] = []
        #: (t0, t1, side, target(t)): what a hand points at, for the truth (``InstructorState.targets``)
        self._targets: list[tuple[float, float, str, object]] = []
        #: (t0, t1, joints): joints the skeleton sensor does not see (``point`` with ``occlude``)
        self.occlusions: list[tuple[float, float, tuple[str, ...]]] = []
        #: where the robot camera is now, for ``look_at_camera`` (a session sets it every tick);
        #: None: the scenario's ``camera``
        self.camera_position: np.ndarray | None = None
        self._build()
        self._stream = self.sensor.stream(self, seed)

    # ------------------------------------------------------------------ body
    def body_at(self, t: float) -> tuple[np.ndarray, float]:
        a, b, s = self.body.at(t)
        return a.pos + s * (b.pos - a.pos), a.yaw + s * (b.yaw - a.yaw)

    def body_axes(self, t: float):
        """(origin(3), forward(3), left(3)) of the body frame at ``t``."""
        pos, yaw = self.body_at(t)
        fwd = np.array([-np.cos(yaw), -np.sin(yaw), 0.0])
        left = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
        z = float(self.scenario_home_z)
        return np.array([pos[0], pos[1], z]), fwd, left

    scenario_home_z = -0.05

    def body_point(self, t: float, fwd_left_up) -> np.ndarray:
        o, f, l = self.body_axes(t)
        a, b, c = fwd_left_up
        return o + a * f + b * l + np.array([0.0, 0.0, c])

    def _rest(self, side: str, t: float) -> HandKey:
        sgn = 1.0 if side == "left" else -1.0
        o, f, l = self.body_axes(t)
        wrist = self.body_point(t, (0.30, sgn * 0.17, 0.15))
        fwd = _unit(f * 0.9 - l * sgn * 0.35 + np.array([0, 0, -0.25]))
        return HandKey(t, wrist, fwd, np.array([0.0, 0.0, -1.0]), POSES["relaxed"])

    def _hanging(self, side: str, t: float) -> HandKey:
        sgn = 1.0 if side == "left" else -1.0
        o, f, l = self.body_axes(t)
        wrist = self.body_point(t, (0.02, sgn * 0.24, -0.02))
        return HandKey(t, wrist, np.array([0.0, 0.0, -1.0]), -l * sgn, POSES["relaxed"])

    # ------------------------------------------------------------- building
    def _hold(self, side: str, t: float) -> None:
        k = self.hands[side].last()
        if t > k.t:
            self.hands[side].add(HandKey(t, k.wrist.copy(), k.forward.copy(), k.palm.copy(), k.pose))

    def _move(self, side: str, t0: float, key: HandKey) -> None:
        self._hold(side, t0)
        self.hands[side].add(key)

    def _build(self) -> None:
        sc = self.scenario
        rng = self._rng
        # body track: walks and turns
        self.body.add(BodyKey(0.0, sc.instructor_home.copy(), 0.0))
        yaw_events = []
        for a in sc.actions:
            if a.kind == "walk_to":
                last = self.body.last()
                self.body.add(BodyKey(a.start, last.pos.copy(), last.yaw))
                self.body.add(BodyKey(a.end, a.args["goal"].copy(), last.yaw))
            elif a.kind == "turn":
                yaw_events.append(a)
        for a in yaw_events:  # turns are overlays: splice them into the body track
            pos, yaw = self.body_at(a.start)
            self._splice_body(a.start, a.start + a.args["duration"], np.radians(a.args["yaw"]))
        for s in SIDES:
            self.hands[s].add(self._rest(s, 0.0))
        for a in sc.actions:
            getattr(self, f"_do_{a.kind}", lambda a: None)(a)
        for s in SIDES:
            self._hold(s, sc.duration + 1.0)
        # head: look at the camera during expected instructor shots and look_at_camera overlays
        for t0, t1, kind in sc.expected_intervals():
            if kind == "instructor":
                self._look.append((t0 - 0.8, t1 - 0.3))
        for a in sc.actions_of("look_at_camera"):
            self._look.append((a.start, a.end))

    def _splice_body(self, t0: float, t1: float, yaw: float) -> None:
        keys = self.body.keys
        pos0, _ = self.body_at(t0)
        pos1, _ = self.body_at(t1)
        new = [k for k in keys if k.t < t0]
        new.append(BodyKey(t0, pos0, self.body_at(t0)[1]))
        new.append(BodyKey(t1, pos1, yaw))
        for k in keys:
            if k.t > t1:
                new.append(BodyKey(k.t, k.pos, yaw))
        self.body.keys, self.body.times = new, [k.t for k in new]

    # one method per action kind -------------------------------------------
    def _do_idle(self, a) -> None:
        for s in SIDES:
            k = self._rest(s, a.start + 0.8)
            k.pose = POSES[a.args["pose"]]
            self._move(s, a.start, k)

    def _do_walk_to(self, a) -> None:
        n = max(2, int((a.end - a.start) / 0.25))
        for s in SIDES:
            self._move(s, a.start, self._hanging(s, min(a.end, a.start + 0.6)))
            for i in range(1, n + 1):
                t = a.start + 0.6 + (a.end - a.start - 0.6) * i / n
                self.hands[s].add(self._hanging(s, t))
            self.hands[s].add(self._rest(s, a.end + 0.8))

    def _do_work(self, a) -> None:
        rng = self._rng
        c, r, speed = a.args["region"], a.args["radius"], a.args["speed"]
        base = POSES[a.args["pose"]]
        sides = SIDES if a.args["hands"] == "both" else (a.args["hands"],)
        for s in SIDES:
            if s not in sides:
                self._move(s, a.start, self._rest(s, a.start + 0.8))
        for s in sides:
            sgn = 1.0 if s == "left" else -1.0
            t = a.start
            self._hold(s, t)
            while t < a.end - 0.3:
                _, f, l = self.body_axes(t)
                ang, rad = rng.uniform(0, 2 * np.pi), r * np.sqrt(rng.uniform())
                target = c + l * sgn * (0.45 * r + 0.04) + rad * np.array([np.cos(ang), np.sin(ang), 0.0])
                target[2] = c[2] + rng.uniform(0.03, 0.10)
                prev = self.hands[s].last()
                dist = float(np.linalg.norm(target - prev.wrist))
                v = rng.uniform(0.6, 1.2) * speed
                dt = max(0.4, 1.875 * dist / max(v, 1e-3))  # min-jerk peak speed = 1.875 x mean
                t1 = min(a.end, t + dt)
                yaw = rng.uniform(-0.5, 0.5) - sgn * 0.25
                fwd = _unit(np.cos(yaw) * f + np.sin(yaw) * l + np.array([0, 0, -rng.uniform(0.2, 0.7)]))
                roll = rng.uniform(-0.5, 0.5)
                palm = _unit(np.array([0, 0, -1.0]) + roll * l)
                jitter = {fn: float(np.clip(getattr(base, fn) + rng.normal(0, 0.12), 0, 1))
                          for fn in ("thumb", "index", "middle", "ring", "pinky")}
                if rng.uniform() < 0.15:
                    jitter = POSES[rng.choice(["pinch", "relaxed", "grasp", "fist"])].curls()
                pose = HandPose(**jitter, spread=base.spread)
                self.hands[s].add(HandKey(t1, target, fwd, palm, pose))
                dwell = rng.uniform(0.3, 1.6)
                self.tremor[s].append((t1, min(a.end, t1 + dwell), rng.uniform(0.004, 0.012), rng.uniform(0, 6.3)))
                t = min(a.end, t1 + dwell)
                self._hold(s, t)

    def _do_raise_hand(self, a) -> None:
        s = a.args["hand"]
        sgn = 1.0 if s == "left" else -1.0
        t_up = a.start + a.args["reach"]
        _, f, l = self.body_axes(t_up)
        up = self.body_point(t_up, _BODY[f"shoulder_{s}"]) + f * 0.10 + l * sgn * 0.10 + np.array([0, 0, 0.17])
        key = HandKey(t_up, up, _unit(np.array([0, 0, 1.0]) + 0.2 * f), f.copy(), POSES[a.args["pose"]])
        self._move(s, a.start, key)
        down = max(t_up + 0.5, a.end - 0.9)
        self.tremor[s].append((t_up, down, 0.035, 0.0))  # a small wave
        self._hold(s, down)
        self.hands[s].add(self._rest(s, a.end))
        other = "right" if s == "left" else "left"
        self._move(other, a.start, self._rest(other, a.start + 0.8))

    def _point_dir(self, s: str, t: float, target: np.ndarray) -> np.ndarray:
        """The finger's direction when hand ``s`` holds a point at ``target`` at ``t``."""
        sh = self.body_point(t, _BODY[f"shoulder_{s}"])
        _, f, _ = self.body_axes(t)
        d = _unit(target - (sh + np.array([0, 0, -0.05])))
        # keep the finger from pointing straight down: a forearm cannot
        if d[2] < -0.75:
            h = _unit(d[:2]) if np.linalg.norm(d[:2]) > 1e-6 else f[:2]
            d = _unit(np.array([h[0] * 0.66, h[1] * 0.66, -0.75]))
        return d

    def _point_key(self, s: str, t: float, target: np.ndarray, focus: float = FOCUS) -> HandKey:
        sgn = 1.0 if s == "left" else -1.0
        _, _, l = self.body_axes(t)
        d = self._point_dir(s, t, target)
        palm = _unit(np.array([0, 0, -1.0]) - 0.35 * sgn * l)
        pose = POSES["point"]
        tip = target - focus * d
        wrist, fwd = aim_hand(pose, s, tip, d, palm)
        return HandKey(t, wrist, fwd, palm, pose)

    def pointed_at(self, s: str, t: float, target: np.ndarray) -> np.ndarray:
        """What hand ``s`` points at when it holds a point at ``target`` at ``t`` (the truth of the
        object shot): where the held finger's ray (its fingertip ``FOCUS`` short of ``target``,
        through it) meets the scenario's props or the table top, a prop's centre when it fits an
        object shot (:meth:`~stargazer.robot.scene.Prop.focus`); ``target`` when the ray meets
        nothing.  A target named by a prop is met at that prop; a point in the air above the bench
        is not what a viewer sees pointed at, the bench or the thing under the finger's ray is."""
        from ..cues.detect_pointing import ray_focus

        d = self._point_dir(s, t, target)
        point, _ = ray_focus(target - FOCUS * d, None, self.scenario.scene, direction=d)
        return np.asarray(target, float).copy() if point is None else point

    def _do_point(self, a) -> None:
        s = a.args["hand"]
        key = self._point_key(s, a.onset, a.args["target"])
        self._move(s, a.start, key)
        release = a.end - a.args["reach"] * 0.5
        self.tremor[s].append((a.onset, release, 0.003, 1.0))
        self._hold(s, max(a.onset, release))
        self.hands[s].add(self._rest(s, a.end + 0.3))
        # the held point's, for the whole gesture (reaching in and pulling back too)
        target = self.pointed_at(s, a.onset, a.args["target"])
        self._targets.append((a.start, a.end + 0.3, s, lambda t, p=target: p))
        occ = float(a.args.get("occlude", 0.0) or 0.0)
        if occ > 0:  # the wrist hidden (a sleeve, the other arm) in the middle of the held point
            mid = 0.5 * (a.onset + release)
            self.occlusions.append((mid - occ / 2, mid + occ / 2, (f"wrist_{s}",)))

    def _do_sweep(self, a) -> None:
        s = a.args["hand"]
        self._move(s, a.start, self._point_key(s, a.onset, a.args["from"]))
        t_sweep = a.onset + a.args["hold"]
        self._hold(s, t_sweep)
        # constant-speed straight sweep (eased over the first and last tenth)
        n = 10
        for i in range(1, n + 1):
            u = i / n
            p = a.args["from"] + u * (a.args["to"] - a.args["from"])
            k = self._point_key(s, t_sweep + a.args["sweep_time"] * u, p)
            k.linear = 1 < i < n
            self.hands[s].add(k)
        self.tremor[s].append((a.onset, t_sweep, 0.003, 1.0))
        self.hands[s].add(self._rest(s, a.end + 0.3))
        p0, p1, ts = a.args["from"].copy(), a.args["to"].copy(), float(a.args["sweep_time"])

        def swept(t: float) -> np.ndarray:  # what the finger points at as it sweeps from p0 to p1
            u = min(1.0, max(0.0, (t - t_sweep) / max(ts, 1e-6)))
            return self.pointed_at(s, min(max(t, t_sweep), t_sweep + ts), p0 + u * (p1 - p0))

        self._targets.append((a.start, a.end + 0.3, s, swept))
        # the trace itself (the paper's point, 0.12 m beyond the fingertip, runs along it): the
        # truck's truth, which follows the hand "along a trajectory" (``targets["trace_<side>"]``)
        self._targets.append((a.start, a.end + 0.3, f"trace_{s}",
                              lambda t: p0 + min(1.0, max(0.0, (t - t_sweep) / max(ts, 1e-6))) * (p1 - p0)))

    def _do_present_two_hands(self, a) -> None:
        c = a.args["target"]
        _, f, l = self.body_axes(a.onset)
        for s in SIDES:
            sgn = 1.0 if s == "left" else -1.0
            tip_target = c + l * sgn * a.args["separation"] / 2 + np.array([0, 0, 0.06])
            # aim so that the pointing focus lands beside the object, fingers angled inwards
            d = _unit(c - tip_target + f * 0.10 + np.array([0, 0, -0.02]))
            palm = _unit(np.array([0, 0, -1.0]) - 0.35 * sgn * l)
            wrist, fwd = aim_hand(POSES["point"], s, tip_target, d, palm)
            self._move(s, a.start, HandKey(a.onset, wrist, fwd, palm, POSES["point"]))
            release = a.end - a.args["reach"] * 0.5
            self.tremor[s].append((a.onset, release, 0.003, 2.0 + sgn))
            self._hold(s, release)
            self.hands[s].add(self._rest(s, a.end + 0.3))

    def _do_hide_hand(self, a) -> None:
        s = a.args["hand"]
        sgn = 1.0 if s == "left" else -1.0
        t0, t1 = a.start, a.onset
        tm = t0 + 0.55 * (t1 - t0)
        _, f, l = self.body_axes(t1)
        # round the hip, not through the body: beside it first, then behind the back
        side_pt = self.body_point(tm, (0.02, sgn * 0.33, 0.02))
        self._move(s, t0, HandKey(tm, side_pt, _unit(-f * 0.6 + np.array([0, 0, -0.8])), -l * sgn, POSES["relaxed"]))
        wrist = self.body_point(t1, (-0.17, sgn * 0.10, 0.12))
        self.hands[s].add(HandKey(t1, wrist, _unit(-f * 0.3 - l * sgn + np.array([0, 0, -0.3])), -f, POSES["relaxed"]))
        back = max(t1 + 0.3, a.end - 0.7)
        self._hold(s, back)
        self.hands[s].add(HandKey(back + 0.35, self.body_point(back + 0.35, (0.02, sgn * 0.33, 0.02)),
                                  _unit(-f * 0.6 + np.array([0, 0, -0.8])), -l * sgn, POSES["relaxed"]))
        self.hands[s].add(self._rest(s, a.end + 0.3))

    # ------------------------------------------------------------------ query
    def hand_at(self, side: str, t: float) -> HandKey:
        a, b, s = self.hands[side].at(t)
        wrist = a.wrist + s * (b.wrist - a.wrist)
        fwd = _unit(a.forward + s * (b.forward - a.forward))
        palm = _unit(a.palm + s * (b.palm - a.palm))
        pose = a.pose.blend(b.pose, s)
        for t0, t1, amp, ph in self.tremor[side]:
            if t0 <= t <= t1:
                ramp = min(1.0, (t - t0) / 0.3, (t1 - t) / 0.3)
                w = 2 * np.pi * (1.4 if amp > 0.02 else 1.1)
                wrist = wrist + ramp * amp * np.array([0.3 * np.sin(w * t + ph), np.sin(w * t + ph + 1.0), 0.5 * np.sin(1.7 * w * t + ph)])
        return HandKey(t, wrist, fwd, palm, pose)

    def _look_weight(self, t: float) -> float:
        w = 0.0
        for t0, t1 in self._look:
            w = max(w, min(1.0, (t - t0) / 0.4, (t1 - t) / 0.4))
        return max(0.0, w)

    def truth(self, t: float) -> InstructorState:
        """The noise-free instructor at session time ``t`` (every joint, both hands' landmarks)."""
        joints = {name: self.body_point(t, off) for name, off in _BODY.items()}
        lm: dict[str, np.ndarray] = {}
        hand_pts: dict[str, np.ndarray] = {}
        for s in SIDES:
            k = self.hand_at(s, t)
            pts = hand_points(k.pose, s, k.wrist, k.forward, k.palm)
            sh = joints[f"shoulder_{s}"]
            reach = np.linalg.norm(pts[0] - sh)
            if reach > UPPER_ARM + FOREARM - 0.005:  # out of reach: the hand stops short
                pts = pts + (sh + (pts[0] - sh) * (UPPER_ARM + FOREARM - 0.005) / reach - pts[0])
            # fingers rest on the table top, never inside it
            low = float(pts[:, 2].min())
            if low < 0.008 and self._over_table(pts[0]):
                pts = pts + np.array([0.0, 0.0, 0.008 - low])
            hand_pts[s] = pts
            w = pts[0]
            joints[f"wrist_{s}"] = w
            tips = pts[[8, 12, 16, 20]]
            joints[f"hand_tip_{s}"] = tips[int(np.argmax(np.linalg.norm(tips - w, axis=1)))]
            joints[f"elbow_{s}"] = self._elbow(sh, w, s, t)
            px = self.webcam.project(pts)
            palm_n = k.palm
            if px is not None and self.webcam.view_cosine(w, palm_n) > 0.25:
                lm[s] = px
        head = joints["head"]
        mid = 0.5 * (joints["hand_tip_left"] + joints["hand_tip_right"])
        d_hands = _unit(mid - head)
        cam = self.scenario.camera if self.camera_position is None else np.asarray(self.camera_position, float)
        d_cam = _unit(cam - head)
        w = self._look_weight(t)
        head_dir = _unit((1 - w) * d_hands + w * d_cam)
        utts = tuple(Utterance(txt, s0, s1) for s0, s1, txt, _ in self.scenario.utterances() if t - 1 / 30 < s1 <= t)
        self._last_points = hand_pts
        targets = {side: np.asarray(f(t), float) for t0, t1, side, f in self._targets if t0 <= t <= t1}
        return InstructorState(t=t, joints=joints, head_direction=head_dir, landmarks=lm, utterances=utts,
                               image_size=self.webcam.size, targets=targets)

    @staticmethod
    def _over_table(p) -> bool:
        from ..workcell import WORKCELL
        c, (dx, dy) = WORKCELL.table_center, WORKCELL.table_size
        return abs(p[0] - c[0]) <= dx / 2 + 0.05 and abs(p[1] - c[1]) <= dy / 2 + 0.05

    def _elbow(self, sh, w, side, t) -> np.ndarray:
        v = w - sh
        d = float(np.clip(np.linalg.norm(v), 0.05, UPPER_ARM + FOREARM - 1e-4))
        u = _unit(v)
        x = (UPPER_ARM ** 2 - FOREARM ** 2 + d * d) / (2 * d)
        h = np.sqrt(max(0.0, UPPER_ARM ** 2 - x * x))
        _, f, l = self.body_axes(t)
        sgn = 1.0 if side == "left" else -1.0
        hint = np.array([0, 0, -1.0]) + 0.6 * sgn * l
        perp = _unit(hint - np.dot(hint, u) * u)
        return sh + x * u + h * perp

    def hand_points_at(self, side: str, t: float) -> np.ndarray:
        """(21, 3) world landmarks of one hand (noise-free)."""
        self.truth(t)
        return self._last_points[side]

    def sense(self, t: float) -> list[InstructorState]:
        """Sensor frames that *arrived* by session time ``t``, in order (see :class:`SensorModel`)."""
        return self._stream.until(t)
