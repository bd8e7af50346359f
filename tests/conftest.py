"""Shared test helpers.

``require_system(cmd, package)`` skips a test when a Debian package is missing on a
developer machine, but fails it under CI (``STARGAZER_CI=1``), where ``.ci/run`` installs it;
``require_data(path, package)`` does the same for a data file a package ships.
``spawn_child`` (fixture, one per module) is a fresh Python process to run test bodies in
(``spawn_child.submit(fn, *args).result()``), for work whose memory must not stay in the
worker: MediaPipe's graphs take ~400 MB, and a worker's peak RSS is read by later tests.
``copy_default_tree(dir)`` copies the shipped default tree (and what it imports) to edit it.
``stream(smoother, monitor, steps)`` runs a smoother at 1 kHz through a limit monitor.
``wait_for(pred, timeout)`` polls until ``pred()`` is true (returns False on time-out);
``free_port()`` is a free TCP port on 127.0.0.1.
"""

from __future__ import annotations

import os
import shutil
import socket
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def require_system(cmd: str, package: str) -> str:
    path = shutil.which(cmd)
    if path:
        return path
    msg = f"'{cmd}' not found: install the Debian package '{package}'"
    if os.environ.get("STARGAZER_CI"):
        pytest.fail(msg)
    pytest.skip(msg)


def require_data(path: str | Path, package: str) -> Path:
    p = Path(path)
    if p.exists():
        return p
    msg = f"'{p}' not found: install the Debian package '{package}'"
    if os.environ.get("STARGAZER_CI"):
        pytest.fail(msg)
    pytest.skip(msg)


def copy_default_tree(tmp_path: Path) -> Path:
    """``trees/stargazer.yaml`` and ``common.yaml`` copied to ``tmp_path/trees``; the main file's path."""
    trees = tmp_path / "trees"
    trees.mkdir()
    for name in ("stargazer.yaml", "common.yaml"):
        shutil.copy(ROOT / "trees" / name, trees / name)
    return trees / "stargazer.yaml"


def stream(sm, mon, steps, gate=None):
    """``steps`` smoother samples, each observed by ``mon`` (and passing ``gate``); the outputs."""
    outs = []
    for _ in range(steps):
        o = sm.update()
        mon.observe(o.q)
        if gate is not None:
            assert gate.check(o.q, o.dq) is None
        outs.append(o)
    return outs


@pytest.fixture(scope="session")
def kin():
    from stargazer.robot.kinematics import default_kinematics

    return default_kinematics()


def wait_for(pred, timeout: float = 5.0, poll: float = 0.02) -> bool:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(poll)
    return False


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def spawn_child():
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool
