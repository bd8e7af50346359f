"""Network cue input: instructor frames over UDP, in our JSON schema or the prototype's formats.

One socket per stream, bound to 127.0.0.1 unless told otherwise; a port of ``0`` picks a
free one, ``None`` disables the stream.  Defaults are the prototype's ports, so its sensor
workstation drives us unchanged (point it at this machine)::

    src = UdpCueSource(json_port=0, kinect_port=0, mediapipe_port=0, speech_port=0)
    src.ports                       # {'json': 50211, 'kinect': 50212, ...}
    states = src.poll()             # InstructorState frames that arrived since the last poll
    src.stats                       # {'received': 10, 'accepted': 9, 'dropped': 1, 'malformed': 1, ...}
    src.close()

Streams: ``json`` (:data:`~stargazer.cues.formats.STATE_SCHEMA`: states and utterances),
``kinect`` (``name=x:y:z`` text, mapped through a :class:`KinectCalibration`), ``mediapipe``
(``{"handedness": [...]}``: which hands point, optionally raw landmarks) and ``speech``
(``{"shotType": ...}``).  A skeleton packet (json state or kinect) makes one frame; the latest
hand packet (if younger than ``hand_stale_s``) and pending utterances ride along.  Frames are
stamped with their arrival time on this source's clock.

Bad packets -- oversize, malformed, truncated, non-finite, out-of-range, duplicated or
out-of-order -- are counted by reason in :attr:`stats` and dropped; they never reach a
detector.  :meth:`feed` is the exact path a received datagram takes (used by the fuzz test).
"""

from __future__ import annotations

import hashlib
import select
import socket
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..errors import UserError
from .formats import REASONS, KinectCalibration, Packet, PacketError, parse_json, parse_kinect, parse_mediapipe, parse_speech
from .state import InstructorState, Utterance

#: the prototype's ports (skeleton 12345, MediaPipe 12346, speech 12347); ours next to them
DEFAULT_PORTS = {"json": 12350, "kinect": 12345, "mediapipe": 12346, "speech": 12347}
STREAMS = tuple(DEFAULT_PORTS)


@dataclass
class _Order:
    """Duplicate / out-of-order check for one stream."""

    last_seq: int | None = None
    last_t: float | None = None
    recent: deque = field(default_factory=lambda: deque(maxlen=8))

    def check(self, pkt: Packet, digest: bytes, dedupe_payload: bool) -> None:
        if pkt.seq is not None:
            if self.last_seq is not None and pkt.seq == self.last_seq:
                raise PacketError("duplicate", f"seq {pkt.seq}")
            if self.last_seq is not None and pkt.seq < self.last_seq:
                raise PacketError("duplicate" if digest in self.recent else "out_of_order", f"seq {pkt.seq}")
        elif pkt.t is not None:
            if self.last_t is not None and pkt.t == self.last_t:
                raise PacketError("duplicate", f"t {pkt.t}")
            if self.last_t is not None and pkt.t < self.last_t:
                raise PacketError("out_of_order", f"t {pkt.t}")
        elif dedupe_payload and digest in self.recent:
            raise PacketError("duplicate", "same payload as a recent packet")

    def accept(self, pkt: Packet, digest: bytes) -> None:
        if pkt.seq is not None:
            self.last_seq = pkt.seq
        if pkt.t is not None:
            self.last_t = pkt.t
        self.recent.append(digest)


class UdpCueSource:
    def __init__(self, json_port: int | None = DEFAULT_PORTS["json"], kinect_port: int | None = DEFAULT_PORTS["kinect"],
                 mediapipe_port: int | None = DEFAULT_PORTS["mediapipe"], speech_port: int | None = DEFAULT_PORTS["speech"],
                 host: str = "127.0.0.1", calibration: KinectCalibration | str | None = None,
                 mirror_handedness: bool = False, hand_stale_s: float = 0.25, clock=time.monotonic,
                 bind: bool = True):
        self.host = host
        self.calibration = KinectCalibration.load(calibration) if isinstance(calibration, str) else (calibration or KinectCalibration())
        self.mirror_handedness = mirror_handedness
        self.hand_stale_s = hand_stale_s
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
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
                    s.bind((host, int(port)))
                except OSError as err:
                    s.close()
                    self.close()
                    raise UserError(f"cannot listen for {name} packets on {host}:{port}: {err.strerror} "
                                    f"(choose another port, or 0 for any free one)") from None
                s.setblocking(False)
                self._socks[name] = s
                self.ports[name] = s.getsockname()[1]
        self._order = {name: _Order() for name in STREAMS}
        self._counts = {"received": 0, "accepted": 0, "dropped": 0, **{r: 0 for r in REASONS}}
        self._by_stream = {name: {"received": 0, "accepted": 0, "dropped": 0} for name in STREAMS}
        self._hands: tuple[float, Packet] | None = None
        self._pending: list[Utterance] = []
        self._pending_since: float | None = None
        self._last_joints: tuple[float, dict] | None = None
        self._last_t = 0.0
        self._last_emit = -1.0
        self._out: list[InstructorState] = []

    # ------------------------------------------------------------------ clock & stats
    def now(self) -> float:
        return self._clock() - self._t0

    @property
    def stats(self) -> dict:
        """Counts: received = accepted + dropped; dropped = the sum over :data:`REASONS`."""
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
        self._counts["received"] += 1
        self._by_stream[stream]["received"] += 1
        try:
            pkt = self._parse(stream, data)
            digest = hashlib.blake2b(data, digest_size=8).digest()
            self._order[stream].check(pkt, digest, dedupe_payload=stream == "kinect" and bool(pkt.joints))
        except PacketError as err:
            self._drop(stream, err.reason)
            return
        except Exception:  # a parser bug must not take the session down: count it as malformed
            self._drop(stream, "malformed")
            return
        self._order[stream].accept(pkt, digest)
        self._counts["accepted"] += 1
        self._by_stream[stream]["accepted"] += 1
        self._last_t = t
        self._use(pkt, t)

    def _drop(self, stream: str, reason: str) -> None:
        self._counts["dropped"] += 1
        self._counts[reason] += 1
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

    # ------------------------------------------------------------------ sockets
    def poll(self, max_packets: int = 100000) -> list[InstructorState]:
        """Read every datagram waiting on the sockets; return the frames they made."""
        n = 0
        socks = list(self._socks.items())
        while socks and n < max_packets:
            ready, _, _ = select.select([s for _, s in socks], [], [], 0)
            if not ready:
                break
            for name, s in socks:
                if s not in ready:
                    continue
                for _ in range(256):
                    try:
                        data = s.recv(MAX_RECV)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        break
                    self.feed(name, data)
                    n += 1
        self._flush(self.now())
        out, self._out = self._out, []
        return out

    def take(self) -> list[InstructorState]:
        """Frames made by :meth:`feed` calls since the last take/poll (no socket read)."""
        self._flush(self._last_t)
        out, self._out = self._out, []
        return out

    def close(self) -> None:
        for s in self._socks.values():
            try:
                s.close()
            except OSError:
                pass
        self._socks.clear()

    def __enter__(self) -> "UdpCueSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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
