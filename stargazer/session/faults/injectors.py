"""Fault injection: wrappers around a session's real stages that misbehave on schedule.

Each wrapper passes everything through except the fault, so a faulty take differs from a
clean one only where the fault is::

    src = Dropout(ScenarioSource("smoke"), start=4.0, length=2.0)        # no frames for 2 s
    src = Corrupt(ScenarioSource("smoke"), start=3.0, length=3.0, kind="nan")
    src = Shuffle(ScenarioSource("smoke"), start=2.0, length=5.0, seed=1)  # reorder + duplicate
    planner = FailingPlanner(CameraPlanner(), start=40, n=15, mode="fail")  # or "raise"
    backend = FailingBackend(PyBulletBackend(), t0=4.0, length=0.3, clock=lambda: session.t_now)
    director = FailingDirector(director, start=90, n=20)
    src = PacketPath(ScenarioSource("smoke"), start=3.0, length=2.0, fault="nobody")  # real UDP input path
    director = HostileReload(director, start=90, kind="bomb")   # a hostile tree file hot-reloaded

:func:`fault_cases` lists the fault cases the benchmark and the tests run.
"""

from __future__ import annotations

import dataclasses
import random
from dataclasses import dataclass

import numpy as np

from ...robot.backend import BackendError


class _Wrap:
    def __init__(self, inner):
        self.inner = inner

    def __getattr__(self, name):
        return getattr(self.inner, name)


class Dropout(_Wrap):
    """The sensors deliver nothing from ``start`` for ``length`` seconds."""

    def __init__(self, inner, start: float, length: float):
        super().__init__(inner)
        self.t0, self.length = float(start), float(length)
        self.dropped = 0

    def poll(self, t):
        frames = self.inner.poll(t)
        keep = [f for f in frames if not (self.t0 <= f.t < self.t0 + self.length)]
        self.dropped += len(frames) - len(keep)
        return keep


class Corrupt(_Wrap):
    """Frames in the window carry NaN (``kind="nan"``) or far out-of-range (``"range"``) joints."""

    def __init__(self, inner, start: float, length: float, kind: str = "nan", every: int = 1, seed: int = 0):
        super().__init__(inner)
        self.t0, self.length, self.kind, self.every = float(start), float(length), kind, int(every)
        self._rng = random.Random(seed)
        self._n = 0
        self.corrupted = 0

    def _bad(self, v):
        if self.kind == "nan":
            return np.array([np.nan, v[1], np.inf])
        return np.asarray(v, float) * 1e4

    def poll(self, t):
        out = []
        for f in self.inner.poll(t):
            if self.t0 <= f.t < self.t0 + self.length:
                self._n += 1
                if self._n % self.every == 0:
                    names = sorted(f.joints)
                    hit = set(self._rng.sample(names, k=max(1, len(names) // 3))) if names else set()
                    joints = {k: (self._bad(v) if k in hit else v) for k, v in f.joints.items()}
                    f = dataclasses.replace(f, joints=joints)
                    self.corrupted += 1
            out.append(f)
        return out


class Shuffle(_Wrap):
    """Packets in the window arrive out of order (held back a frame or two) and duplicated."""

    def __init__(self, inner, start: float, length: float, p_reorder: float = 0.3, p_duplicate: float = 0.2,
                 seed: int = 0):
        super().__init__(inner)
        self.t0, self.length = float(start), float(length)
        self.p_reorder, self.p_duplicate = p_reorder, p_duplicate
        self._rng = random.Random(seed)
        self._held: list = []
        self.reordered = self.duplicated = 0

    def poll(self, t):
        frames = list(self.inner.poll(t))
        out = []
        released, self._held = self._held, []
        for f in frames:
            inside = self.t0 <= f.t < self.t0 + self.length
            if inside and self._rng.random() < self.p_reorder:
                self._held.append(f)  # arrives after the next ones
                self.reordered += 1
                continue
            out.append(f)
            if inside and self._rng.random() < self.p_duplicate:
                out.append(f)
                self.duplicated += 1
        return out + released


class PacketPath(_Wrap):
    """The frames travel as datagrams through the real UDP input path
    (:meth:`UdpInstructorSource.feed <stargazer.cues.udp.UdpInstructorSource.feed>`, no socket),
    as our JSON states with a rising ``seq``; in the window a packet-level fault:

    ``"oversize"``: a 65,000-byte Kinect datagram (text without ``=``) beside every frame;
    ``"restart"``: the sender restarts, its ``seq`` from 0 again (it was at 1000+);
    ``"nobody"``: the Kinect tracker sees no one and sends its person count ``0`` instead;
    ``"still"``: the instructor stands still: the same Kinect text, byte for byte, every frame;
    ``"jump"``: every 5th frame the whole skeleton is 3 m off (a tracker glitch).
    """

    FAULTS = ("oversize", "restart", "nobody", "still", "jump")

    def __init__(self, inner, start: float, length: float, fault: str):
        from ...cues.udp import UdpInstructorSource

        super().__init__(inner)
        if fault not in self.FAULTS:
            raise ValueError(f"unknown packet fault {fault!r}")
        self.t0, self.length, self.fault = float(start), float(length), fault
        self.udp = UdpInstructorSource(bind=False)
        self._seq = 1000
        self._k = 0
        self._still: bytes | None = None
        self.injected = 0

    def poll(self, t):
        import json

        from ...cues.udp import kinect_text

        for f in self.inner.poll(t):
            inside = self.t0 <= f.t < self.t0 + self.length
            if inside and self.fault == "restart" and self._seq >= 1000:
                self._seq = 0
                self.injected += 1
            if inside and self.fault == "nobody":
                self.udp.feed("kinect", b"0", t=f.t)
                self.injected += 1
                continue
            if inside and self.fault == "still":
                self._still = self._still or kinect_text(f)
                self.udp.feed("kinect", self._still, t=f.t)
                self.injected += 1
                continue
            self._k += 1
            if inside and self.fault == "jump" and self._k % 5 == 0:
                f = dataclasses.replace(f, joints={k: np.asarray(v) + np.array([0.0, 3.0, 0.0]) for k, v in f.joints.items()})
                self.injected += 1
            if inside and self.fault == "oversize":
                self.udp.feed("kinect", b"A" * 65000, t=f.t)
                self.injected += 1
            d = {k: v for k, v in f.to_dict().items() if v not in (None, [], {})}
            d.pop("t", None)
            self.udp.feed("json", json.dumps({**d, "type": "state", "seq": self._seq}).encode(), t=f.t)
            self._seq += 1
        return self.udp.take()

    @property
    def stats(self) -> dict:
        return self.udp.stats


class HostileReload(_Wrap):
    """At director tick ``start`` a hostile tree file is hot-reloaded (``request_reload``):
    ``kind`` ``"bomb"`` (aliases 7 deep, 9 wide), ``"deep"`` (5,000 nested ``[``) or ``"nul"``
    (a NUL byte).  The running tree must stay, the ticks go on."""

    TEXTS = {
        "bomb": "\n".join(['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
                          + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 8)]
                          + ["main: *a7", ""]),
        "deep": "main: " + "[" * 5000 + "]" * 5000 + "\n",
        "nul": "main:\n  - sequence:\x00\n",
    }

    def __init__(self, inner, start: int, kind: str = "bomb"):
        import tempfile

        super().__init__(inner)
        self.first, self.kind = int(start), kind
        self.ticks = 0
        self._dir = tempfile.TemporaryDirectory(prefix="stargazer-hostile-")
        self.path = f"{self._dir.name}/{kind}.yaml"
        with open(self.path, "w", encoding="utf-8") as fh:
            fh.write(self.TEXTS[kind])
        self.injected = 0

    def tick(self, cues, feedback=None):
        if self.ticks == self.first:
            self.inner.request_reload(self.path)
            self.injected += 1
        self.ticks += 1
        return self.inner.tick(cues, feedback)


class FailingPlanner(_Wrap):
    """From planner cycle ``start``, ``n`` consecutive cycles fail.

    ``mode="fail"``: the real solver fails as on a timeout (``CameraPlanner.fail_next``), so the
    planner's own fallback runs; ``"raise"``: ``update`` raises; ``"nan"``: it returns NaN joints.
    """

    def __init__(self, inner, start: int, n: int, mode: str = "fail"):
        super().__init__(inner)
        self.first, self.n, self.mode = int(start), int(n), mode
        self.cycle = 0
        self.injected = 0

    def update(self, inp):
        k = self.cycle
        self.cycle += 1
        if self.first <= k < self.first + self.n:
            self.injected += 1
            if self.mode == "raise":
                raise RuntimeError("injected planner exception")
            if self.mode == "fail" and hasattr(self.inner, "fail_next"):
                self.inner.fail_next(1)
            elif self.mode == "nan":
                res = self.inner.update(inp)
                return dataclasses.replace(res, q=np.full_like(res.q, np.nan), status="ok")
        return self.inner.update(inp)


class FailingBackend(_Wrap):
    """``command`` (and ``state``) raise :class:`BackendError` from ``t0`` for ``length`` seconds.

    ``clock()`` gives the session time (e.g. ``lambda: session.t_now``).
    """

    def __init__(self, inner, t0: float, length: float, clock=None):
        super().__init__(inner)
        self.t0, self.length = float(t0), float(length)
        self.clock = clock
        self.raised = 0

    def _down(self) -> bool:
        t = self.clock() if self.clock is not None else 0.0
        return self.t0 <= t < self.t0 + self.length

    def command(self, q, dq):
        if self._down():
            self.raised += 1
            raise BackendError("injected: connection to the robot lost")
        return self.inner.command(q, dq)

    def state(self):
        if self._down():
            raise BackendError("injected: connection to the robot lost")
        return self.inner.state()


class FailingDirector(_Wrap):
    """``tick`` raises for ``n`` ticks from tick number ``start``."""

    def __init__(self, inner, start: int, n: int):
        super().__init__(inner)
        self.first, self.n = int(start), int(n)
        self.ticks = 0

    def tick(self, cues, feedback=None):
        k = self.ticks
        self.ticks += 1
        if self.first <= k < self.first + self.n:
            raise RuntimeError("injected director exception")
        return self.inner.tick(cues, feedback)


class Intrude(_Wrap):
    """From ``start`` for ``length`` s the instructor walks (at most ``speed`` m/s) head first
    toward ``point`` (the camera), stopping ``gap`` short of it, and back: a keep-out intrusion."""

    def __init__(self, inner, start: float, length: float, point, speed: float = 1.2, gap: float = 0.1):
        super().__init__(inner)
        self.t0, self.length = float(start), float(length)
        self.point = np.asarray(point, float)
        self.speed, self.gap = float(speed), float(gap)
        self.moved = 0

    def poll(self, t):
        out = []
        for f in self.inner.poll(t):
            s = f.t - self.t0
            head = f.joints.get("head")
            if 0.0 <= s < self.length and head is not None:
                d = self.point - np.asarray(head, float)
                dist = float(np.linalg.norm(d))
                reach = min(self.speed * min(s, self.length - s), max(dist - self.gap, 0.0))
                if dist > 1e-9 and reach > 0.0:
                    off = d / dist * reach
                    f = dataclasses.replace(f, joints={k: tuple(np.asarray(v, float) + off) for k, v in f.joints.items()})
                    self.moved += 1
            out.append(f)
        return out


def camera_point():
    """Where the robot camera is at the neutral pose (the intrusion's target)."""
    from ...robot.kinematics import NEUTRAL_Q, default_kinematics

    return default_kinematics().camera_pose(NEUTRAL_Q)[:3, 3].copy()


@dataclass(frozen=True)
class FaultCase:
    name: str
    #: which stage is wrapped: "source" | "planner" | "backend" | "director"
    stage: str
    make: object  # callable(inner) -> wrapped
    #: session time (s) after which the take must have gone on (shots decided, arm moving)
    after: float


def fault_cases(t0: float = 3.0) -> list[FaultCase]:
    """The fault cases of ``stargazer bench faults`` and the tests, starting at ``t0`` seconds."""
    def cyc(t):  # planner cycles (0.1 s)
        return int(round(t / 0.1))

    return [
        FaultCase("dropout 0.1 s", "source", lambda s: Dropout(s, t0, 0.1), t0 + 0.1),
        FaultCase("dropout 1 s", "source", lambda s: Dropout(s, t0, 1.0), t0 + 1.0),
        FaultCase("dropout 5 s", "source", lambda s: Dropout(s, t0, 5.0), t0 + 5.0),
        FaultCase("NaN joints", "source", lambda s: Corrupt(s, t0, 3.0, "nan"), t0 + 3.0),
        FaultCase("out-of-range joints", "source", lambda s: Corrupt(s, t0, 3.0, "range"), t0 + 3.0),
        FaultCase("reorder + duplicate", "source", lambda s: Shuffle(s, t0, 4.0, seed=1), t0 + 4.0),
        FaultCase("oversize datagrams", "source", lambda s: PacketPath(s, t0, 2.0, "oversize"), t0 + 2.0),
        FaultCase("sender restart", "source", lambda s: PacketPath(s, t0, 2.0, "restart"), t0 + 2.0),
        FaultCase("nobody in view (0)", "source", lambda s: PacketPath(s, t0, 2.0, "nobody"), t0 + 2.0),
        FaultCase("still instructor 3 s", "source", lambda s: PacketPath(s, t0, 3.0, "still"), t0 + 3.0),
        FaultCase("skeleton jumps 3 m", "source", lambda s: PacketPath(s, t0, 3.0, "jump"), t0 + 3.0),
        FaultCase("solver fails 3 cycles", "planner", lambda p: FailingPlanner(p, cyc(t0), 3, "fail"), t0 + 0.3),
        FaultCase("solver fails 20 cycles", "planner", lambda p: FailingPlanner(p, cyc(t0), 20, "fail"), t0 + 2.0),
        FaultCase("planner raises 5 cycles", "planner", lambda p: FailingPlanner(p, cyc(t0), 5, "raise"), t0 + 0.5),
        FaultCase("planner returns NaN", "planner", lambda p: FailingPlanner(p, cyc(t0), 5, "nan"), t0 + 0.5),
        FaultCase("backend raises 0.3 s", "backend", lambda b: FailingBackend(b, t0, 0.3), t0 + 0.3),
        FaultCase("backend raises 2 s", "backend", lambda b: FailingBackend(b, t0, 2.0), t0 + 2.0),
        FaultCase("director raises 1 s", "director", lambda d: FailingDirector(d, int(t0 * 30), 30), t0 + 1.0),
        FaultCase("hostile YAML reload", "director", lambda d: HostileReload(d, int(t0 * 30), "bomb"), t0 + 0.5),
        FaultCase("keep-out intrusion", "source", lambda s: Intrude(s, t0, 3.0, camera_point()), t0 + 3.0),
    ]
