"""Spheres around the instructor that the camera must not move into, re-checked before commands.

The camera may not *move into* a sphere; a hand that comes to a still camera is not the
arm's fault, and moving away is always allowed::

    ko = KeepOut(head=0.25, hands=0.08)
    ko.set_instructor(cues)               # head / fingertips from the latest cues
    ko.violation(camera_pos, camera_vel)  # None or "camera 0.21 m from head and closing (keep-out 0.25 m)"
"""

from __future__ import annotations

import numpy as np


class KeepOut:
    """Spheres the camera must not move into."""

    def __init__(self, head: float = 0.25, hands: float = 0.08):
        self.head = float(head)
        self.hands = float(hands)
        self.spheres: list[tuple[str, np.ndarray, float]] = []
        self.extra: list[tuple[str, np.ndarray, float]] = []

    def set_instructor(self, cues) -> None:
        """Spheres from the latest cues (``head``, ``fingertip_left/right`` points)."""
        spheres = []
        for name, radius in (("head", self.head), ("fingertip_left", self.hands), ("fingertip_right", self.hands)):
            p = cues.point(name) if cues is not None else None
            if p is not None and radius > 0:
                p = np.asarray(p, float)
                if p.shape == (3,) and np.all(np.isfinite(p)):
                    spheres.append((name.replace("fingertip_", "hand "), p, radius))
        self.spheres = spheres

    def set_request(self, request, shrink: float = 0.9) -> None:
        """The request's own keep-outs, re-checked slightly smaller than the planner enforces them."""
        extra = []
        for i, s in enumerate(getattr(request, "keepouts", ()) or ()):
            c = np.asarray(s.center, float)
            if c.shape == (3,) and np.all(np.isfinite(c)):
                extra.append((f"keep-out {i + 1}", c, float(s.radius) * shrink))
        self.extra = extra

    def violation(self, position: np.ndarray, velocity: np.ndarray | None = None) -> str | None:
        p = np.asarray(position, float)
        v = None if velocity is None else np.asarray(velocity, float)
        for name, c, r in self.spheres + self.extra:
            d = p - c
            dist = float(np.linalg.norm(d))
            if dist < r and (v is None or float(d @ v) < -1e-6):
                return f"camera {dist:.2f} m from {name} and closing (keep-out {r:.2f} m)"
        return None
