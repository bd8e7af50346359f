"""UDP cue input: formats, real sockets on loopback, and a 100,000-packet fuzz test."""

import json
import random
import socket
import time

import numpy as np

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
        time.sleep(0.05)
        early = src.poll()  # no skeleton yet: hands and speech still make a frame
        assert early and early[0].joints == {} and early[0].pointing["right"] == 1.0
        send("kinect", kinect_text(st, cal))
        time.sleep(0.05)
        frames = early + src.poll()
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
        deadline = time.monotonic() + 2.0
        while live.stats["received"] < sent and time.monotonic() < deadline:
            for f in live.poll():
                det.update(f)
            time.sleep(0.01)
        tx.close()
        s2 = _check_counts(live)
    assert s2["received"] == sent  # loopback delivered everything; every datagram was counted
