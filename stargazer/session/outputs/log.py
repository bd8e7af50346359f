"""The session log: ``session.mcap``, JSON messages on JSON-schema channels (Foxglove opens it).

Every message is a JSON object with a ``t`` field (session seconds).  Beside them,
:mod:`.foxglove` writes Foxglove's well-known Protobuf schemas (``foxglove.SceneUpdate``, ...)
through :meth:`SessionLog.write_protobuf`; :func:`read_log` reads the JSON channels only.  The log is written
incrementally: chunks are closed and flushed to the file at least every ``flush_interval``
seconds (of wall time and of session time), so a process killed with SIGKILL leaves a log
that reads back up to its last second::

    with SessionLog("out/session.mcap") as log:
        log.write("/session/meta", {"t": 0.0, "tree": "trees/stargazer.yaml"})
        log.write("/cues", cues.to_dict())

    for rec in read_log("out/session.mcap"):          # tolerates a truncated file
        rec.topic, rec.t, rec.data
    by_topic = read_topics("out/session.mcap", ["/director/shot"])

Topics and their fields are listed in :data:`TOPICS`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

#: topic -> (schema name, JSON schema of its messages)
_NUM = {"type": "number"}
_VEC = {"type": "array", "items": {"type": ["number", "null"]}}
_MAT = {"type": "array", "items": _VEC}


def _obj(title: str, props: dict[str, Any], required: Iterable[str] = ("t",)) -> dict:
    return {"title": title, "type": "object", "properties": {"t": _NUM, **props}, "required": list(required)}


TOPICS: dict[str, dict] = {
    "/session/meta": _obj("stargazer.SessionMeta", {"tree": {"type": "string"}, "scenario": {"type": ["string", "null"]},
                                                      "backend": {"type": "string"}, "started": {"type": "number"},
                                                      "seed": {"type": "integer"}, "source": {"type": "string"}}),
    "/session/event": _obj("stargazer.SessionEvent", {"kind": {"type": "string"}, "message": {"type": "string"}}),
    "/instructor": _obj("stargazer.InstructorState", {"joints": {"type": "object"}, "head_direction": _VEC,
                                                      "landmarks": {"type": "object"}, "utterances": {"type": "array"},
                                                      "image_size": _VEC}),
    "/instructor/truth": _obj("stargazer.InstructorState", {"joints": {"type": "object"}, "head_direction": _VEC,
                                                            "landmarks": {"type": "object"}, "utterances": {"type": "array"},
                                                            "image_size": _VEC}),
    "/cues": _obj("stargazer.Cues", {"flags": {"type": "object"}, "points": {"type": "object"}, "values": {"type": "object"}}),
    "/expected": _obj("stargazer.ExpectedShot", {"shot": {"type": ["string", "null"]}}),
    "/director/tick": _obj("stargazer.TickSnapshot", {"statuses": {"type": "object"}, "blackboard_changes": {"type": "object"}}),
    "/director/shot": _obj("stargazer.Shot", {"shot": {"type": "string"}, "kind": {"type": "string"},
                                              "modifiers": {"type": "object"}, "movement": {"type": "string"},
                                              "cue": {"type": ["string", "null"]}}),
    "/planner": _obj("stargazer.PlannerStep", {"status": {"type": "string"}, "solve_ms": _NUM,
                                              "framing_error": {"type": ["number", "null"]},
                                              "framing_error_actual": {"type": ["number", "null"]},
                                              "framing_error_truth": {"type": ["number", "null"]},
                                              "q": _VEC, "dq": _VEC, "camera_position": _VEC,
                                              "cost": {"type": ["number", "null"]}, "shot": {"type": ["string", "null"]}}),
    "/robot/command": _obj("stargazer.JointCommandBatch", {"q": _MAT, "dq": _MAT, "dt": _NUM}),
    "/robot/state": _obj("stargazer.JointState", {"q": _VEC, "dq": _VEC}),
    "/camera/frame": _obj("stargazer.CameraFrame", {"index": {"type": "integer"}, "zoom": _NUM}),
}
_GENERIC = {"title": "stargazer.Message", "type": "object", "properties": {"t": _NUM}}


def plain(v: Any) -> Any:
    """JSON-ready copy of ``v``: numpy to lists, NaN/inf to None, tuples to lists."""
    if isinstance(v, dict):
        return {str(k): plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return plain(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if v is None or isinstance(v, str):
        return v
    if hasattr(v, "to_dict"):
        return plain(v.to_dict())
    return str(v)


def encode(msg: dict) -> bytes:
    """Strict JSON (no NaN): the fast path for already-plain messages, else :func:`plain` first."""
    try:
        return json.dumps(msg, allow_nan=False, separators=(",", ":")).encode()
    except (TypeError, ValueError):
        return json.dumps(plain(msg), allow_nan=False, separators=(",", ":")).encode()


class SessionLog:
    """Incremental MCAP writer.  ``write(topic, msg)``; ``close()`` writes the summary."""

    def __init__(self, path: str | Path, flush_interval: float = 0.5, chunk_size: int = 512 * 1024):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        try:
            import zstandard  # noqa: F401

            compression = CompressionType.ZSTD
        except ImportError:
            compression = CompressionType.NONE
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=compression)
        self._writer.start(profile="", library="stargazer")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self.flush_interval = float(flush_interval)
        self._last_wall = time.monotonic()
        self._last_t = 0.0
        self._epoch_ns = time.time_ns()
        self.counts: dict[str, int] = {}
        self.closed = False

    def _channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            schema = TOPICS.get(topic, _GENERIC)
            sid = self._writer.register_schema(name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode())
            cid = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            self._channels[topic] = cid
            self._seq[topic] = 0
        return cid

    def write(self, topic: str, msg: dict) -> None:
        """Append one message; ``msg["t"]`` is its session time (seconds)."""
        if self.closed:
            return
        t = float(msg.get("t", self._last_t) or 0.0)
        self._add(topic, self._channel(topic), t, encode(msg))

    def write_protobuf(self, topic: str, message, t: float) -> None:
        """Append a Protobuf ``message`` (e.g. a ``foxglove.FrameTransforms``) at session time ``t``.

        The channel's schema is the message's ``FileDescriptorSet`` (with its dependencies), as
        Foxglove and the ``mcap`` readers expect for ``protobuf`` channels.
        """
        if self.closed:
            return
        cid = self._channels.get(topic)
        if cid is None:
            desc = message.DESCRIPTOR
            sid = self._schemas.get(desc.full_name)
            if sid is None:
                sid = self._writer.register_schema(name=desc.full_name, encoding="protobuf",
                                                   data=file_descriptor_set(desc).SerializeToString())
                self._schemas[desc.full_name] = sid
            cid = self._writer.register_channel(topic=topic, message_encoding="protobuf", schema_id=sid)
            self._channels[topic] = cid
            self._seq[topic] = 0
        self._add(topic, cid, float(t), message.SerializeToString())

    def stamp_ns(self, t: float) -> int:
        """The log time (ns since the Unix epoch) of session time ``t``: what message timestamps should carry."""
        return self._epoch_ns + int(max(t, 0.0) * 1e9)

    def _add(self, topic: str, cid: int, t: float, data: bytes) -> None:
        stamp = self.stamp_ns(t)
        self._seq[topic] += 1
        self._writer.add_message(channel_id=cid, log_time=stamp, publish_time=stamp, data=data, sequence=self._seq[topic])
        self.counts[topic] = self.counts.get(topic, 0) + 1
        now = time.monotonic()
        if now - self._last_wall >= self.flush_interval or t - self._last_t >= self.flush_interval:
            self.flush()
            self._last_wall = now
            self._last_t = t

    def flush(self) -> None:
        """Close the open chunk and push it to the OS: everything written so far survives a kill."""
        if self.closed:
            return
        finalize = getattr(self._writer, "_Writer__finalize_chunk", None)  # mcap has no public per-chunk flush
        if finalize is not None:
            finalize()
        self._file.flush()

    def close(self) -> None:
        if self.closed:
            return
        self._writer.finish()
        self._file.close()
        self.closed = True

    def __enter__(self) -> "SessionLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def file_descriptor_set(descriptor):
    """The ``FileDescriptorSet`` of a Protobuf message descriptor and every file it imports."""
    from google.protobuf.descriptor_pb2 import FileDescriptorSet

    fds = FileDescriptorSet()
    seen: set[str] = set()

    def add(fd) -> None:
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            add(dep)
        fd.CopyToProto(fds.file.add())  # dependencies first

    add(descriptor.file)
    return fds


@dataclass(frozen=True)
class Record:
    topic: str
    t: float
    data: dict


class _Strict:
    """File wrapper whose short reads raise, so a truncated record ends the stream cleanly."""

    def __init__(self, f):
        self._f = f

    def read(self, n: int = -1) -> bytes:
        from mcap.exceptions import EndOfFile

        data = self._f.read(n)
        if n is not None and n >= 0 and len(data) < n:
            raise EndOfFile()
        return data


def read_records(path: str | Path) -> Iterator[tuple[Any, Any, Any]]:
    """``(channel, schema or None, message)`` MCAP records of ``path`` in file order; stops quietly
    where a killed writer left off (the last complete chunk), whatever the channels' encodings."""
    import struct

    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    channels: dict[int, Any] = {}
    schemas: dict[int, Any] = {}
    with open(path, "rb") as f:
        reader = StreamReader(_Strict(f), validate_crcs=True)
        it = reader.records
        while True:
            try:
                rec = next(it)
            except StopIteration:
                return
            except (McapError, struct.error, ValueError, EOFError, OSError):
                return  # truncated or damaged tail
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is not None:
                    yield ch, schemas.get(ch.schema_id), rec


def read_log(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[Record]:
    """JSON messages of ``path`` in file order (other encodings are skipped); tolerates a truncated file."""
    wanted = set(topics) if topics is not None else None
    for ch, _, rec in read_records(path):
        if ch.message_encoding != "json" or (wanted is not None and ch.topic not in wanted):
            continue
        try:
            data = json.loads(rec.data)
        except ValueError:
            continue
        if isinstance(data, dict):
            yield Record(ch.topic, float(data.get("t", 0.0) or 0.0), data)


def read_topics(path: str | Path, topics: Iterable[str] | None = None) -> dict[str, list[dict]]:
    """``{topic: [message, ...]}`` for the whole (possibly truncated) log."""
    out: dict[str, list[dict]] = {}
    for rec in read_log(path, topics):
        out.setdefault(rec.topic, []).append(rec.data)
    return out
