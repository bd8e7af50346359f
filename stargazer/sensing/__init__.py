"""Sensing: a camera image in, an :class:`~stargazer.cues.state.InstructorState` out.

See ``stargazer/sensing/SENSING.md``.  :class:`CameraModel` is the calibrated camera
(``stargazer calibrate`` writes its fields).
"""

from .camera_model import CameraModel

__all__ = ["CameraModel"]
