"""UDP cue input: formats, real sockets on loopback, and a 100,000-packet fuzz test."""

import json
import random
import socket
import time

import numpy as np
import pytest

from stargazer.cues.formats import REASONS, KinectCalibration
from stargazer.cues.udp import UdpInstructorSource, kinect_text
from stargazer.sim.instructor import SimulatedInstructor
from stargazer.sim.scenario import Scenario


def _truth(t=6.5):
    return SimulatedInstructor(Scenario.load("smoke")).truth(t)


def _check_counts(src):
    s = src.stats
    assert s["received"] == s["accepted"] + s["dropped"]
    assert s["dropped"] == sum(s[r] for r in REASONS)
    return s


def test_prototype_formats_over_real_sockets():
    st = _truth()
    cal = KinectCalibration.prototype()
    with UdpInstructorSource(json_port=0, kinect_port=0, mediapipe_port=0, speech_port=0, calibration=cal) as src:
        assert all(p > 0 for p in src.ports.values())
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        send = lambda stream, data: tx.sendto(data, ("127.0.0.1", src.ports[stream]))
        send("mediapipe", json.dumps({"handedness": ["Right"], "face_found": False, "face_orientation": []}).encode())
        send("speech", b'{"shotType": "close-up"}')
        early = src.poll(timeout=5.0)  # no skeleton yet: hands and speech still make a frame
        assert early and early[0].joints == {} and early[0].pointing["right"] == 1.0
        send("kinect", kinect_text(st, cal))
        frames = list(early)
        deadline = time.monotonic() + 5.0
        while not frames[-1].joints and time.monotonic() < deadline:  # the reader thread delivers it
            frames += src.poll(timeout=0.5)
        time.sleep(0.1)
        frames += src.poll()
        tx.close()
    f = frames[-1]
    assert np.allclose(f.joints["wrist_left"], st.joints["wrist_left"], atol=1e-3)
    assert np.allclose(f.joints["hand_tip_right"], st.joints["hand_tip_right"], atol=1e-3)
    assert f.pointing == {"left": 0.0, "right": 1.0}
    utts = [u for fr in frames for u in fr.utterances]
    assert [u.intent for u in utts] == ["tight"]
    _check_counts(src)


def test_json_schema_states_and_ordering():
    src = UdpInstructorSource(bind=False)
    st = _truth()
    d = st.to_dict()
    d.pop("head_direction")
    src.feed("json", json.dumps({**d, "seq": 1}).encode(), t=1.0)
    src.feed("json", json.dumps({**d, "seq": 1}).encode(), t=1.1)     # duplicate
    src.feed("json", json.dumps({**d, "seq": 0}).encode(), t=1.2)     # out of order
    src.feed("json", json.dumps({**d, "seq": 2, "joints": {"head": [1, float("nan"), 0]}}).replace("NaN", "NaN").encode(), t=1.3)
    src.feed("json", json.dumps({**d, "seq": 3, "joints": {"head": [1, 50, 0]}}).encode(), t=1.4)
    src.feed("json", json.dumps({**d, "seq": 4})[:-9].encode(), t=1.5)  # truncated
    src.feed("json", b'{"type": "utterance", "text": "look from the top", "start": 0, "end": 1.2}', t=1.6)
    src.feed("json", json.dumps({**d, "seq": 5}).encode(), t=1.7)
    frames = src.take()
    s = _check_counts(src)
    assert [round(f.t, 1) for f in frames] == [1.0, 1.7]
    assert frames[1].utterances[0].text == "look from the top"
    assert (s["duplicate"], s["out_of_order"], s["nan"], s["out_of_range"], s["truncated"]) == (1, 1, 1, 1, 1)
    assert np.allclose(frames[0].landmarks["right"], st.landmarks["right"], atol=0.01)


def _mutations(rng, seeds):
    ops = ["flip", "truncate", "insert", "delete", "dup", "nan", "swap", "garbage", "empty", "huge_num", "deep"]
    while True:
        base = rng.choice(seeds)
        op = rng.choice(ops)
        b = bytearray(base)
        if op == "flip" and b:
            for _ in range(rng.randint(1, 6)):
                i = rng.randrange(len(b))
                b[i] = rng.randrange(256)
        elif op == "truncate" and b:
            b = b[: rng.randrange(len(b))]
        elif op == "insert":
            i = rng.randrange(len(b) + 1)
            b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == "delete" and b:
            i = rng.randrange(len(b))
            del b[i:i + rng.randint(1, 10)]
        elif op == "nan":
            b = bytearray(bytes(b).replace(b"0.", b"NaN", 1).replace(b"1.", b"inf", 1))
        elif op == "swap":
            b = bytearray(bytes(b).replace(b"left", b"LEFT").replace(b":", b"::", 1))
        elif op == "garbage":
            b = bytearray(bytes(rng.randrange(256) for _ in range(rng.randint(0, 200))))
        elif op == "empty":
            b = bytearray()
        elif op == "huge_num":
            b = bytearray(bytes(b).replace(b"1", b"1e308", 1))
        elif op == "deep":
            b = bytearray(b"[" * 5000 + b"]" * 5000)
        yield bytes(b)


def test_fuzz_100k_packets_no_exception_counts_add_up():
    rng = random.Random(1234)
    sim = SimulatedInstructor(Scenario.load("smoke"))
    seeds = {"json": [], "kinect": [], "mediapipe": [], "speech": []}
    for i, t in enumerate(np.linspace(0, 19, 40)):
        st = sim.truth(float(t))
        d = st.to_dict()
        d["seq"] = i
        seeds["json"].append(json.dumps(d).encode())
        seeds["json"].append(json.dumps({"type": "utterance", "seq": i, "text": "closer", "start": 0, "end": 1}).encode())
        seeds["kinect"].append(kinect_text(st))
        seeds["mediapipe"].append(json.dumps({"handedness": rng.choice([[], ["Left"], ["Right", "Left"]]),
                                              "face_found": False, "face_orientation": [],
                                              "hands": [{"handedness": "Left", "landmarks": st.landmarks.get("left", np.zeros((21, 2))).tolist()}]}).encode())
    seeds["speech"] = [json.dumps({"shotType": s}).encode() for s in ("close-up", "overhead", "normal")]
    gens = {k: _mutations(rng, v) for k, v in seeds.items()}
    from stargazer.cues.detectors import CueDetector

    class NoSpeech:
        def classify(self, text):
            return "none"

    det = CueDetector(intent_classifier=NoSpeech())
    # 95,000 through the exact parse path the socket uses ...
    src = UdpInstructorSource(bind=False)
    n_frames = 0
    for i in range(95_000):
        stream = ("json", "kinect", "mediapipe", "speech")[i % 4]
        data = next(gens[stream]) if rng.random() < 0.8 else rng.choice(seeds[stream])
        src.feed(stream, data, t=i * 0.001)
        if i % 50 == 0:
            for f in src.take():
                det.update(f)
                n_frames += 1
    s = _check_counts(src)
    assert s["received"] == 95_000
    assert s["accepted"] > 5_000 and s["dropped"] > 30_000
    assert all(s[r] > 0 for r in ("malformed", "truncated", "schema", "nan", "duplicate", "out_of_order"))
    assert n_frames > 1000
    # ... and 5,000 through real sockets on loopback
    with UdpInstructorSource(json_port=0, kinect_port=0, mediapipe_port=0, speech_port=0) as live:
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent = 0
        for i in range(5_000):
            stream = ("json", "kinect", "mediapipe", "speech")[i % 4]
            data = next(gens[stream])[:60000]
            tx.sendto(data, ("127.0.0.1", live.ports[stream]))
            sent += 1
            if i % 200 == 199:
                time.sleep(0.005)
                for f in live.poll():
                    det.update(f)
        counted = lambda: live.stats["received"] + live.stats["kernel_dropped"]  # noqa: E731
        deadline = time.monotonic() + 20.0
        last = -1
        while counted() < sent and time.monotonic() < deadline:
            for f in live.poll(timeout=0.3):
                det.update(f)
            if live.stats["received"] == last:
                # drained: a datagram queued after kernel drops carries their count, send one more
                tx.sendto(seeds["speech"][0], ("127.0.0.1", live.ports["speech"]))
                sent += 1
            last = live.stats["received"]
        tx.close()
        s2 = _check_counts(live)
    # every datagram was counted: read (and then accepted or dropped), or dropped by the kernel
    # when the reader thread fell behind on this loaded machine
    assert s2["received"] + s2["kernel_dropped"] == sent, s2


# ----------------------------------------------------------------------------- issue #12
def _state_packet(st, seq=None, shift=(0.0, 0.0, 0.0)):
    d = st.to_dict()
    d.pop("head_direction")
    d.pop("t")
    d["joints"] = {k: [x + s for x, s in zip(v, shift)] for k, v in d["joints"].items()}
    if seq is not None:
        d["seq"] = seq
    return json.dumps(d).encode()


def _nonzero(stats):
    return {k: v for k, v in stats.items() if v and k != "by_stream"}


def test_kinect_text_without_tokens_is_one_linear_scan():
    from stargazer.cues import formats

    # the token regex must not start a match inside a word: that is what made it quadratic
    # (`stargazer bench cues` has the timing); text without tokens is malformed, at any size
    assert formats._TOKEN.pattern.startswith("(?<![A-Za-z0-9_])")
    for n in (8000, 32000, 64000):
        try:
            formats.parse_kinect(b"A" * n)
        except formats.PacketError as err:
            assert err.reason == "malformed"
        else:
            raise AssertionError("text without tokens was accepted")
    # names glued to separators still parse as before
    p = formats.parse_kinect(b"id=7;Body/head=0.1:0.2:1.5/leftWrist=0.3:0.1:1.4")
    assert set(p.joints) == {"head", "wrist_left"}


def test_size_cap_comes_before_parsing_for_every_stream():
    src = UdpInstructorSource(bind=False, max_packet=4096)
    st = _truth()
    for stream in ("json", "kinect", "mediapipe", "speech"):
        src.feed(stream, b"A" * 65000, t=1.0)
        src.feed(stream, b"{" + b" " * 5000 + b"}", t=1.0)
    src.feed("json", _state_packet(st, seq=1), t=1.1)
    s = _check_counts(src)
    assert s["oversize"] == 8 and s["accepted"] == 1
    assert [len(f.joints) for f in src.take()] == [len(st.joints)]


def test_restarted_sender_is_accepted_and_counted():
    src = UdpInstructorSource(bind=False)
    st = _truth()
    for i, seq in enumerate((500, 501, 0, 1, 2)):
        src.feed("json", _state_packet(st, seq), t=i / 30)
    assert len(src.take()) == 5
    s = _check_counts(src)
    assert s["accepted"] == 5 and s["sender_restarts"] == 1 and s["dropped"] == 0
    # within the window: still a late or repeated packet
    for i, seq in enumerate((10, 11, 9, 11, 12)):
        src.feed("json", _state_packet(st, seq), t=1 + i / 30)
    s = _check_counts(src)
    assert (s["out_of_order"], s["duplicate"], s["sender_restarts"]) == (1, 1, 1)
    # a small step back after a silence is a restart too
    src.feed("json", _state_packet(st, 1), t=3.0)
    s = _check_counts(src)
    assert s["sender_restarts"] == 2 and s["dropped"] == 2


def test_nobody_in_view_zero_packet_makes_subject_lost():
    from stargazer.cues.detectors import CueDetector
    from stargazer.cues.formats import parse_kinect

    assert parse_kinect(b"0").joints == {} and parse_kinect(b"").joints == {}
    src = UdpInstructorSource(bind=False)
    st = _truth()
    det = CueDetector()
    for i in range(30):
        src.feed("kinect", kinect_text(st) if i < 10 else b"0", t=i / 30)
    frames = src.take()
    cues = [det.update(f) for f in frames]
    assert len(frames) == 30 and all(not f.joints for f in frames[10:])
    assert not cues[9].flags["subject_lost"] and cues[-1].flags["subject_lost"]
    assert _check_counts(src)["dropped"] == 0


def test_still_instructor_is_not_a_duplicate():
    src = UdpInstructorSource(bind=False)
    text = kinect_text(_truth())
    for i in range(90):  # 3 s of a person standing still: byte-identical packets
        src.feed("kinect", text, t=i / 30)
    frames = src.take()
    assert len(frames) == 90 and _check_counts(src)["dropped"] == 0
    assert [round(f.t, 3) for f in frames] == [round(i / 30, 3) for i in range(90)]


def test_plausibility_gate_drops_a_jumping_skeleton():
    src = UdpInstructorSource(bind=False)
    st = _truth()
    for i in range(5):
        src.feed("json", _state_packet(st, i), t=i / 30)
    src.feed("json", _state_packet(st, 5, shift=(0.0, 3.0, 0.0)), t=5 / 30)    # a glitch ...
    src.feed("json", _state_packet(st, 6), t=6 / 30)                           # ... and back
    arm = dict(st.joints)
    arm["wrist_left"] = arm["elbow_left"] + np.array([0.0, 0.0, 2.0])           # a 2 m forearm
    d = json.loads(_state_packet(st, 7))
    d["joints"]["wrist_left"] = arm["wrist_left"].tolist()
    src.feed("json", json.dumps(d).encode(), t=7 / 30)
    s = _check_counts(src)
    assert s["implausible"] == 2 and s["accepted"] == 6
    ys = [f.joints["head"][1] for f in src.take()]
    assert max(abs(y - st.joints["head"][1]) for y in ys) < 1e-6
    # the body really moved and stays there: accepted once reacquire_s has passed
    for i in range(8, 40):
        src.feed("json", _state_packet(st, i, shift=(0.0, 3.0, 0.0)), t=i / 30)
    frames = src.take()
    assert frames and frames[-1].joints["head"][1] > st.joints["head"][1] + 2.9
    assert frames[0].t - 6 / 30 >= 0.5 - 1e-9   # dropped until then


def test_reader_thread_stamps_each_frame_with_its_arrival():
    st = _truth()
    with UdpInstructorSource(json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None) as src:
        assert src.poll() == []                     # nothing waiting: returns at once
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent = []
        for i in range(20):
            sent.append(src.now())
            tx.sendto(_state_packet(st, i), ("127.0.0.1", src.ports["json"]))
            time.sleep(0.01)
        tx.close()
        frames = []
        deadline = time.monotonic() + 5
        while len(frames) < 20 and time.monotonic() < deadline:
            frames += src.poll(timeout=0.5)
    assert len(frames) == 20
    stamps = [f.t for f in frames]
    assert len(set(stamps)) == 20 and stamps == sorted(stamps)   # no two frames share a stamp
    gaps = np.diff(sent)
    for s, t_sent in zip(stamps, sent):
        assert t_sent <= s <= t_sent + max(0.25, 10 * gaps.max())


def test_poll_up_to_t_and_a_full_queue_loses_the_oldest():
    src = UdpInstructorSource(bind=False, queue_size=10)
    text = kinect_text(_truth())
    for i in range(25):
        src.feed("kinect", text, t=i * 0.1)
    frames = src.take()
    assert len(frames) == 10 and round(frames[0].t, 1) == 1.5
    assert src.stats["frames_lost"] == 15
    for i in range(25, 30):
        src.feed("kinect", text, t=i * 0.1)
    assert [round(f.t, 1) for f in src.poll(2.71)] == [2.5, 2.6, 2.7]
    assert [round(f.t, 1) for f in src.poll()] == [2.8, 2.9]


def test_session_stamps_keep_the_spacing_and_never_run_ahead():
    from stargazer.cues.udp import SessionStamps

    clock = {"t": 100.0}
    src = UdpInstructorSource(bind=False, clock=lambda: clock["t"])
    text = kinect_text(_truth())
    stamps = SessionStamps(src)
    clock["t"] = 101.0
    assert stamps.map([], 5.0) == [] and stamps.offset == pytest.approx(4.0)   # session t 5 s = source 1 s
    for a in (1.01, 1.043, 1.076):
        src.feed("kinect", text, t=a)
    clock["t"] = 101.1
    got = [round(f.t, 3) for f in stamps.map(src.take(), 5.1)]
    assert got == [5.01, 5.043, 5.076]                     # arrival spacing kept, on the session clock
    src.feed("kinect", text, t=1.2)                        # arrived after the session's now (it runs late)
    assert [f.t for f in stamps.map(src.take(), 5.15)] == [5.15]
