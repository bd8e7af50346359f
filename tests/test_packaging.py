"""A wheel (non-editable install) carries everything a session needs."""

import subprocess
import sys
import zipfile

import pytest

from stargazer import resources
from conftest import ROOT


@pytest.mark.slow
def test_wheel_carries_trees_shots_scenarios_models_and_monitor(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("stargazer-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    data = [n.split("/data/", 1)[1] for n in names if ".data/data/" in n]
    for f in ("share/stargazer/trees/stargazer.yaml", "share/stargazer/trees/common.yaml", "share/stargazer/shots/action.yaml", "share/stargazer/shots/modifiers.yaml"):
        assert f in data
    for f in ("stargazer/sim/scenarios/lego.yaml", "stargazer/cues/detectors.yaml", "stargazer/session/monitor/static/index.html"):
        assert f in names
    assert any(n.startswith("stargazer/cues/models/pointing") for n in names)
    for f in ("stargazer/cues/data/hand_landmarks/pointing.csv", "stargazer/cues/data/hand_landmarks/LICENSE"):
        assert f in names


def test_nothing_in_the_project_reads_the_developers_shared_folder():
    """Users clone without the developers' shared folder beside the repo: no code, test or tool may reach for it."""
    import re

    pattern = re.compile(r"""(\.\./shared|parents?\[?\d*\]?\s*\.?\s*(parent\s*)?/\s*["']shared["'])""")
    hits = []
    for folder in ("stargazer", "tests", "tools"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in (".py", ".sh", ".yaml", ".toml") and path.is_file():
                for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                    if pattern.search(line.split("#", 1)[0]):  # comments may name it
                        hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_bundled_dir_falls_back_to_the_installed_share_folder(tmp_path, monkeypatch):
    pkg = tmp_path / "site" / "stargazer"
    pkg.mkdir(parents=True)
    share = tmp_path / "prefix" / "share" / "stargazer" / "trees"
    share.mkdir(parents=True)
    monkeypatch.setattr(resources, "_PACKAGE", pkg)
    monkeypatch.setattr(resources.sys, "prefix", str(tmp_path / "prefix"))
    assert resources.bundled_dir("trees") == share
    monkeypatch.setattr(resources, "_PACKAGE", ROOT / "stargazer")
    assert resources.bundled_dir("trees") == ROOT / "trees"
    with pytest.raises(ValueError):
        resources.bundled_dir("scenarios")
