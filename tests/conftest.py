"""Shared test helpers.

``require_system(cmd, package)`` skips a test when a Debian package is missing on a
developer machine, but fails it under CI (``STARGAZER_CI=1``), where ``.ci/run`` installs it.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"


def require_system(cmd: str, package: str) -> str:
    path = shutil.which(cmd)
    if path:
        return path
    msg = f"'{cmd}' not found: install the Debian package '{package}'"
    if os.environ.get("STARGAZER_CI"):
        pytest.fail(msg)
    pytest.skip(msg)


@pytest.fixture(scope="session")
def kin():
    from stargazer.robot.kinematics import default_kinematics

    return default_kinematics()
