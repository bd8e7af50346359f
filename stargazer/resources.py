"""Where the bundled trees and shots live.

In a checkout (and an editable install) they are the repository's top-level ``trees/`` and
``shots/`` folders; a wheel installs copies under ``{prefix}/share/stargazer/``::

    from stargazer.resources import bundled_dir
    bundled_dir("trees") / "stargazer.yaml"
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def bundled_dir(name: str) -> Path:
    """The bundled ``trees`` or ``shots`` folder (the checkout's first, then the installed copy)."""
    if name not in ("trees", "shots"):
        raise ValueError(f"unknown bundled folder '{name}'")
    candidates = [_PACKAGE.parent / name]
    for prefix in {sys.prefix, sysconfig.get_paths()["data"]}:
        candidates.append(Path(prefix) / "share" / "stargazer" / name)
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]
