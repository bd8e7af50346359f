"""The camera-monitor overlay (paper sec. 4.3): what the instructor sees on the camera's display.

:func:`draw_overlay` draws, with OpenCV primitives only (no fonts or images to ship):

* the **shot icon**, top left: a head (instructor shot), two hands (action shot), a pointing
  finger at an object (object shot), a circling arrow (orbit), a camera on a rail (truck);
* two **pointing indicators**, bottom left: ``L`` and ``R`` dots for the instructor's left and
  right hands, green while that hand is pointing, red otherwise (the paper's red/green dots);
* **framing** (``NORMAL``/``TIGHT``), **angle** (``STANDARD``/``HIGH``) and **movement**
  (``TRACK``/``STATIC``/``ORBIT``/``TRUCK``; orbit and truck highlighted) badges, top right.

::

    frame = draw_overlay(frame_rgb, {"shot": "point", "kind": "object", "point_left": False,
                                     "point_right": True, "framing": "tight", "angle": "standard",
                                     "movement": "none"})

The input frame is not modified; the result is a new HxWx3 uint8 array in the same channel
order (the colours below are RGB; pass ``bgr=True`` for BGR frames).
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

#: shot kinds that have their own icon; anything else gets a question mark
ICON_KINDS = ("instructor", "action", "object", "orbit", "truck")

#: movements that are camera moves rather than following a subject
MOVING_KINDS = ("orbit", "truck")

GREEN = (40, 200, 80)
RED = (225, 50, 50)
WHITE = (255, 255, 255)
PANEL = (20, 20, 20)
ACCENT = (255, 200, 40)


def movement_of(info: Mapping) -> str:
    """The movement to show: ``info["movement"]`` if given, else the kind for orbit/truck shots."""
    mv = info.get("movement")
    if mv and mv not in ("none", "static", None):
        return str(mv)
    kind = str(info.get("kind") or "")
    return kind if kind in MOVING_KINDS else "static"


def _panel(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, alpha: float = 0.55) -> None:
    import cv2

    h, w = img.shape[:2]
    x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
    if x1 <= x0 or y1 <= y0:
        return
    roi = img[y0:y1, x0:x1]
    dark = np.empty_like(roi)
    dark[:] = PANEL
    cv2.addWeighted(dark, alpha, roi, 1 - alpha, 0, dst=roi)


def draw_icon(img: np.ndarray, kind: str, x: int, y: int, size: int, color=WHITE) -> None:
    """Draw the icon for shot ``kind`` in the square with top-left ``(x, y)`` and side ``size``."""
    import cv2

    s = float(size)
    th = max(1, int(round(s / 18)))
    aa = cv2.LINE_AA

    def P(u: float, v: float) -> tuple[int, int]:
        return int(round(x + u * s)), int(round(y + v * s))

    def L(u: float) -> int:
        return max(1, int(round(u * s)))

    if kind == "instructor":  # head and shoulders
        cv2.circle(img, P(0.5, 0.36), L(0.19), color, -1, aa)
        cv2.ellipse(img, P(0.5, 0.98), (L(0.36), L(0.36)), 0, 180, 360, color, -1, aa)
    elif kind == "action":  # two open hands
        for cx, mirror in ((0.28, -1), (0.72, 1)):
            cv2.ellipse(img, P(cx, 0.68), (L(0.11), L(0.14)), 0, 0, 360, color, -1, aa)
            for i, dx in enumerate((-0.075, -0.025, 0.025, 0.075)):
                top = 0.22 if i in (1, 2) else 0.3
                cv2.line(img, P(cx + dx, 0.6), P(cx + dx * 1.3, top), color, L(0.045), aa)
            # thumb
            cv2.line(img, P(cx + mirror * 0.09, 0.7), P(cx + mirror * 0.19, 0.5), color, L(0.045), aa)
    elif kind == "object":  # a fist with a pointing index finger, aimed at a cube
        cv2.circle(img, P(0.2, 0.62), L(0.13), color, -1, aa)
        cv2.line(img, P(0.25, 0.55), P(0.52, 0.42), color, L(0.06), aa)
        # the cube
        c = [P(0.62, 0.42), P(0.86, 0.42), P(0.86, 0.66), P(0.62, 0.66)]
        off = (L(0.08), -L(0.08))
        back = [(px + off[0], py + off[1]) for px, py in c]
        cv2.polylines(img, [np.array(c, np.int32)], True, color, th, aa)
        cv2.polylines(img, [np.array([c[0], back[0], back[1], c[1]], np.int32)], False, color, th, aa)
        cv2.polylines(img, [np.array([c[1], back[1], back[2], c[2]], np.int32)], False, color, th, aa)
    elif kind == "orbit":  # a circling arrow about the subject
        cv2.circle(img, P(0.5, 0.5), L(0.08), color, -1, aa)
        cv2.ellipse(img, P(0.5, 0.5), (L(0.36), L(0.22)), 0, 20, 320, color, max(th, 2), aa)
        a = math.radians(320)
        tip = (0.5 + 0.36 * math.cos(a), 0.5 + 0.22 * math.sin(a))
        tang = (-0.36 * math.sin(a), 0.22 * math.cos(a))
        n = math.hypot(*tang)
        tx, ty = tang[0] / n, tang[1] / n
        head = [P(*tip), P(tip[0] - 0.14 * tx + 0.08 * ty, tip[1] - 0.14 * ty - 0.08 * tx),
                P(tip[0] - 0.14 * tx - 0.08 * ty, tip[1] - 0.14 * ty + 0.08 * tx)]
        cv2.fillPoly(img, [np.array(head, np.int32)], color, aa)
    elif kind == "truck":  # a camera above a double-headed horizontal arrow
        cv2.rectangle(img, P(0.22, 0.2), P(0.62, 0.5), color, -1, aa)
        cv2.fillPoly(img, [np.array([P(0.62, 0.3), P(0.8, 0.2), P(0.8, 0.5), P(0.62, 0.4)], np.int32)], color, aa)
        cv2.arrowedLine(img, P(0.5, 0.76), P(0.92, 0.76), color, max(th, 2), aa, tipLength=0.25)
        cv2.arrowedLine(img, P(0.5, 0.76), P(0.08, 0.76), color, max(th, 2), aa, tipLength=0.25)
    else:
        cv2.putText(img, "?", P(0.28, 0.82), cv2.FONT_HERSHEY_DUPLEX, s / 40, color, max(th, 2), aa)


def _text(img, text, org, scale, color=WHITE, thick=1):
    import cv2

    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, thick, cv2.LINE_AA)


def draw_overlay(frame: np.ndarray, info: Mapping, bgr: bool = False) -> np.ndarray:
    """Return a copy of ``frame`` with the camera-monitor widgets drawn on it.

    ``info`` keys (all optional): ``shot`` (name), ``kind`` (icon), ``point_left``,
    ``point_right`` (bools), ``framing`` ("normal"|"tight"), ``angle`` ("standard"|"high"),
    ``movement`` ("none"|"orbit"|"truck"), ``t`` (seconds, shown bottom right).
    """
    import cv2

    img = np.ascontiguousarray(frame, dtype=np.uint8).copy()
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"draw_overlay: expected an HxWx3 uint8 frame, got shape {img.shape}")

    def col(c):
        return c[::-1] if bgr else c

    h, w = img.shape[:2]
    k = h / 360.0
    pad = int(round(10 * k))
    icon = int(round(56 * k))
    fs = 0.5 * k
    ft = max(1, int(round(1.2 * k)))

    # shot icon + name, top left
    kind = str(info.get("kind") or "")
    shot = str(info.get("shot") or kind or "-")
    label_w = int(max(icon, cv2.getTextSize(shot, cv2.FONT_HERSHEY_SIMPLEX, fs, ft)[0][0]))
    _panel(img, pad, pad, pad + label_w + 2 * pad, pad + icon + int(30 * k))
    draw_icon(img, kind, pad + pad // 2 + (label_w - icon) // 2 + pad // 2, pad + pad // 2, icon - pad, col(WHITE))
    _text(img, shot, (pad + pad, pad + icon + int(20 * k)), fs, col(WHITE), ft)

    # pointing indicators, bottom left
    r = int(round(11 * k))
    y = h - pad - r - int(18 * k)
    _panel(img, pad, y - r - pad, pad + 4 * r + 3 * pad, h - pad)
    for i, (side, key) in enumerate((("L", "point_left"), ("R", "point_right"))):
        cx = pad + pad + r + i * (2 * r + pad)
        on = bool(info.get(key))
        cv2.circle(img, (cx, y), r, col(GREEN if on else RED), -1, cv2.LINE_AA)
        cv2.circle(img, (cx, y), r, col(WHITE), 1, cv2.LINE_AA)
        tw = cv2.getTextSize(side, cv2.FONT_HERSHEY_SIMPLEX, fs, ft)[0][0]
        _text(img, side, (cx - tw // 2, h - pad - int(4 * k)), fs, col(WHITE), ft)

    # badges, top right
    framing = str(info.get("framing") or "normal")
    angle = str(info.get("angle") or "standard")
    movement = movement_of(info)
    badges = [("FRAMING", framing.upper(), framing != "normal"),
              ("ANGLE", angle.upper(), angle != "standard"),
              ("MOVE", movement.upper(), movement in MOVING_KINDS)]
    bw = int(162 * k)
    bh = int(22 * k)
    for i, (name, value, highlight) in enumerate(badges):
        y0 = pad + i * (bh + int(4 * k))
        x0 = w - pad - bw
        _panel(img, x0, y0, x0 + bw, y0 + bh)
        _text(img, name, (x0 + int(6 * k), y0 + bh - int(7 * k)), 0.38 * k, col(WHITE), 1)
        _text(img, value, (x0 + int(70 * k), y0 + bh - int(6 * k)), fs, col(ACCENT if highlight else WHITE), ft)

    if info.get("t") is not None:
        ts = f"{float(info['t']):7.2f} s"
        tw = cv2.getTextSize(ts, cv2.FONT_HERSHEY_SIMPLEX, fs, ft)[0][0]
        _panel(img, w - pad - tw - pad, h - pad - int(24 * k), w - pad, h - pad)
        _text(img, ts, (w - pad - tw - pad // 2, h - pad - int(7 * k)), fs, col(WHITE), ft)
    return img
