"""The default director (trees/stargazer.yaml) and its variants, driven by scripted cue timelines."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from stargazer.director.cuescript import CueScript
from stargazer.director.director import Director
from stargazer.shots.library import ShotLibrary

ROOT = Path(__file__).resolve().parents[1]
TREES = ROOT / "trees"
TOUR = ROOT / "tests" / "data" / "cues" / "tour.yaml"


@pytest.fixture(scope="module")
def library():
    return ShotLibrary.load()


def run(tree, script_text_or_path, library, tmp_path=None):
    if isinstance(script_text_or_path, Path):
        script = CueScript.load(script_text_or_path)
    else:
        p = tmp_path / "cues.yaml"
        p.write_text(script_text_or_path)
        script = CueScript.load(p)
    d = Director.load(tree, library)
    try:
        return {round(t, 2): d.tick(script.cues_at(t), script.feedback_at(t)) for t in script.times()}
    finally:
        d.close()


@pytest.fixture(scope="module")
def tour(library):
    return run(TREES / "stargazer.yaml", TOUR, library)


@pytest.fixture(scope="module")
def paper_tour(library):
    return run(TREES / "paper.yaml", TOUR, library)


TOUR_SHOTS = [
    (0.5, "action"), (1.9, "action"), (2.0, "instructor"), (3.9, "instructor"),   # raise hand 1 s, sticky
    (4.0, "object"), (5.9, "object"), (6.0, "action"),                            # pointing, then back
    (8.0, "truck"), (9.4, "object"), (9.9, "action"),                            # sweep while pointing
    (12.3, "orbit"), (28.0, "action"), (36.1, "action"),
]


@pytest.mark.parametrize("t,shot", TOUR_SHOTS + [
    # two-hand point 12-13 s: the orbit ends with the presentation, once its 3 s minimum dwell is over (#14)
    (15.2, "orbit"), (15.4, "action"), (20.0, "action"),
])
def test_tour_shots(tour, t, shot):
    assert tour[t].shot == shot


@pytest.mark.parametrize("t,shot", TOUR_SHOTS + [(20.0, "orbit"), (22.3, "action")])  # the paper's 10 s arc
def test_tour_shots_the_papers_tree(paper_tour, t, shot):
    assert paper_tour[t].shot == shot


def test_the_default_tree_cuts_to_the_instructor_when_they_look_at_the_camera(library, tmp_path):
    script = """
always: [hands_visible]
duration: 9s
cues:
  - {flag: facing_camera, from: 1s, to: 4s}
  - {flag: facing_camera, from: 5s, to: 5.4s}
  - {flag: facing_camera, from: 6s, to: 6.8s}
"""
    out = run(TREES / "stargazer.yaml", script, library, tmp_path)
    # facing for 0.75 s (the detector's flag, itself 0.25 s late: 1 s of looking)
    assert out[1.7].shot == "action" and out[1.8].shot == "instructor"
    assert out[4.1].shot == "instructor" and out[4.2].shot == "action"  # 0.25 s debounce after its last frame (3.9 s)
    assert all(out[t].shot == "action" for t in (5.5, 5.9, 6.5))        # a glance is not a look
    # a short look: the shot lasts the gaze's 1 s dwell (from 6.8 s), not the instructor shot's 2 s
    assert out[6.7].shot == "action" and out[6.8].shot == "instructor"
    assert out[7.7].shot == "instructor" and out[7.8].shot == "action"
    assert {o.shot for o in run(TREES / "paper.yaml", script, library, tmp_path).values()} == {"action"}


def test_tour_cues_and_modifiers(tour):
    assert tour[2.0].cue == "raise_hand"
    assert tour[4.0].cue == "point" and tour[8.0].cue == "sweep" and tour[12.3].cue == "two_hand_point"
    assert (tour[23.9].modifiers.framing, tour[24.0].modifiers.framing) == ("normal", "tight")
    assert tour[24.0].request.zoom == pytest.approx(2.0 * tour[23.9].request.zoom)
    assert (tour[25.0].modifiers.framing, tour[25.0].modifiers.angle) == ("tight", "high")
    assert tour[27.2].modifiers.angle == "high"                      # hidden hand is debounced (0.3 s)
    assert (tour[27.3].modifiers.framing, tour[27.3].modifiers.angle, tour[27.3].cue) == ("normal", "standard", "hand_hidden")


def test_tour_recovery(tour):
    assert tour[30.1].kind == "action"                                # 0.2 s before declaring the subject lost
    assert [tour[t].kind for t in (30.2, 32.1)] == ["hold", "hold"]
    assert [tour[t].kind for t in (32.2, 33.9)] == ["widen", "widen"]  # after the 2 s patience
    assert tour[32.2].request.desired_distance() > tour[32.1].request.desired_distance()
    assert tour[34.0].kind == "action"
    assert [tour[t].treatment for t in (35.9, 36.0, 37.6, 37.8)] == [None, "safe", "safe", None]   # 1.5 s debounce


def test_snapshot_is_compact_and_names_ticked_nodes(tour):
    snap = tour[4.0].snapshot.to_dict()
    assert snap["blackboard_changes"] == {"presenting": False, "shot": "object"}
    assert snap["statuses"]["director.shots.pointing.sequence.selector.object"] == "RUNNING"
    assert tour[5.0].snapshot.blackboard_changes == {}
    assert all(v in ("SUCCESS", "FAILURE", "RUNNING", "INVALID") for v in snap["statuses"].values())
    assert len(snap["statuses"]) < 40


def test_orbit_interrupted_by_explicit_cue(library, tmp_path):
    out = run(TREES / "paper.yaml", """
always: [hands_visible]
duration: 8s
cues:
  - {flag: [point_left, point_right], from: 0.5s, to: 1.5s}
  - {flag: raise_hand, from: 3s, to: 4.5s}
""", library, tmp_path)
    assert out[1.0].shot == "orbit"
    assert out[3.9].shot == "orbit" and out[4.0].shot == "instructor"   # long before the 10 s arc ends


def test_hold_time_rejects_a_short_raise(library, tmp_path):
    out = run(TREES / "stargazer.yaml", "duration: 4s\ncues:\n  - {flag: raise_hand, from: 1s, to: 1.8s}\n", library, tmp_path)
    assert {o.shot for o in out.values()} == {"action"}


def test_object_lock_variant(library, tmp_path):
    out = run(TREES / "object-lock.yaml", """
duration: 12s
cues:
  - {flag: point_right, from: 1s, to: 2s}
  - {flag: hand_hidden, from: 6s, to: 6.5s}
""", library, tmp_path)
    assert out[1.0].shot == "object"
    assert out[4.0].shot == "object" and out[4.0].kind == "hold"        # the pointing focus is gone: kept framed
    assert out[6.2].shot == "object" and out[6.3].shot == "action"      # the stop cue releases it


def test_gaze_variant(library, tmp_path):
    out = run(TREES / "gaze.yaml", """
duration: 8s
cues:
  - {flag: facing_camera, from: 1s, to: 4s}
  - {flag: raise_hand, from: 5s, to: 7s}
""", library, tmp_path)
    assert [out[t].shot for t in (1.9, 2.0, 4.0)] == ["action", "instructor", "instructor"]
    assert out[7.5].shot == "action"                                    # raising a hand does nothing here


def test_speak_raise_variant(library, tmp_path):
    text = """
duration: 8s
cues:
  - {flag: raise_hand, from: 1s, to: 2.5s}
  - {flag: [raise_hand, speaking], from: 4s, to: 5.5s}
"""
    out = run(TREES / "speak-raise.yaml", text, library, tmp_path)
    assert out[2.4].shot == "action"
    assert out[4.9].shot == "action" and out[5.0].shot == "instructor"
    default = run(TREES / "stargazer.yaml", text, library, tmp_path)
    assert default[2.0].shot == "instructor"


def test_hot_reload_valid_and_invalid(tmp_path, library):
    for f in ("stargazer.yaml", "common.yaml"):
        shutil.copy(TREES / f, tmp_path / f)
    tree = tmp_path / "stargazer.yaml"
    (tmp_path / "cues.yaml").write_text("duration: 10s\ncues:\n  - {flag: raise_hand, from: 1s, to: 2.5s}\n  - {flag: point_right, from: 7s, to: 8s}\n")
    script = CueScript.load(tmp_path / "cues.yaml")
    d = Director.load(tree, library)
    try:
        d.watch()
        for t in (0.0, 1.0, 1.5, 2.0):
            out = d.tick(script.cues_at(t))
        assert out.shot == "instructor" and d.blackboard()["presenting"] is True
        assert d.poll_reload(wait=10) is None
        # a valid edit: the sticky instructor shot becomes the over-the-shoulder shot
        text = tree.read_text()
        tree.write_text(text.replace("- check: {presenting: true}\n            - shot: instructor",
                                     "- check: {presenting: true}\n            - shot: over-the-shoulder"))
        assert d.poll_reload(wait=10) == []
        assert d.blackboard()["presenting"] is True                    # the blackboard carried over
        assert d.tick(script.cues_at(3.9)).shot == "instructor"       # dwell of the running shot
        assert d.tick(script.cues_at(4.0)).shot == "over-the-shoulder"
        # an invalid edit keeps the running director and reports located errors
        tree.write_text(tree.read_text().replace("shot: action", "shot: actoin"))
        errors = d.poll_reload(wait=10)
        assert errors == [f"{tree}:{_line_of(tree, 'actoin')}:17: unknown shot 'actoin' (did you mean 'action'?)"]
        assert d.tick(script.cues_at(5.0)).shot == "over-the-shoulder"
        assert d.tick(script.cues_at(7.0)).shot == "object"
        assert d.poll_reload(wait=10) is None                                 # reported once, not every tick
        # an edit of an imported file reloads too
        tree.write_text(text)
        assert d.poll_reload(wait=10) == []
        common = tmp_path / "common.yaml"
        common.write_text(common.read_text().replace("- cue: point debounce 0.3s", "- cue: point for 0.5s"))
        assert d.poll_reload(wait=10) == []
        assert d.reloads == 3
    finally:
        d.close()


def _line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


def test_reload_of_shot_files(tmp_path, library):
    shots = tmp_path / "shots"
    shutil.copytree(ROOT / "shots", shots)
    lib = ShotLibrary.load(shots)
    d = Director.load(TREES / "stargazer.yaml", lib)
    try:
        d.watch()
        before = d.tick(CueScript.load(TOUR).cues_at(0.0)).request
        act = shots / "action.yaml"
        act.write_text(act.read_text() + "\n")  # touch: same content, new size
        assert d.poll_reload(wait=10) == []
        (shots / "action.yaml").write_text("kind: [\n")
        errors = d.poll_reload(wait=10)
        assert errors and errors[0].startswith(str(shots / "action.yaml") + ":")
        assert d.tick(CueScript.load(TOUR).cues_at(0.1)).request.shot == before.shot
    finally:
        d.close()


@pytest.mark.parametrize("tree", ["stargazer.yaml", "paper.yaml", "object-lock.yaml"])
def test_the_first_hand_of_a_two_hand_point_is_no_object_shot(library, tmp_path, tree):
    """A two-hand point's second hand switches on a few frames after the first (#14: a 0.4 s object
    shot before the orbit in clay and corners); while the classifier already calls it pointing
    (``two_hand_forming``), the first hand's point is not an object cue."""
    script = """
always: [hands_visible]
duration: 6s
cues:
  - {flag: point_right, from: 1s, to: 5s, points: {pointing_focus: [1.2, 0.0, 0.05]}}
  - {flag: two_hand_forming, from: 1s, to: 1.2s}
  - {flag: point_left, from: 1.2s, to: 5s}
"""
    out = run(TREES / tree, script, library, tmp_path)
    assert all(out[t].shot == "action" for t in (1.0, 1.1, 1.2, 1.4))
    assert out[1.6].shot == "orbit"
    # the same point without the other hand forming: an object shot at once
    alone = run(TREES / tree, script.replace("  - {flag: two_hand_forming, from: 1s, to: 1.2s}\n", "")
                .replace("  - {flag: point_left, from: 1.2s, to: 5s}\n", ""), library, tmp_path)
    assert alone[1.0].shot == "object"
