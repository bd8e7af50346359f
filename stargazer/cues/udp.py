"""Network instructor input: sensor frames over UDP, in our JSON schema or the prototype's formats.

One socket per stream, bound to 127.0.0.1 unless told otherwise; a port of ``0`` picks a
free one, ``None`` disables the stream.  Defaults are the prototype's ports, so its sensor
workstation drives us unchanged (point it at this machine)::

    src = UdpInstructorSource(json_port=0, kinect_port=0, mediapipe_port=0, speech_port=0)
    src.ports                       # {'json': 50211, 'kinect': 50212, ...}
    states = src.poll()             # InstructorState frames that arrived since the last poll
    src.stats                       # {'received': 10, 'accepted': 9, 'dropped': 1, 'malformed': 1, ...}
    src.close()

Streams: ``json`` (:data:`~stargazer.cues.formats.STATE_SCHEMA`: states and utterances),
``kinect`` (``name=x:y:z`` text, mapped through a :class:`KinectCalibration`), ``mediapipe``
(``{"handedness": [...]}``: which hands point, optionally raw landmarks) and ``speech``
(``{"shotType": ...}``).  A skeleton packet (json state or kinect) makes one frame; the latest
hand packet (if younger than ``hand_stale_s``) and pending utterances ride along.

A reader thread receives, caps the size (``max_packet``, before any parsing), parses and checks
every datagram, and stamps each frame with its own *arrival* time on this source's clock
(:meth:`now`; the kernel's receive time when the socket reports it).  :meth:`poll` only drains
a bounded queue (``queue_size`` frames; a consumer that falls behind loses the oldest, counted
as ``frames_lost``), so a flood or a slow parse costs packets, never the caller's time.  The
reader also keeps to a parse budget (``parse_share`` of its wall time): over it, datagrams are
counted as ``flood`` and dropped unparsed.

Bad packets -- oversize, malformed, truncated, non-finite, out-of-range, duplicated,
out-of-order or implausible (:class:`~stargazer.cues.plausibility.PlausibilityGate`) -- are
counted by reason in :attr:`stats` and dropped; they never reach a detector.  A sender that
restarts (its ``seq`` falls back by more than ``restart_window``, or falls back at all after
``restart_silence_s`` of silence) is accepted and counted in ``sender_restarts``.
:meth:`feed` is the exact path a received datagram takes (used by the fuzz test, and by a
source built with ``bind=False`` with :meth:`take`).
"""

from __future__ import annotations

import select
import socket
import struct
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..errors import UserError
from .formats import REASONS, KinectCalibration, Packet, PacketError, parse_json, parse_kinect, parse_mediapipe, parse_speech
from .plausibility import PlausibilityGate
from .state import InstructorState, Utterance

#: the prototype's ports (skeleton 12345, MediaPipe 12346, speech 12347); ours next to them
DEFAULT_PORTS = {"json": 12350, "kinect": 12345, "mediapipe": 12346, "speech": 12347}
STREAMS = tuple(DEFAULT_PORTS)
#: the largest datagram parsed (bytes); larger ones are counted as ``oversize`` unread.  A full
#: 25-joint Creepy Tracker body is ~1.5 kB, a JSON state with both hands' landmarks ~3 kB.
MAX_PACKET_BYTES = 32 * 1024


@dataclass
class _Order:
    """Duplicate / out-of-order / sender-restart check for one stream.

    A ``seq`` (or, without one, ``t``) that repeats is a ``duplicate``; one a little behind the
    last (within ``window``) is ``out_of_order``.  One far behind (more than ``window`` seqs,
    or ``window_t`` seconds of ``t``), or behind at all after ``silence_s`` without packets, is
    the sender restarting: accepted, and :meth:`check` returns True so the caller counts it.
    """

    window: int = 64
    window_t: float = 2.0
    silence_s: float = 1.0
    last_seq: int | None = None
    last_t: float | None = None
    last_arrival: float | None = None
    recent: deque = field(default_factory=lambda: deque(maxlen=8))

    def check(self, pkt: Packet, digest: bytes, arrival: float) -> bool:
        silent = self.last_arrival is not None and arrival - self.last_arrival >= self.silence_s
        if pkt.seq is not None and self.last_seq is not None:
            if pkt.seq < self.last_seq and (self.last_seq - pkt.seq > self.window or silent):
                return True
            if pkt.seq == self.last_seq:
                raise PacketError("duplicate", f"seq {pkt.seq}")
            if pkt.seq < self.last_seq:
                raise PacketError("duplicate" if digest in self.recent else "out_of_order", f"seq {pkt.seq}")
        elif pkt.seq is None and pkt.t is not None and self.last_t is not None:
            if pkt.t < self.last_t and (self.last_t - pkt.t > self.window_t or silent):
                return True
            if pkt.t == self.last_t:
                raise PacketError("duplicate", f"t {pkt.t}")
            if pkt.t < self.last_t:
                raise PacketError("out_of_order", f"t {pkt.t}")
        return False

    def accept(self, pkt: Packet, digest: bytes, arrival: float) -> None:
        if pkt.seq is not None:
            self.last_seq = pkt.seq
        if pkt.t is not None:
            self.last_t = pkt.t
        self.last_arrival = arrival
        self.recent.append(digest)


class UdpInstructorSource:
    """Instructor frames from UDP sensors (see the module docstring)."""

    def __init__(self, json_port: int | None = DEFAULT_PORTS["json"], kinect_port: int | None = DEFAULT_PORTS["kinect"],
                 mediapipe_port: int | None = DEFAULT_PORTS["mediapipe"], speech_port: int | None = DEFAULT_PORTS["speech"],
                 host: str = "127.0.0.1", calibration: KinectCalibration | str | None = None,
                 mirror_handedness: bool = False, hand_stale_s: float = 0.25, clock=time.monotonic,
                 bind: bool = True, max_packet: int = MAX_PACKET_BYTES, queue_size: int = 1024,
                 restart_window: int = 64, restart_silence_s: float = 1.0, parse_share: float = 0.3,
                 plausibility=None):
        self.host = host
        self.calibration = KinectCalibration.load(calibration) if isinstance(calibration, str) else (calibration or KinectCalibration())
        self.mirror_handedness = mirror_handedness
        self.hand_stale_s = hand_stale_s
        self.max_packet = int(max_packet)
        self.parse_share = float(parse_share)
        self._clock = clock
        self._t0 = clock()
        self._socks: dict[str, socket.socket] = {}
        self.ports: dict[str, int] = {}
        wanted = {"json": json_port, "kinect": kinect_port, "mediapipe": mediapipe_port, "speech": speech_port}
        if bind:
            for name, port in wanted.items():
                if port is None:
                    continue
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                try:
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
                    s.bind((host, int(port)))
                except OSError as err:
                    s.close()
                    self.close()
                    raise UserError(f"cannot listen for {name} packets on {host}:{port}: {err.strerror} "
                                    f"(choose another port, or 0 for any free one)") from None
                for opt in (_SO_TIMESTAMPNS, _SO_RXQ_OVFL):
                    if opt is not None:
                        try:
                            s.setsockopt(socket.SOL_SOCKET, opt, 1)
                        except OSError:
                            pass
                s.setblocking(False)
                self._socks[name] = s
                self.ports[name] = s.getsockname()[1]
        self._order = {name: _Order(window=restart_window, silence_s=restart_silence_s) for name in STREAMS}
        if plausibility is None or not isinstance(plausibility, PlausibilityGate):
            plausibility = PlausibilityGate(plausibility)
        self.gate = plausibility
        self._counts = {"received": 0, "accepted": 0, "dropped": 0, **{r: 0 for r in REASONS},
                        "sender_restarts": 0, "frames_lost": 0, "kernel_dropped": 0}
        self._kernel_seen: dict[str, int] = {}
        self._by_stream = {name: {"received": 0, "accepted": 0, "dropped": 0} for name in STREAMS}
        self._hands: tuple[float, Packet] | None = None
        self._pending: list[Utterance] = []
        self._pending_since: float | None = None
        self._last_joints: tuple[float, dict] | None = None
        self._last_t = 0.0
        self._last_emit = -1.0
        self._out: list[InstructorState] = []
        # reader thread -> poll(): a bounded queue of frames
        self._queue: deque[InstructorState] = deque()
        self._queue_size = int(queue_size)
        self._lock = threading.Lock()
        self._ready = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if self._socks:
            self._wake_r, self._wake_w = socket.socketpair()
            self._wake_r.setblocking(False)
            self._thread = threading.Thread(target=self._read_loop, name="udp-instructor-reader", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ clock & stats
    def now(self) -> float:
        """Seconds on this source's clock (frame stamps are on it)."""
        return self._clock() - self._t0

    @property
    def stats(self) -> dict:
        """Counts: received = accepted + dropped; dropped = the sum over :data:`REASONS`.
        Counted besides: ``sender_restarts`` (accepted packets that restarted a sender's
        ``seq``), ``frames_lost`` (frames the queue had no room for) and ``kernel_dropped``
        (datagrams the kernel dropped before we could read them, where it reports them)."""
        with self._lock:
            out = dict(self._counts)
            out["by_stream"] = {k: dict(v) for k, v in self._by_stream.items()}
        return out

    # ------------------------------------------------------------------ input path
    def feed(self, stream: str, data: bytes, t: float | None = None) -> None:
        """Handle one datagram of ``stream`` that arrived at ``t`` (default: now)."""
        if stream not in STREAMS:
            raise ValueError(f"unknown stream {stream!r}")
        t = self.now() if t is None else t
        t = max(t, self._last_t)
        if len(data) > self.max_packet:  # the cap comes before any parsing
            self._drop(stream, "oversize")
            return
        try:
            pkt = self._parse(stream, data)
            digest = _digest(data)
            restart = self._order[stream].check(pkt, digest, t)
            if pkt.joints:
                why = self.gate.check(t, pkt.joints)
                if why is not None:
                    raise PacketError("implausible", why)
        except PacketError as err:
            self._drop(stream, err.reason)
            return
        except Exception:  # a parser bug must not take the session down: count it as malformed
            self._drop(stream, "malformed")
            return
        if restart or (pkt.kind == "state" and pkt.joints == {}):
            self.gate.reset()  # a restarted sender, or nobody in view: the next body is a new track
        self._order[stream].accept(pkt, digest, t)
        with self._lock:  # counts change together: stats never sees received != accepted + dropped
            self._counts["received"] += 1
            self._counts["accepted"] += 1
            self._counts["sender_restarts"] += restart
            self._by_stream[stream]["received"] += 1
            self._by_stream[stream]["accepted"] += 1
        self._last_t = t
        self._use(pkt, t)

    def _drop(self, stream: str, reason: str) -> None:
        with self._lock:
            for key in ("received", "dropped", reason):
                self._counts[key] += 1
            self._by_stream[stream]["received"] += 1
            self._by_stream[stream]["dropped"] += 1

    def _parse(self, stream: str, data: bytes) -> Packet:
        if stream == "json":
            return parse_json(data)
        if stream == "kinect":
            return parse_kinect(data, self.calibration)
        if stream == "mediapipe":
            return parse_mediapipe(data, self.mirror_handedness)
        return parse_speech(data)

    def _use(self, pkt: Packet, t: float) -> None:
        for text, start, end, intent in pkt.utterances:
            dur = (end - start) if start is not None and end is not None else 0.0
            # sender clocks differ from ours: keep the duration, end it on arrival
            self._pending.append(Utterance(text, max(0.0, t - dur), t, intent))
            if self._pending_since is None:
                self._pending_since = t
        if pkt.kind == "hands":
            self._hands = (t, pkt)
            return
        if pkt.kind == "state" and pkt.joints is not None:
            self._emit(t, pkt)

    def _emit(self, t: float, pkt: Packet | None) -> None:
        joints = dict(pkt.joints) if pkt is not None and pkt.joints is not None else {}
        if pkt is not None:
            self._last_joints = (t, joints)
        landmarks = dict(pkt.landmarks) if pkt is not None else {}
        pointing = dict(pkt.pointing) if pkt is not None else {}
        size = pkt.image_size if pkt is not None and pkt.image_size else (1280, 720)
        if self._hands is not None and t - self._hands[0] <= self.hand_stale_s:
            hp = self._hands[1]
            for s, v in hp.landmarks.items():
                landmarks.setdefault(s, v)
            for s, v in hp.pointing.items():
                pointing.setdefault(s, v)
            size = hp.image_size or size
        head_dir = pkt.head_direction if pkt is not None else None
        self._last_emit = t
        self._out.append(InstructorState(t=t, joints=joints, head_direction=head_dir, landmarks=landmarks,
                                         utterances=tuple(self._pending), image_size=size, pointing=pointing))
        self._pending, self._pending_since = [], None

    def _flush(self, t: float) -> None:
        """Hands or speech without a skeleton stream still make frames (with the last joints
        while they are fresh), so pointing and speech work on their own."""
        fresh = self._last_joints is not None and t - self._last_joints[0] <= self.hand_stale_s
        joints = dict(self._last_joints[1]) if fresh else {}
        last_out = self._out[-1].t if self._out else self._last_emit
        if self._pending and (not fresh or t - (self._pending_since or t) >= 0.05):
            self._emit_plain(t, joints)
        elif not fresh and self._hands is not None and self._hands[0] > last_out:
            self._emit_plain(t, joints)

    def _emit_plain(self, t: float, joints: dict) -> None:
        keep = self._last_joints
        self._emit(t, Packet("state", joints=joints))
        self._last_joints = keep
        self._last_t = max(self._last_t, t)  # stamps stay in order with the datagrams after it

    # ------------------------------------------------------------------ reader thread
    def _read_loop(self) -> None:
        # Only this thread parses and touches the parse state; the lock guards the queue.
        _lower_priority(READER_NICE)
        socks = {s: name for name, s in self._socks.items()}
        watch = list(socks) + [self._wake_r]
        window_start, busy = self._clock(), 0.0
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select(watch, [], [], 0.02)
            except (OSError, ValueError):  # closed under us
                break
            for s in ready:
                if s is self._wake_r:
                    continue
                name = socks[s]
                for _ in range(64):
                    try:
                        data, arrival, lost = _receive(s, self._clock)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        break
                    if lost is not None:
                        self._kernel_drops(name, lost)
                    now = self._clock()
                    if now - window_start > 0.2:
                        window_start, busy = now, 0.0
                    if busy > self.parse_share * max(now - window_start, 0.02):
                        self._drop(name, "flood")
                        continue
                    self.feed(name, data, arrival - self._t0)
                    if self._out:
                        with self._lock:
                            self._hand_over()
                    busy += self._clock() - now
            self._flush(self.now())
            if self._out:
                with self._lock:
                    self._hand_over()

    def _kernel_drops(self, name: str, total: int) -> None:
        """The socket's count of datagrams the kernel dropped (its buffer was full)."""
        seen = self._kernel_seen.get(name, 0)
        if total > seen:
            with self._lock:
                self._counts["kernel_dropped"] += total - seen
            self._kernel_seen[name] = total

    def _hand_over(self) -> None:
        """Move made frames to the queue (lock held); the oldest go when it is full."""
        if not self._out:
            return
        self._queue.extend(self._out)
        self._out = []
        over = len(self._queue) - self._queue_size
        for _ in range(max(0, over)):
            self._queue.popleft()
            self._counts["frames_lost"] += 1
        self._ready.notify_all()

    # ------------------------------------------------------------------ output
    def poll(self, t: float | None = None, timeout: float = 0.0) -> list[InstructorState]:
        """The frames that arrived since the last poll, oldest first, each stamped with its
        arrival on :meth:`now`'s clock; with ``t``, only those that arrived by ``t`` (the rest
        wait for a later poll).  ``timeout`` waits up to that long for a first frame.  Never
        reads or parses: the reader thread has done that."""
        with self._lock:
            if not self._queue and timeout > 0 and self._thread is not None:
                self._ready.wait_for(lambda: bool(self._queue), timeout)
            if self._thread is None:  # no sockets: frames made by feed()
                self._flush(self.now())
                self._hand_over()
            if t is None:
                out = list(self._queue)
                self._queue.clear()
            else:
                out = []
                while self._queue and self._queue[0].t <= t:
                    out.append(self._queue.popleft())
        return out

    def take(self) -> list[InstructorState]:
        """Frames made by :meth:`feed` calls since the last take/poll (no socket read)."""
        with self._lock:
            self._flush(self._last_t)
            self._hand_over()
            out = list(self._queue)
            self._queue.clear()
        return out

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            try:
                self._wake_w.send(b"x")
            except OSError:
                pass
            if self._thread is not threading.current_thread():
                self._thread.join(2.0)
            for s in (self._wake_r, self._wake_w):
                s.close()
            self._thread = None
        for s in self._socks.values():
            try:
                s.close()
            except OSError:
                pass
        self._socks.clear()

    def __enter__(self) -> "UdpInstructorSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SessionStamps:
    """Puts a source's arrival stamps on a session clock: ``t_session = t_source + offset``.

    The offset is fixed at the first :meth:`map` (the session time ``t`` of that poll, against
    the source's :meth:`~UdpInstructorSource.now`), so frames keep their true spacing; each stamp
    is clamped into ``(previous stamp, t]``, so a session running late never gets frames from
    its future, and stamps stay ordered.  After a pause, :meth:`rebase` re-anchors::

        stamps = SessionStamps(udp)
        frames = stamps.map(udp.poll(), t)     # in a session's poll(t)
    """

    def __init__(self, source: "UdpInstructorSource"):
        self.source = source
        self.offset: float | None = None
        self._last = -float("inf")

    def rebase(self, t: float) -> None:
        """Session time ``t`` is now (e.g. after a pause): anchor the offset again."""
        self.offset = t - self.source.now()

    def map(self, frames: list[InstructorState], t: float) -> list[InstructorState]:
        import dataclasses

        if self.offset is None:
            self.rebase(t)
        out = []
        for f in frames:
            ts = min(t, max(self._last, f.t + self.offset))
            self._last = ts
            out.append(dataclasses.replace(f, t=ts))
        return out


#: the reader thread runs this much nicer than the process (Linux: per thread), so under a flood
#: the CPU goes to the control loop first
READER_NICE = 5


def _lower_priority(nice: int) -> None:
    import os

    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + nice)
    except (AttributeError, OSError):
        pass


def _digest(data: bytes) -> bytes:
    import hashlib

    return hashlib.blake2b(data, digest_size=8).digest()


_LINUX = sys.platform.startswith("linux")
#: the kernel's receive time of each datagram (Python's socket module lacks the name; 35 on Linux)
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if _LINUX else None)
#: Linux: a datagram queued after drops carries the socket's count of kernel drops (40 there)
_SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40 if _LINUX else None)
_ANC_SPACE = socket.CMSG_SPACE(16) + socket.CMSG_SPACE(4) if hasattr(socket, "CMSG_SPACE") else 0


def _receive(sock: socket.socket, clock) -> tuple[bytes, float, int | None]:
    """One datagram, its arrival on ``clock`` and the socket's kernel-drop count (or None).

    The arrival is the kernel's receive time where the socket gives it (``SO_TIMESTAMPNS``,
    mapped onto ``clock`` by its age), else the time of the read."""
    if _SO_TIMESTAMPNS is None or not _ANC_SPACE:
        return sock.recv(MAX_RECV), clock(), None
    data, anc, _flags, _addr = sock.recvmsg(MAX_RECV, _ANC_SPACE)
    now, wall = clock(), time.time()
    arrival, lost = now, None
    for level, kind, raw in anc:
        if level != socket.SOL_SOCKET:
            continue
        if kind == _SO_TIMESTAMPNS and len(raw) >= 16:
            sec, nsec = struct.unpack("qq", raw[:16])
            arrival = now - min(max(wall - (sec + nsec * 1e-9), 0.0), 10.0)
        elif kind == _SO_RXQ_OVFL and len(raw) >= 4:
            lost = struct.unpack("I", raw[:4])[0]
    return data, arrival, lost


MAX_RECV = 65536


def send_state(sock: socket.socket, addr, state: InstructorState, seq: int | None = None) -> None:
    """Send one state in our schema (a helper for senders and tests)."""
    import json

    d = state.to_dict()
    d = {k: v for k, v in d.items() if v not in (None, [], {})}
    d["type"] = "state"
    if seq is not None:
        d["seq"] = seq
    sock.sendto(json.dumps(d).encode(), addr)


def kinect_text(state: InstructorState, calibration: KinectCalibration | None = None) -> bytes:
    """Render a state's joints as Creepy Tracker ``name=x:y:z`` text (for senders and tests)."""
    from .formats import KINECT_NAMES

    cal = calibration or KinectCalibration()
    rev = {v: k for k, v in KINECT_NAMES.items() if k != "spineShoulder"}
    toks = []
    for name, p in state.joints.items():
        if name in rev:
            q = cal.to_kinect(np.asarray(p, float))
            toks.append(f"{rev[name]}={q[0]:.4f}:{q[1]:.4f}:{q[2]:.4f}")
    return ("Body/" + "/".join(toks)).encode()
