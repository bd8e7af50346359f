"""``stargazer listen``: offline speech -> utterance packets -> a live session's speech cues."""

from __future__ import annotations

import dataclasses
import io
import shutil
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import require_system, wait_for
from stargazer.cues.cli_listen import Paced, utterance_packet
from stargazer.cues.state import Utterance
from stargazer.cues.udp import UdpInstructorSource


def listen(*args, stdin=None):
    return subprocess.Popen([sys.executable, "-m", "stargazer", "listen", *args], stdin=stdin,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=stdin is None)


def test_paced_reads_hand_out_audio_no_faster_than_it_was_recorded():
    now = [0.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    data = bytes(range(256)) * 250  # 64000 bytes: 2 s of 16 kHz s16le
    r = io.BufferedReader(Paced(io.BytesIO(data), 32000.0, clock=lambda: now[0], sleep=sleep), 4000)
    got = b"".join(iter(lambda: r.read(3000), b""))
    assert got == data
    assert sum(slept) == pytest.approx(2.0, abs=1e-9) and now[0] == pytest.approx(2.0)


def test_an_utterance_packet_is_what_the_session_input_reads():
    src = UdpInstructorSource(json_port=None, kinect_port=None, mediapipe_port=None, speech_port=None, bind=False)
    src.feed("json", utterance_packet(Utterance("take a closer look", 1.25, 2.5)), t=10.0)
    assert src.stats["accepted"] == 1 and src.stats["dropped"] == 0
    states = src.poll()
    assert [u.text for s in states for u in s.utterances] == ["take a closer look"]
    u = states[0].utterances[0]
    assert u.end == pytest.approx(10.0) and u.end - u.start == pytest.approx(1.25)  # rebased to arrival
    # `listen --nbest` decides the intent itself: the session takes it and does not classify
    src.feed("json", utterance_packet(Utterance("close up so and look", 3.0, 4.0), "none"), t=12.0)
    assert [(u.text, u.intent) for s in src.poll() for u in s.utterances] == [("close up so and look", "none")]


def test_a_microphone_that_cannot_record_is_one_line_and_exit_2():
    # without alsa-utils: 'arecord' not found; with it: no such capture device. Either way, no traceback.
    p = listen("--device", "no_such_capture_device_xyz", "--no-send")
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2, err
    last = err.strip().splitlines()[-1]  # the reason, on one line, after "listening to ..."
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 2
    if shutil.which("arecord"):  # alsa-utils, but no such device: arecord's own reason
        assert "arecord could not record from no_such_capture_device_xyz" in last and "audio open error" in last
    else:
        assert "'arecord' not found" in last and "alsa-utils" in last


@pytest.fixture(scope="module")
def closer_wav(tmp_path_factory):
    require_system("espeak-ng", "espeak-ng")
    from stargazer.cues.mlbench import synthesise

    return synthesise("take a closer look", tmp_path_factory.mktemp("speech") / "closer.wav")


@pytest.mark.slow
def test_raw_audio_on_stdin_is_heard_and_sent(closer_wav):
    """The microphone's path (a raw 16 kHz s16le pipe, as `arecord` writes it) to a UDP input."""
    from stargazer.cues.asr import read_wav
    from stargazer.cues.speech import IntentClassifier

    src = UdpInstructorSource(json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None)
    try:
        pcm = np.concatenate([np.zeros(8000, np.int16), read_wav(closer_wav), np.zeros(16000, np.int16)])
        p = listen("--raw", "-", "--to", f"127.0.0.1:{src.ports['json']}", stdin=subprocess.PIPE)
        # the bound only catches a hang (pytest-timeout backs it): listen loads pocketsphinx and the intent
        # classifier first, which took 196 s in all at load 30 and ran past 120 s at load 16 with a burner
        out, err = p.communicate(pcm.tobytes(), timeout=600)
        assert p.returncode == 0, err
        assert b"1 utterance heard, sent -> 127.0.0.1:" in err
        heard = []
        assert wait_for(lambda: heard.extend(u for s in src.poll() for u in s.utterances) or heard, 5)
    finally:
        src.close()
    assert len(heard) == 1 and "closer look" in heard[0].text and out.decode().count("closer look") == 1
    assert IntentClassifier.load_default().classify(heard[0].text) == "tight"
    assert heard[0].intent == "tight"  # judged in listen over its 40 best transcripts (the default)


@pytest.mark.slow
def test_saying_take_a_closer_look_tightens_a_live_session(tmp_path, closer_wav):
    """A live UDP session sees a steady instructor; `stargazer listen --wav` says the cue at its own
    pace; the director answers with the tight framing."""
    from stargazer.cues.udp import send_state
    from stargazer.session import resolve_tree
    from stargazer.session.outputs.log import read_topics
    from stargazer.session import SessionConfig, build_session
    from stargazer.session.inputs import UdpSource
    from stargazer.sim.instructor import SimulatedInstructor
    from stargazer.sim.scenario import Scenario

    src = UdpSource(duration=10.0, json_port=0, kinect_port=None, mediapipe_port=None, speech_port=None)
    port = src.udp.ports["json"]
    cfg = SessionConfig(tree=str(resolve_tree("trees/stargazer.yaml")), out=tmp_path, video=False, timeline=False,
                        progress=False, realtime=True, scenario_name=None)
    session = build_session(cfg, source=src)
    # the smoke instructor at work with both hands, before any pointing; its own lines taken out
    pose = dataclasses.replace(SimulatedInstructor(Scenario.load("smoke"), seed=0).truth(1.0), utterances=())
    stop = threading.Event()
    said = {}

    def sensors():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            k = 0
            while not stop.is_set():
                send_state(sock, ("127.0.0.1", port), dataclasses.replace(pose, t=k / 30), seq=k)
                k += 1
                if k == 1:  # the recogniser starts with the take (its start-up is seconds on a loaded machine)
                    said["t"] = session.t_now
                    # text only (--nbest 0): loading the intent classifier in listen takes longer than
                    # this 10 s take on a loaded machine; the n-best path is the --raw test's
                    said["proc"] = listen("--wav", str(closer_wav), "--to", f"127.0.0.1:{port}", "--nbest", "0")
                time.sleep(1 / 30)

    th = threading.Thread(target=sensors, daemon=True)
    th.start()
    try:
        result = session.run()
    finally:
        stop.set()
        th.join(5)
    out, err = said["proc"].communicate(timeout=60)
    assert said["proc"].returncode == 0, err
    assert result.completed
    rec = read_topics(tmp_path / "session.mcap")
    heard = [(c["t"], u["text"]) for c in rec["/instructor"] for u in c.get("utterances", [])]
    assert len(heard) == 1 and "closer look" in heard[0][1] and heard[0][0] > said["t"]
    shots = rec["/director/shot"]
    assert shots[0]["modifiers"]["framing"] == "normal"
    tight = [s for s in shots if s["modifiers"]["framing"] == "tight"]
    assert tight and heard[0][0] <= tight[0]["t"] <= heard[0][0] + 1.0, (heard, shots)


@pytest.mark.slow
def test_streamed_latency_counts_the_closing_silence_and_the_decoding(closer_wav, tmp_path):
    """`bench cues`' figure for `stargazer listen`: end of speech -> utterance out, as if live."""
    from test_cues_asr import _write_wav

    from stargazer.cues.asr import SAMPLE_RATE, read_wav
    from stargazer.cues.mlbench import streamed_latency

    audio, decode = streamed_latency(closer_wav, parts=True)
    assert 0.2 < audio < 1.2 and decode >= 0.0  # the segmenter needs some trailing silence, then it decodes
    assert 0.2 < streamed_latency(closer_wav) < audio + 2.0  # the sum (decoding is wall time: load moves it)
    # a second of silence before the speech moves the speech, not the latency (the audio part is
    # the machine's load's business not at all: it must agree to the segmenter's frame)
    _write_wav(tmp_path / "later.wav", np.concatenate([np.zeros(SAMPLE_RATE, np.int16), read_wav(closer_wav)]),
               SAMPLE_RATE)
    assert streamed_latency(tmp_path / "later.wav", parts=True)[0] == pytest.approx(audio, abs=0.05)
    _write_wav(tmp_path / "silent.wav", np.zeros(SAMPLE_RATE, np.int16), SAMPLE_RATE)
    assert streamed_latency(tmp_path / "silent.wav") is None  # nothing said, nothing to time
    assert streamed_latency(tmp_path / "silent.wav", parts=True) == (None, None)
