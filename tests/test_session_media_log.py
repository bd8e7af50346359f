"""Reading session logs back for the media tools, plus the synthetic-session helpers the other
``test_session_media_*`` tests import (a real MCAP file with JSON-schema channels)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stargazer.session.outputs.tracks import SessionTracks, read_log

NEUTRAL = [-0.0912, 0.2390, 0.1224, -2.0232, -0.0508, 2.5641, 0.8076]


def write_session_mcap(path: Path, records: dict[str, list[dict]]) -> Path:
    """Write ``{topic: [msg]}`` as a JSON-channel MCAP file, messages in time order."""
    try:  # SESSION-CORE's writer, when it exists
        from stargazer.session.outputs.log import SessionLog  # type: ignore

        log = SessionLog(path)
        for topic, msg in sorted(((tp, m) for tp, ms in records.items() for m in ms), key=lambda x: x[1]["t"]):
            log.write(topic, msg)
        log.close()
        return path
    except (ImportError, AttributeError, TypeError):
        pass
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="stargazer-tests")
        schema = w.register_schema(name="json", encoding="jsonschema", data=json.dumps({"type": "object"}).encode())
        chans = {tp: w.register_channel(topic=tp, message_encoding="json", schema_id=schema) for tp in records}
        allm = sorted(((tp, m) for tp, ms in records.items() for m in ms), key=lambda x: x[1]["t"])
        for tp, m in allm:
            ns = int(round(m["t"] * 1e9))
            w.add_message(chans[tp], log_time=ns, publish_time=ns, data=json.dumps(m).encode())
        w.finish()
    return path


def synthetic_session(duration: float = 13.0, fps: float = 30.0):
    """A session with known transitions.  Returns ``(records, expected_cuts)``.

    Shots (``/director/shot`` every 0.1 s): action 0-3, object 3-6, orbit 6-9, instructor 9-11,
    instructor tight 11-end.  After each change the framing error is 0.3 for ``fe_s`` and the arm
    turns joint 1 at 0.5 rad/s for ``move_s`` (the orbit moves all the time, on purpose).
    """
    plan = [  # t, shot, kind, framing, cue, fe_s, move_s
        (0.0, "follow_hands", "action", "normal", None, 0.8, 1.2),
        (3.0, "point", "object", "normal", "point_right", 0.5, 1.0),
        (6.0, "orbit", "orbit", "normal", "two_hand_point", 0.7, 3.0),
        (9.0, "face", "instructor", "normal", "raise_hand", 0.8, 1.2),
        (11.0, "face", "instructor", "tight", "speech_tight", 0.5, 0.6),
    ]
    expected_cuts = [(0.0, 1.2), (3.0, 4.0), (6.0, 6.7), (9.0, 10.2), (11.0, 11.6)]

    def seg(t):
        k = max(i for i, p in enumerate(plan) if p[0] <= t + 1e-9)
        return plan[k]

    rec: dict[str, list[dict]] = {k: [] for k in ("/session/meta", "/director/shot", "/expected", "/planner",
                                                    "/robot/state", "/camera/frame", "/cues")}
    rec["/session/meta"].append({"t": 0.0, "tree": "trees/default.yaml", "scenario": "synthetic",
                                 "backend": "none", "started": "2026-01-01T00:00:00Z"})
    n_tick = int(round(duration * 10))
    for i in range(n_tick + 1):
        t = round(i * 0.1, 6)
        t0, shot, kind, framing, cue, fe_s, move_s = seg(t)
        rec["/director/shot"].append({"t": t, "shot": shot, "kind": kind, "modifiers": {"framing": framing, "angle": "standard"},
                                      "movement": "orbit" if kind == "orbit" else "none",
                                      "cue": cue if abs(t - t0) < 1e-9 else None})
        exp = "action" if 3.0 <= t < 3.3 else seg(t)[2]
        rec["/expected"].append({"t": t, "shot": exp})
        rec["/planner"].append({"t": t, "status": "ok", "solve_ms": 3.0,
                                "framing_error": 0.3 if t - t0 < fe_s else 0.02,
                                "q": NEUTRAL, "dq": [0.0] * 7, "camera_position": [0.4, 0.0, 0.5], "cost": 1.0})
        flags = {"point_right": 3.0 <= t < 5.0, "raise_hand": 8.2 <= t < 9.0, "two_hand_point": 5.8 <= t < 6.5,
                 "speech_tight": 10.8 <= t < 11.1}
        rec["/cues"].append({"t": t, "flags": flags, "points": {}, "values": {}})
    q = list(NEUTRAL)
    for i in range(int(round(duration * 100)) + 1):
        t = round(i * 0.01, 6)
        t0, *_rest, move_s = seg(t)
        dq = [0.5 if t - t0 < move_s - 1e-9 else 0.0] + [0.0] * 6
        rec["/robot/state"].append({"t": t, "q": list(q), "dq": dq})
        q[0] += 0.01 * dq[0]  # joint 1 turns at dq until the next sample
    for i in range(int(round(duration * fps))):
        rec["/camera/frame"].append({"t": i / fps, "index": i, "zoom": 1.0})
    return rec, expected_cuts


def synthetic_video(path: Path, n: int, fps: float = 30.0, size=(160, 90)) -> Path:
    from stargazer.session.outputs.video import VideoRecorder

    with VideoRecorder(path, fps, size) as rec:
        for i in range(n):
            img = np.zeros((size[1], size[0], 3), np.uint8)
            img[:, :, 1] = (i * 7) % 256
            img[: size[1] // 2, (i * 3) % size[0]] = 255
            rec.write(img, i / fps)
    return path


def test_mcap_round_trip_and_forms(tmp_path):
    rec, _ = synthetic_session(duration=2.0)
    path = write_session_mcap(tmp_path / "session.mcap", rec)
    back = read_log(path)
    assert set(back) == {k for k, v in rec.items() if v}
    assert len(back["/robot/state"]) == len(rec["/robot/state"])
    assert back["/director/shot"][5]["shot"] == rec["/director/shot"][5]["shot"]
    # the directory form, the dict form and the (topic, msg) form agree
    assert read_log(tmp_path)["/planner"] == back["/planner"]
    pairs = [(tp, m) for tp, ms in rec.items() for m in ms]
    assert read_log(pairs)["/expected"] == read_log(rec)["/expected"]
    assert list(read_log(path, topics=["/expected"])) == ["/expected"]


def test_truncated_log_reads_up_to_the_cut(tmp_path):
    rec, _ = synthetic_session(duration=6.0)
    path = write_session_mcap(tmp_path / "session.mcap", rec)
    data = path.read_bytes()
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    back = read_log(cut)  # no exception
    assert sum(len(v) for v in back.values()) <= sum(len(v) for v in rec.values())


def test_missing_log_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such session log"):
        read_log(tmp_path)


def test_segments_changes_and_agreement():
    rec, _ = synthetic_session()
    tr = SessionTracks.load(rec)
    kinds = tr.segments("kind")
    assert [s.value for s in kinds] == ["action", "object", "orbit", "instructor"]
    assert kinds[1].t0 == pytest.approx(3.0) and kinds[1].t1 == pytest.approx(6.0)
    assert kinds[-1].t1 == pytest.approx(13.0)
    assert [s.value for s in tr.segments("framing")] == ["normal", "tight"]
    assert [s.value for s in tr.segments("movement")] == ["static", "orbit", "static"]
    assert [round(t, 3) for t, _, _ in tr.shot_changes()] == [0.0, 3.0, 6.0, 9.0, 11.0]
    # expected says action until 3.3 while the director chose object at 3.0: 0.3 s of 13 s disagree
    assert tr.agreement() == pytest.approx(1 - 0.3 / 13.0, abs=1e-6)
    ev = tr.cue_events()
    assert (3.0, "point_right") in [(round(t, 3), n) for t, n in ev]
    assert [n for _, n in ev] == ["point_right", "two_hand_point", "raise_hand", "speech_tight"]
