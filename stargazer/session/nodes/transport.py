"""Message buses that connect the stages: in-process (the default) or Eclipse Zenoh.

Every message is a JSON object published on a *topic*; on Zenoh the key expression is
``{prefix}/{topic}`` (prefix defaults to ``stargazer/default``)::

    bus = ZenohBus(prefix="stargazer/lab1", listen=["tcp/127.0.0.1:7447"])
    bus.subscribe("robot/state", lambda topic, msg: print(msg["q"]))
    bus.publish("plan", {"t": 1.0, "q": [...], "dq": [...]})
    bus.stats        # {"published": 1, "received": 0, "dropped_malformed": 0}

Key expressions (see ``TOPICS``) are documented in the README.  A payload that is not a JSON
object is counted in ``stats["dropped_malformed"]`` and dropped, never delivered.
"""

from __future__ import annotations

import json
import threading
from collections import Counter, defaultdict
from typing import Callable, Protocol

import numpy as np

#: topic -> (producer -> consumers, payload)
TOPICS: dict[str, str] = {
    "instructor": "sensors -> director: InstructorState.to_dict(), 30 Hz",
    "cues": "director -> monitor: Cues.to_dict() per tick",
    "shot": "director -> monitor: {t, shot, kind, modifiers, movement, cue} on change",
    "tick": "director -> monitor: TickSnapshot.to_dict() per tick",
    "plan": "director -> robot: {t, q, dq, dt, status, seq[, trajectory]} per planner cycle (10 Hz)",
    "robot/state": "robot -> director, monitor: {t, q, dq} at 100 Hz",
    "control": "monitor -> director: {kind: pause|step|inject|reload, ...}",
    "heartbeat": "every node: {node, t} at 2 Hz (liveness; the watchdog reads it)",
    # added for the nodes (stargazer node ..., see NODES.md)
    "clock": "sensors -> director: {t, seq, run, expected, duration[, end]} closes each director tick (lockstep)",
    "tree": "director -> monitor: Director.tree_structure() at start, after reloads, and every 2 s",
    "event": "director -> monitor: {t, kind, message} session events (stops, reloads, errors)",
    "sensing": "sensors -> monitor: {t, seq, jpeg} the sensing camera's picture, what it sensed drawn on "
               "(base64 JPEG, --camera only, 5 Hz; dropped under congestion)",
}

#: topics whose messages give way under congestion (pictures): a slow link drops them, never blocks
LOSSY_TOPICS = frozenset({"sensing"})

Callback = Callable[[str, dict], None]


def _jsonable(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.bool_):
        return bool(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def encode(msg: dict) -> bytes:
    return json.dumps(msg, default=_jsonable, separators=(",", ":")).encode()


def decode(payload: bytes) -> dict | None:
    """The JSON object in ``payload``, or None when it is malformed."""
    try:
        msg = json.loads(payload)
    except (ValueError, UnicodeDecodeError):
        return None
    return msg if isinstance(msg, dict) else None


class Bus(Protocol):
    stats: Counter

    def publish(self, topic: str, msg: dict) -> None: ...

    def subscribe(self, topic: str, callback: Callback) -> None: ...

    def close(self) -> None: ...


class LocalBus:
    """Synchronous in-process delivery; a callback runs inside ``publish``."""

    def __init__(self) -> None:
        self._subs: dict[str, list[Callback]] = defaultdict(list)
        self.stats: Counter = Counter()

    def publish(self, topic: str, msg: dict) -> None:
        self.stats["published"] += 1
        for cb in self._subs.get(topic, ()):
            self.stats["received"] += 1
            cb(topic, msg)

    def subscribe(self, topic: str, callback: Callback) -> None:
        self._subs[topic].append(callback)

    def close(self) -> None:
        self._subs.clear()


class ZenohBus:
    """A Zenoh peer.  ``listen``/``connect`` are Zenoh endpoints such as ``tcp/127.0.0.1:7447``.

    Multicast scouting is off by default so nodes only find the peers they are told about
    (set ``scouting=True`` on a trusted LAN), and a peer listens only on ``listen``.
    ``secure`` (:class:`~stargazer.session.nodes.security.Credentials`) runs it over TLS with
    mutual authentication and the take's access rules (``security.acl``).  Delivery is reliable and, for the topics that
    carry decisions, blocking under congestion, so no shot decision is lost; pictures
    (:data:`LOSSY_TOPICS`) are dropped under congestion instead.
    """

    def __init__(
        self,
        prefix: str = "stargazer/default",
        listen: list[str] | None = None,
        connect: list[str] | None = None,
        scouting: bool = False,
        secure=None,
    ) -> None:
        import zenoh

        from .security import default_listen, zenoh_settings

        self._zenoh = zenoh
        cfg = zenoh.Config()
        cfg.insert_json5("mode", '"peer"')
        cfg.insert_json5("scouting/multicast/enabled", "true" if scouting else "false")
        # peers find each other through the one they connect to (gossip) and then connect directly,
        # so each listens somewhere: on loopback when its peers are on loopback
        cfg.insert_json5("listen/endpoints", json.dumps(listen or default_listen(connect or [], secure is not None)))
        for path, value in zenoh_settings(secure, prefix).items():
            cfg.insert_json5(path, json.dumps(value))
        if connect:
            cfg.insert_json5("connect/endpoints", json.dumps(connect))
            # keep retrying a peer that is not up yet or went away
            cfg.insert_json5("connect/timeout_ms", "-1")
        self.prefix = prefix.rstrip("/")
        self.session = zenoh.open(cfg)
        self._pubs: dict[str, object] = {}
        self._subs: list[object] = []
        self._lock = threading.Lock()
        self.stats: Counter = Counter()
        #: links opened so far, by the peer's identity (its certificate's common name; "plain" without TLS)
        self.peers: Counter = Counter()
        self.identity = None if secure is None else secure.role
        #: the --insecure warnings this node started with (also in its heartbeat: ``insecure``)
        self.warnings: list[str] = []
        self._links = self.session.info.declare_link_events_listener(self._on_link, history=True)

    def _on_link(self, event) -> None:
        if event.kind == self._zenoh.SampleKind.PUT:
            with self._lock:
                self.peers[event.link.auth_identifier or "plain"] += 1

    def key(self, topic: str) -> str:
        return f"{self.prefix}/{topic}"

    def publish(self, topic: str, msg: dict) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            z = self._zenoh
            lossy = topic in LOSSY_TOPICS
            pub = self.session.declare_publisher(
                self.key(topic), congestion_control=z.CongestionControl.DROP if lossy else z.CongestionControl.BLOCK,
                reliability=z.Reliability.BEST_EFFORT if lossy else z.Reliability.RELIABLE,
            )
            self._pubs[topic] = pub
        pub.put(encode(msg))
        self.stats["published"] += 1

    def subscribe(self, topic: str, callback: Callback) -> None:
        n = len(self.prefix) + 1

        def on_sample(sample) -> None:
            msg = decode(sample.payload.to_bytes())
            with self._lock:
                if msg is None:
                    self.stats["dropped_malformed"] += 1
                    return
                self.stats["received"] += 1
            callback(str(sample.key_expr)[n:], msg)

        self._subs.append(self.session.declare_subscriber(self.key(topic), on_sample))

    def close(self) -> None:
        self._links.undeclare()
        for s in self._subs:
            s.undeclare()
        self._subs.clear()
        self._pubs.clear()
        self.session.close()
