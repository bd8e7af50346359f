"""session.mcap: JSON-schema channels, incremental writing, reading a truncated file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stargazer.session.outputs.log import TOPICS, SessionLog, read_log, read_topics


def _write(path, n=300, flush_interval=0.05):
    log = SessionLog(path, flush_interval=flush_interval)
    for i in range(n):
        t = i * 0.1
        log.write("/cues", {"t": t, "flags": {"point": i % 2 == 0}, "points": {"head": np.array([1.7, 0.0, 0.6])}})
        log.write("/robot/command", {"t": t, "dt": 0.001, "q": np.full((100, 7), i * 1e-3).tolist()})
    return log


def test_round_trip_with_json_schemas(tmp_path):
    path = tmp_path / "session.mcap"
    log = _write(path, n=50)
    log.write("/planner", {"t": 5.0, "status": "ok", "cost": float("nan"), "q": np.zeros(7)})
    log.close()
    by = read_topics(path)
    assert len(by["/cues"]) == 50 and len(by["/robot/command"]) == 50
    assert by["/cues"][3]["points"]["head"] == [1.7, 0.0, 0.6]
    assert by["/cues"][3]["flags"]["point"] is False
    assert by["/planner"][0]["cost"] is None  # NaN is not JSON: written as null
    assert np.allclose(by["/robot/command"][7]["q"][99], 7e-3)

    # the file is a well-formed, indexed MCAP that other readers (Foxglove) understand
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert {c.message_encoding for c in summary.channels.values()} == {"json"}
        assert all(s.encoding == "jsonschema" for s in schemas.values())
        assert json.loads(schemas["stargazer.Cues"].data)["properties"]["t"] == {"type": "number"}
        assert summary.statistics.message_count == 101
        assert len(summary.chunk_indexes) > 1  # written in many small chunks, not at the end


def test_every_documented_topic_has_a_schema():
    for topic in ("/instructor", "/cues", "/expected", "/director/tick", "/director/shot", "/planner",
                  "/robot/command", "/robot/state", "/camera/frame", "/session/meta", "/session/event"):
        assert TOPICS[topic]["type"] == "object" and "t" in TOPICS[topic]["properties"]


def test_unfinished_log_reads_up_to_the_last_flush(tmp_path):
    """What a SIGKILL leaves: flushed chunks, no summary, maybe half a chunk."""
    path = tmp_path / "session.mcap"
    log = _write(path, n=300, flush_interval=0.5)  # session-time flush every 0.5 s
    log._file.flush()
    data = path.read_bytes()  # never finished: no footer, no summary
    recs = list(read_log(path))
    assert recs and recs[-1].t >= 29.9 - 0.5 - 0.1
    # cut at many points, including mid-record: the reader stops cleanly, never raises
    last = -1.0
    for cut in np.linspace(20, len(data), 40).astype(int):
        path.write_bytes(data[:cut])
        got = list(read_log(path))
        t_max = max((r.t for r in got), default=-1.0)
        assert t_max >= last  # more bytes never lose messages
        last = t_max
    log.close()


def test_garbage_is_not_a_log(tmp_path):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"not an mcap file at all")
    assert list(read_log(path)) == []


@pytest.mark.parametrize("topic", ["/cues", "/planner"])
def test_topic_filter(tmp_path, topic):
    path = tmp_path / "s.mcap"
    with SessionLog(path) as log:
        log.write("/cues", {"t": 0.0})
        log.write("/planner", {"t": 0.1})
    assert [r.topic for r in read_log(path, [topic])] == [topic]
