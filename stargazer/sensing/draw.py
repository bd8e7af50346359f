"""The sensed skeleton and hand landmarks drawn over the sensing camera's image (monitor preview)::

    rgb, det = source.latest                  # CameraInstructorSource: newest processed frame
    preview = draw_detection(rgb, det)        # a copy; bones in green, hands in yellow/cyan
    jpg = preview_jpeg(preview)               # JPEG bytes for the monitor (in process or over the bus)
"""

from __future__ import annotations

import numpy as np

from .detect import VISIBLE, Detection

#: pose landmark pairs drawn as bones (upper body: what the bench leaves in view)
BONES = ((11, 12), (11, 13), (13, 15), (12, 14), (14, 16), (11, 23), (12, 24), (23, 24), (15, 19), (16, 20),
         (0, 7), (0, 8))
#: hand landmark chains (wrist to each finger tip)
HAND_CHAINS = ((0, 1, 2, 3, 4), (0, 5, 6, 7, 8), (0, 9, 10, 11, 12), (0, 13, 14, 15, 16), (0, 17, 18, 19, 20))
HAND_COLOURS = {"left": (255, 220, 0), "right": (0, 220, 255)}


def draw_detection(rgb: np.ndarray, det: Detection | None) -> np.ndarray:
    """A copy of ``rgb`` with the visible bones, joints and both hands' landmarks drawn on it."""
    import cv2

    out = np.ascontiguousarray(rgb).copy()
    if det is None or det.pose_px is None:
        return out
    px, vis = det.pose_px, det.pose_vis

    def pt(p):
        return int(round(p[0])), int(round(p[1]))

    for a, b in BONES:
        if vis[a] >= VISIBLE and vis[b] >= VISIBLE:
            cv2.line(out, pt(px[a]), pt(px[b]), (0, 255, 0), 2, cv2.LINE_AA)
    for p in det.joints_px.values():
        cv2.circle(out, pt(p), 4, (0, 160, 0), -1, cv2.LINE_AA)
    for side, lm in det.hands.items():
        colour = HAND_COLOURS.get(side, (255, 255, 255))
        for chain in HAND_CHAINS:
            cv2.polylines(out, [np.round(lm[list(chain)]).astype(np.int32)], False, colour, 1, cv2.LINE_AA)
        for p in lm:
            cv2.circle(out, pt(p), 2, colour, -1, cv2.LINE_AA)
    return out


def preview_jpeg(rgb: np.ndarray, quality: int = 70) -> bytes | None:
    """An RGB preview as JPEG bytes (what the monitor's ``/sensing.jpg`` serves), or None if it cannot be encoded."""
    import cv2

    img = np.ascontiguousarray(rgb, np.uint8)
    ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    return jpg.tobytes() if ok else None
