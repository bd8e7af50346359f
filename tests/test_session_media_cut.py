"""Auto-cut: the cut list on a session with known transitions, the cut video, `stargazer cut DIR`."""

from __future__ import annotations

import json

import pytest

from stargazer.cli import main
from stargazer.session.outputs.cut import CutParams, cut_list, edl_text, kept, merge, render_cut, transitions
from stargazer.session.outputs.video import video_info
from test_session_media_log import synthetic_session, synthetic_video, write_session_mcap


def frames_outside(cuts, n, fps=30.0):
    return sum(1 for i in range(n) if not any(a <= i / fps < b for a, b in cuts))


def test_cut_list_matches_the_known_transitions(kin):
    rec, expected = synthetic_session()
    cuts = cut_list(rec, kin=kin)
    assert len(cuts) == len(expected)
    for (a, b), (ea, eb) in zip(cuts, expected):
        assert a == pytest.approx(ea, abs=0.02)
        assert b == pytest.approx(eb, abs=0.05)
    trans = transitions(rec, kin=kin)
    assert all(x.settled for x in trans)
    assert [x.cue for x in trans] == [None, "point_right", "two_hand_point", "raise_hand", "speech_tight"]
    assert trans[2].to_shot == "orbit" and trans[1].from_shot == "follow_hands"


def test_thresholds_change_the_cuts(kin):
    rec, _ = synthetic_session()
    # tolerating a framing error of 0.35 and any speed: every transition settles at once
    loose = CutParams(framing_tol=0.35, linear_speed_tol=10, angular_speed_tol=10)
    assert cut_list(rec, loose, kin=kin) == []
    # a never-settling subject (framing error missing = subject lost) is cut for max_cut only
    for m in rec["/planner"]:
        if 3.0 <= m["t"] < 6.0:
            m["framing_error"] = None
    tr = transitions(rec, CutParams(max_cut=2.0), kin=kin)
    lost = [x for x in tr if x.to_shot == "point"][0]
    assert not lost.settled and lost.t1 - lost.t0 == pytest.approx(2.0)


def test_the_real_cameras_framing_error_wins(kin):
    rec, _ = synthetic_session()
    for m in rec["/planner"]:  # the plan frames well, the real camera does not (object shot)
        m["framing_error_actual"] = 0.3 if 3.0 <= m["t"] < 6.0 else m["framing_error"]
    tr = {x.to_shot: x for x in transitions(rec, CutParams(max_cut=2.5), kin=kin)}
    assert not tr["point"].settled and tr["point"].t1 == pytest.approx(5.5)
    assert tr["follow_hands"].settled


def test_merge_and_complement():
    p = CutParams(min_cut=0.2, merge_gap=0.5)
    assert merge([(5.0, 5.1), (1.0, 2.0), (2.3, 3.0), (4.0, 4.5)], p) == [(1.0, 3.0), (4.0, 4.5)]
    assert kept([(1.0, 3.0), (4.0, 4.5)], 0.0, 6.0) == [(0.0, 1.0), (3.0, 4.0), (4.5, 6.0)]
    edl = edl_text([(0.0, 1.0), (3.0, 4.0)], 30, clip="video.mp4")
    assert "001  AX       V     C        00:00:00:00 00:00:01:00 00:00:00:00 00:00:01:00" in edl
    assert "002  AX       V     C        00:00:03:00 00:00:04:00 00:00:01:00 00:00:02:00" in edl


def test_render_cut_drops_exactly_the_cut_frames(tmp_path):
    n = 120
    src = synthetic_video(tmp_path / "video.mp4", n)
    cuts = [(0.5, 1.0), (2.0, 2.5)]
    res = render_cut(src, cuts, tmp_path / "video_cut.mp4")
    assert res["frames_in"] == n
    assert res["frames_out"] == frames_outside(cuts, n) == n - 30
    assert video_info(tmp_path / "video_cut.mp4")["frames"] == n - 30


def test_stargazer_cut_dir(tmp_path, capsys):
    rec, expected = synthetic_session()
    write_session_mcap(tmp_path / "session.mcap", rec)
    n = len(rec["/camera/frame"])
    synthetic_video(tmp_path / "video.mp4", n)
    assert main(["cut", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "5 shot changes -> 5 cuts" in out
    doc = json.loads((tmp_path / "cuts.json").read_text())
    cuts = [(c["t0"], c["t1"]) for c in doc["cuts"]]
    assert [round(a, 1) for a, _ in cuts] == [a for a, _ in expected]
    assert doc["params"]["framing_tol"] == CutParams().framing_tol
    assert (tmp_path / "cuts.edl").read_text().startswith("TITLE:")
    assert (tmp_path / "timeline_cut.png").stat().st_size > 10000
    got = video_info(tmp_path / "video_cut.mp4")["frames"]
    assert got == frames_outside(cuts, n)
    # close to the ideal cut (at most one frame off per cut boundary)
    assert abs(got - frames_outside(expected, n)) <= 2 * len(expected)


def test_stargazer_cut_errors(tmp_path, capsys):
    assert main(["cut", str(tmp_path)]) == 2
    assert "no session log here" in capsys.readouterr().err
    write_session_mcap(tmp_path / "session.mcap", {"/planner": [{"t": 0.0, "framing_error": 0.1}]})
    assert main(["cut", str(tmp_path)]) == 2
    assert "no /director/shot messages" in capsys.readouterr().err
    rec, _ = synthetic_session(duration=2.0)
    write_session_mcap(tmp_path / "session.mcap", rec)
    assert main(["cut", str(tmp_path), "--hold", "-1"]) == 2
    assert "hold must be" in capsys.readouterr().err
