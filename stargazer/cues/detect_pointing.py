"""Pointing detectors: per-hand pointing, its focus, and the finger sweep (truck cue).

Per frame the classifier's confidence on the hand's 21 landmarks is evidence *for* pointing
(``>= threshold``), *against* (``< release_threshold``) or, in between, against only while not
pointing yet (hysteresis).  ``on_frames`` consecutive frames for switch on, ``off_frames``
against to switch off; a hand missing from the webcam for less than ``hold_missing_s`` keeps
its state::

    p = Pointing(classifier, threshold=0.85, release_threshold=0.5, on_frames=3, off_frames=4,
                 hold_missing_s=0.25)
    p.update(state)        # {'left': False, 'right': True}
    p.confidence["right"]  # this frame's classifier output (None if the hand was not seen)

    focus = pointing_focus(tip, wrist, 0.12)   # the paper's: 12 cm beyond the tip along wrist -> tip

    f = PointingFocus(scene)                   # what the finger's ray meets (stargazer.robot.scene.Scene)
    f.update(t, "right", tip, wrist)           # a prop's centre or a table point; the paper's point
    f.prop                                     # 'bricks' (None: the table, or nothing was met)

When the wrist drops out the ray keeps the last finger direction from the fingertip; when the
fingertip drops out too the last focus is held ``hold_s`` (the point cue is still on).

Once the hand holds still, for ``fresh_s`` what its ray meets is the focus at once (it is still
settling into its point); afterwards another prop must hold the ray ``switch_s``.  The focus
follows a sweep (fingertip moving across the finger) only when the fingertip moves over 0.2 s
too, since over 0.1 s a held fingertip's jitter reads as fast as a sweep.
After ``fresh_s`` a held point on the table (no prop) is the hold's average over 0.3 s, not each
frame's ray hit: a still fingertip's sensed direction shakes, and its table hit with it.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .filters import FrameHysteresis
from .state import SIDES, InstructorState


def pointing_focus(tip: np.ndarray, wrist: np.ndarray, distance: float) -> np.ndarray | None:
    """``tip + distance * unit(tip - wrist)``; None when tip and wrist coincide."""
    d = np.asarray(tip, float) - np.asarray(wrist, float)
    n = float(np.linalg.norm(d))
    if n < 1e-4:
        return None
    return np.asarray(tip, float) + distance * d / n


def ray_focus(tip, wrist, scene, distance: float = 0.12, max_range: float = 1.5, margin: float = 0.03,
              direction=None, prefer: str | None = None, touch: bool = True):
    """What the ray from ``tip`` along ``tip - wrist`` (or ``direction``) meets in ``scene``: ``(point,
    prop)``, the paper's :func:`pointing_focus` and None when it meets nothing (or cannot be told).

    ``prefer`` names a prop that counts as hit with twice the margin (the one hit last frame), so
    sensor noise at a prop's edge does not flip the focus between the prop and the table behind it.
    ``touch``: a fingertip touching a prop may point into it (:meth:`~stargazer.robot.scene.Prop.hit`);
    False for a hand still moving.
    """
    tip = np.asarray(tip, float)
    d = np.asarray(direction, float) if direction is not None else tip - np.asarray(wrist, float)
    n = float(np.linalg.norm(d))
    if n < 1e-4 or not np.all(np.isfinite(d)):
        return None, None
    d = d / n
    if scene is not None:
        if prefer is not None and prefer in scene.props:
            prop = scene.props[prefer]
            s = prop.hit(tip, d, 2 * margin, touch)
            if s is not None and s <= max_range:
                return prop.focus(tip + s * d), prefer
        hit = scene.raycast(tip, d, max_range, margin, touch=touch)
        if hit is not None:
            return hit.point, hit.prop
    return tip + distance * d, None


def _speed(trail, min_span: float) -> float | None:
    """The speed from the first to the last ``(t, point)`` of ``trail`` (m/s), None while it spans
    less than ``min_span`` s."""
    span = trail[-1][0] - trail[0][0] if trail else 0.0
    return float(np.linalg.norm(trail[-1][1] - trail[0][1])) / span if span >= min_span else None


class PointingFocus:
    """The pointing focus of the hand that points, over frames (``mode`` 'ray' or 'paper')."""

    def __init__(self, scene=None, mode: str = "ray", distance: float = 0.12, max_range: float = 1.5,
                 margin: float = 0.03, hold_s: float = 1.5, smooth_s: float = 0.1, still_speed: float = 0.15):
        if mode not in ("ray", "paper"):
            raise ValueError(f"unknown pointing focus mode {mode!r} (ray or paper)")
        self.scene = scene
        self.mode, self.distance, self.max_range, self.margin = mode, distance, max_range, margin
        #: hold the last focus this long when wrist and fingertip are both lost
        self.hold_s = hold_s
        #: time constant of the finger direction's smoothing (s; 0 = none)
        self.smooth_s = smooth_s
        #: once a focus is found, it moves only while the fingertip is slower than this (m/s, over
        #: 0.1 s): a hand pulling back out of a point (still in the pose) sweeps its ray across the
        #: bench, and that is not what it pointed at
        self.still_speed = still_speed
        #: the ray must stay on another prop (or leave for the table) this long before the focus
        #: follows it (s), so a ray grazing a prop's edge or starting to pull back does not jump
        self.switch_s = 0.2
        #: for this long after the hand first holds still (s), what the held ray meets is the focus
        #: at once: the hand is still settling into its point, and the reaching hand's aim or the
        #: first cast it replaces was no choice (corners: the cue fires before the hand arrives;
        #: skateboard: the first cast met the table in front of the raised deck)
        self.fresh_s = 0.3
        #: after ``fresh_s`` a held table point (no prop) is the ray hits averaged over this long (s):
        #: a still fingertip's sensed direction shakes, and its table hit with it (clay 186-187.6 s)
        self.table_average_s = 0.3
        #: a held point whose fingertip then moves across the finger (``|cos| <= max_along``
        #: between the motion and the finger, on the ground plane) and level (vertical at most
        #: ``max_vertical`` of horizontal) sweeps: the focus follows the ray (the paper: "Stargazer
        #: will continue to follow the instructor's hand while they point (this allows for them to
        #: point along a trajectory)"); the sweep detector's own figures
        self.max_along, self.max_vertical = 0.7, 0.5
        #: ... and no faster than ``sweep_max_speed`` (m/s): the bundled sweeps go 0.22-0.25 m/s, a
        #: hand leaving its point sideways 0.5-1.3 m/s (corners 10.0, 21.5, 32.1 s had followed it)
        self.sweep_max_speed = 0.45
        self.reset()

    def reset(self) -> None:
        self.side: str | None = None
        self.direction: np.ndarray | None = None
        self.point: np.ndarray | None = None
        self.prop: str | None = None
        self._t: float | None = None
        self._t_point = -np.inf
        self._tips: deque = deque()
        self._still = False  # a focus was found while the fingertip held still
        self._t_still: float | None = None  # when the fingertip first held still
        self._cand: tuple[str | None, float] | None = None  # another prop the ray is on, since
        self._held: np.ndarray | None = None  # the finger's direction when the hand last held still
        #: the paper's point (``distance`` beyond the tip), updated every frame (the truck follows
        #: it), and held while the hand withdraws (:meth:`_pulling_back`)
        self.aim: np.ndarray | None = None
        self._held_aim: np.ndarray | None = None
        self._back: np.ndarray | None = None
        self._back_from: tuple[float, np.ndarray] | None = None
        self._trail: deque = deque()  # the fingertip over the last 0.2 s
        self._aims: deque = deque()  # and the aim over the same frames

    @property
    def withdrawing(self) -> bool:
        """The hand withdraws from its point (:meth:`_pulling_back`): :attr:`aim` holds."""
        return self._back is not None

    def _tip_speed(self, t: float, tip) -> float | None:
        """The fingertip's speed over the last 0.1 s (m/s), None before 0.05 s of it is seen."""
        tr = self._tips
        tr.append((t, np.asarray(tip, float)))
        while len(tr) > 2 and tr[1][0] <= t - 0.1:
            tr.popleft()
        return _speed(tr, 0.05)

    def _trail_speed(self) -> float:
        """The fingertip's speed over the last 0.2 s (m/s; 0 before 0.15 s of it is seen): a hand
        holding its point reads up to 0.3 m/s over 0.1 s from sensor jitter alone, under 0.15 over
        0.2 s (the bundled holds: p95 0.12, max 0.14), a sweep 0.2 or more."""
        speed = _speed(self._trail, 0.15)
        return 0.0 if speed is None else speed

    def _across(self) -> bool:
        """The fingertip moves across the finger's direction (as the hand last held still), level: a
        finger sweeping along the bench, "pointing along a trajectory"; not along the finger
        (reaching in, pulling back, however the finger turns meanwhile) nor up."""
        move = self._tips[-1][1] - self._tips[0][1]
        h = float(np.linalg.norm(move[:2]))
        f = (self.direction if self._held is None else self._held)[:2]  # as the hand last held still
        fn = float(np.linalg.norm(f))
        if h < 1e-6 or abs(float(move[2])) > self.max_vertical * h:
            return False
        return fn < 1e-6 or abs(float(f @ move[:2])) / (fn * h) <= self.max_along

    def _pulling_back(self, t: float, tip) -> bool:
        """Whether the hand is withdrawing: from when its fingertip moves back along the finger
        faster than ``still_speed`` (over the last 0.2 s: sensor jitter over 0.1 s alone reads
        about that fast) until it moves forward along that same direction as fast again, or the
        point ends.  A latch that has not taken the fingertip 3 cm back within 0.3 s was jitter
        (a withdrawal goes back 5 cm or more in that time) and is let go.
        Its aim would fly back with the hand, and that is not where it pointed, so :attr:`aim`
        holds meanwhile (#14: at the end of a sweep the truck had followed the hand back,
        17-27 % of width off the sweep's end)."""
        tr = self._trail
        tr.append((t, np.asarray(tip, float)))
        while len(tr) > 2 and tr[1][0] <= t - 0.2:
            tr.popleft()
        span = tr[-1][0] - tr[0][0]
        if span < 0.15 or self.direction is None:
            return self._back is not None
        d = self.direction if self._back is None else self._back
        v = (tr[-1][1] - tr[0][1]) / span
        along = float(np.dot(v, d))
        if self._back is None and -along > self.still_speed:
            self._back = d.copy()  # the finger's direction as the pull-back began (the pose then changes)
            self._back_from = (t, tr[-1][1].copy())
            if self._aims:  # hold the aim from before the withdrawal: the window's first one
                self._held_aim = self._aims[0][1].copy()
        elif self._back is not None:
            t0, p0 = self._back_from
            gone = -float(np.dot(tr[-1][1] - p0, self._back))
            if along > self.still_speed or (t - t0 >= 0.3 and gone < 0.03):
                self._back = None
        return self._back is not None

    def update(self, t: float, side: str | None, tip, wrist) -> np.ndarray | None:
        """The focus at ``t`` for the pointing ``side`` (None: nobody points, which resets)."""
        if side is None:
            self.reset()
            return None
        if side != self.side:
            self.reset()
            self.side = side
        if tip is not None and wrist is not None:
            d = np.asarray(tip, float) - np.asarray(wrist, float)
            n = float(np.linalg.norm(d))
            if n > 1e-4 and np.all(np.isfinite(d)):
                d = d / n
                if self.direction is not None and self.smooth_s > 0 and self._t is not None:
                    a = 1.0 - np.exp(-max(0.0, t - self._t) / self.smooth_s)
                    d = self.direction + a * (d - self.direction)
                    d = d / max(float(np.linalg.norm(d)), 1e-9)
                self.direction = d
        self._t = t
        if tip is None or self.direction is None:  # nothing to cast from: hold the last focus
            self.aim = None
            if self.point is not None and t - self._t_point <= self.hold_s:
                return self.point
            self.point, self.prop = None, None
            return None
        speed = self._tip_speed(t, tip)
        aim = pointing_focus(tip, np.asarray(tip, float) - self.direction, self.distance)
        if self._pulling_back(t, tip) and self._held_aim is not None:
            aim = self._held_aim  # the hand withdraws: its aim stays where it pointed
        self.aim = self._held_aim = aim
        if aim is not None:
            self._aims.append((t, aim.copy()))
        while self._aims and self._trail and self._aims[0][0] < self._trail[0][0] - 1e-9:
            self._aims.popleft()
        moving = speed is not None and speed > self.still_speed
        resting = speed is not None and not moving  # known to hold still
        # a sweep moves over 0.2 s too: over 0.1 s alone, jitter on a held point reads as fast
        # (#14, clay 185.95 s: such a frame re-cast the ray onto 'eyes', 6.5 cm off)
        sweeping = (moving and self._still and speed <= self.sweep_max_speed
                    and self._trail_speed() > self.still_speed and self._across())
        if self.mode == "ray" and moving and self._still and not sweeping:
            self._t_point = t  # a moving hand: the last still focus stands
            return self.point
        if resting and not self._still:
            self._t_still = t
        self._still = self._still or resting
        if resting:
            self._held = self.direction.copy()
        if self.mode == "paper":
            point, prop = pointing_focus(tip, np.asarray(tip, float) - self.direction, self.distance), None
        elif not self._still:
            # still reaching in: the paper's point, which goes where the hand goes; the ray of a
            # hand on its way crosses props it does not point at, and is not latched
            point, prop = self.aim.copy(), None
        else:
            # a fingertip against a prop points into it only once the hand holds still: on its way
            # out of work on a base, it grazes the base.  A sweeping ray follows at once: what it
            # leaves is no edge noise
            point, prop = ray_focus(tip, None, self.scene, self.distance, self.max_range, self.margin,
                                    direction=self.direction, prefer=None if sweeping else self.prop,
                                    touch=resting or sweeping)
        fresh = self._t_still is not None and t - self._t_still < self.fresh_s - 1e-9
        if point is not None and self.point is not None and self._still and prop != self.prop and not sweeping \
                and not (fresh and resting):
            if self._cand is None or self._cand[0] != prop:
                self._cand = (prop, t)
            if t - self._cand[1] < self.switch_s - 1e-9:
                self._t_point = t
                return self.point  # not yet: the last focus stands
        self._cand = None
        if point is not None:
            if (self.mode == "ray" and self._still and prop is None and self.prop is None and not sweeping
                    and self.point is not None and self._t_still is not None and not fresh):
                # a held table point is the hold's average (table_average_s), not each frame's ray hit
                a = 1.0 - np.exp(-max(0.0, t - self._t_point) / self.table_average_s)
                point = self.point + a * (point - self.point)
            self.point, self.prop, self._t_point = point, prop, t
        return self.point


def valid_landmarks(lm) -> np.ndarray | None:
    if lm is None:
        return None
    a = np.asarray(lm, float)
    if a.shape != (21, 2) or not np.isfinite(a).all():
        return None
    return a


class Pointing:
    """Per-hand pointing state from landmarks (or an upstream confidence)."""

    def __init__(self, classifier, threshold: float, release_threshold: float, on_frames: int,
                 off_frames: int, hold_missing_s: float):
        self.classifier = classifier
        self.threshold, self.release_threshold = threshold, release_threshold
        self.hold_missing_s = hold_missing_s
        self.filters = {s: FrameHysteresis(on_frames, off_frames) for s in SIDES}
        self.confidence: dict[str, float | None] = {s: None for s in SIDES}
        self.started: dict[str, float] = {s: -1.0 for s in SIDES}
        self._last_seen: dict[str, float | None] = {s: None for s in SIDES}

    def _classifier(self):
        if self.classifier is None:
            from .pointing import PointingClassifier

            self.classifier = PointingClassifier.load_default()
        return self.classifier

    def update(self, state: InstructorState) -> dict[str, bool]:
        out = {}
        lms = {s: valid_landmarks(state.landmarks.get(s)) for s in SIDES}
        seen = [s for s in SIDES if lms[s] is not None]
        confs = {}
        if seen:  # one batched classifier call for both hands
            cs = self._classifier().confidence_batch(np.stack([lms[s] for s in seen]))
            confs = {s: float(c) for s, c in zip(seen, np.ravel(cs))}
        for side in SIDES:
            f = self.filters[side]
            conf = None
            if side in confs:
                c = confs[side]
                conf = c if np.isfinite(c) else None
            elif side in state.pointing:
                c = float(state.pointing[side])
                conf = c if np.isfinite(c) and 0.0 <= c <= 1.0 else None
            self.confidence[side] = conf
            was = f.state
            if conf is None:
                seen = self._last_seen[side]
                if seen is not None and state.t - seen > self.hold_missing_s:
                    f.reset()
                out[side] = f.update(None)
            else:
                self._last_seen[side] = state.t
                if conf >= self.threshold:
                    ev = True
                elif conf < self.release_threshold:
                    ev = False
                else:
                    ev = None if f.state else False
                out[side] = f.update(ev)
            if out[side] and not was:
                self.started[side] = state.t
        return out


class Sweep:
    """A pointing fingertip moving fast and straight in the ground plane (truck cue)."""

    def __init__(self, window_s: float, min_speed: float, min_straightness: float, release_speed: float,
                 release_s: float, settle_s: float = 0.35, max_along: float = 0.7, max_vertical: float = 0.5,
                 confirm_s: float = 0.2, confirm_fraction: float = 0.8):
        self.window_s, self.min_speed, self.min_straightness = window_s, min_speed, min_straightness
        #: the hand must have pointed this long (its approach is not a sweep)
        self.settle_s = settle_s
        #: |cos| between trace and finger direction above this = moving along the finger
        #: (reaching in or pulling back), not sweeping across
        self.max_along = max_along
        #: vertical / horizontal displacement above this is not a horizontal sweep
        self.max_vertical = max_vertical
        #: a sweep is only called once its motion has lasted ``confirm_s`` with the classifier calling
        #: the hand firmly pointing on at least ``confirm_fraction`` of those frames (the newest one
        #: included): a hand pulling back out of a point keeps the pose for 2-4 frames, then drops it
        self.confirm_s, self.confirm_fraction = confirm_s, confirm_fraction
        #: a fingertip missing this long (s) while the hand points ends the trace; shorter gaps are held
        self.max_gap_s = 0.3
        self._pending: dict[str, list | None] = {s: None for s in SIDES}
        self._since: dict[str, float | None] = {s: None for s in SIDES}
        #: finger direction locked when the pointing hand first held still: only a held point
        #: can start a sweep, so reaching in is never one
        self._settled: dict[str, np.ndarray | None] = {s: None for s in SIDES}
        self.release_speed, self.release_s = release_speed, release_s
        self._trace = {s: deque() for s in SIDES}
        self.active = {s: False for s in SIDES}
        self._slow_since: dict[str, float | None] = {s: None for s in SIDES}
        self.speed = {s: 0.0 for s in SIDES}
        self.direction: dict[str, np.ndarray | None] = {s: None for s in SIDES}

    def update(self, t: float, side: str, pointing: bool, tip: np.ndarray | None,
               wrist: np.ndarray | None = None, can_start: bool = True) -> bool:
        tr = self._trace[side]
        if pointing and tip is None and tr and t - tr[-1][0] <= self.max_gap_s:
            return self.active[side]  # the fingertip dropped out for a moment: keep the held point
        if not pointing or tip is None:
            tr.clear()
            self.active[side] = False
            self._pending[side] = None
            self._since[side] = None
            self._settled[side] = None
            self.speed[side], self.direction[side] = 0.0, None
            return False
        if self._since[side] is None:
            self._since[side] = t
        tr.append((t, np.asarray(tip, float)))
        while tr and tr[0][0] < t - self.window_s:
            tr.popleft()
        span = tr[-1][0] - tr[0][0] if len(tr) > 1 else 0.0
        if span < 0.6 * self.window_s:
            return self.active[side]
        P3 = np.array([p for _, p in tr])
        P = P3[:, :2]
        # straightness on a decimated, locally averaged trace: sensor jitter is not path
        idx = np.linspace(0, len(P) - 1, min(6, len(P))).round().astype(int)
        Q = np.array([P[max(0, i - 1):i + 2].mean(axis=0) for i in idx])
        net = Q[-1] - Q[0]
        span = float(np.mean([tr[i][0] for i in idx[-1:]]) - np.mean([tr[i][0] for i in idx[:1]])) or span
        path = float(np.linalg.norm(np.diff(Q, axis=0), axis=1).sum())
        speed = float(np.linalg.norm(net)) / span
        straight = float(np.linalg.norm(net)) / path if path > 1e-9 else 0.0
        self.speed[side] = speed
        self.direction[side] = net / np.linalg.norm(net) if np.linalg.norm(net) > 1e-6 else None
        if self._settled[side] is None:
            recent = [p for tt, p in tr if tt >= t - 0.3]
            if len(recent) >= 6 and t - self._since[side] >= self.settle_s:
                a = np.mean(recent[:3], axis=0)[:2]
                b = np.mean(recent[-3:], axis=0)[:2]
                if float(np.linalg.norm(b - a)) < 0.3 * self.release_speed:
                    finger = np.zeros(2) if wrist is None else np.asarray(tip[:2], float) - np.asarray(wrist[:2], float)
                    fn = float(np.linalg.norm(finger))
                    self._settled[side] = finger / fn if fn > 1e-3 else np.zeros(2)
                    while len(tr) > 3:  # the trace of a sweep starts at the held point
                        tr.popleft()
            return self.active[side]
        if not self.active[side]:
            finger = self._settled[side]
            moving = finger is not None and speed >= self.min_speed and straight >= self.min_straightness
            netn = float(np.linalg.norm(net))
            if moving and netn > 1e-6:
                dz = abs(float(P3[idx[-1], 2] - P3[idx[0], 2]))
                moving = dz <= self.max_vertical * netn and abs(float(np.dot(finger, net / netn))) <= self.max_along
            pending = self._pending[side]
            if not moving:
                self._pending[side] = None
            elif pending is None:
                if can_start:  # the motion starts on a frame the classifier calls pointing
                    self._pending[side] = [t, 1, 1]  # onset, frames, firm frames
            else:
                pending[1] += 1
                pending[2] += bool(can_start)
            pending = self._pending[side]
            if (pending is not None and can_start and t - pending[0] >= self.confirm_s - 1e-9
                    and pending[2] >= self.confirm_fraction * pending[1]):
                self.active[side], self._slow_since[side], self._pending[side] = True, None, None
        else:
            if speed < self.release_speed:
                if self._slow_since[side] is None:
                    self._slow_since[side] = t
                if t - self._slow_since[side] >= self.release_s:
                    self.active[side] = False
            else:
                self._slow_since[side] = None
        return self.active[side]
