"""Shots as data: ``shots/*.yaml`` -> :class:`Shot` -> a :class:`CameraRequest` per tick.

See :mod:`stargazer.shots.library` for use and ``stargazer/shots/SHOTS.md`` for the fields.
"""

from .library import DEFAULT_DIR, SafePolicy, ShotLibrary, check_shot_files
from .shot import Modifier, Modifiers, Shot, ShotContext

__all__ = ["ShotLibrary", "Shot", "Modifier", "Modifiers", "ShotContext", "SafePolicy", "check_shot_files",
           "DEFAULT_DIR"]
