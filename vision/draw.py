"""Drawing detections on BGR images: one box with its label (:func:`draw_box`, which the
console's image view uses too), and a perceived pair side by side with boxes, labels,
scores, stacking and the match (one colour per object in both images)."""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from vision.perceived import PerceivedScene

Colour = tuple[int, int, int]  # BGR


def object_colour(k: int) -> Colour:
    """A distinct BGR colour for the ``k``-th object (golden-ratio hues)."""
    r, g, b = colorsys.hsv_to_rgb((k * 0.618034) % 1.0, 0.9, 1.0)
    return int(b * 255), int(g * 255), int(r * 255)


def draw_box(
    canvas: np.ndarray,
    box: tuple[int, int, int, int],
    colour: Colour,
    text: str = "",
    thickness: int = 2,
    font_scale: float = 0.4,
) -> None:
    """A rectangle ``(x0, y0, x1, y1)`` in pixels on ``canvas`` (in place), with ``text``
    on a filled tab above it (inside the image where the box touches the top)."""
    x0, y0, x1, y1 = box
    cv2.rectangle(canvas, (x0, y0), (x1, y1), colour, thickness)
    if text:
        _label(canvas, text, (x0, max(12, y0 - 4)), colour, font_scale)


def draw_pair(
    initial: np.ndarray, target: np.ndarray, ps: PerceivedScene, scale: float = 1.0
) -> np.ndarray:
    """One BGR image: initial on the left, target on the right, with the detections."""
    panels = []
    for view, img in (("initial", initial), ("target", target)):
        canvas = img.copy()
        if scale != 1.0:
            canvas = cv2.resize(canvas, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        for k, o in enumerate(ps.objects):
            v = o.view(view)
            col = object_colour(k)
            x0, y0, x1, y1 = (int(round(c * scale)) for c in v.box)
            px, py = (int(round(c * scale)) for c in v.point_px)
            cv2.drawMarker(canvas, (px, py), col, cv2.MARKER_CROSS, 8, 2)
            text = f"{o.id} {max(o.class_scores.values()):.2f}"
            if v.on:
                text += f" on {v.on}"
            draw_box(canvas, (x0, y0, x1, y1), col, text)
        cv2.putText(canvas, view, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 3)
        cv2.putText(canvas, view, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 1)
        panels.append(canvas)
    h = max(p.shape[0] for p in panels)
    gap = np.full((h, 8, 3), 255, np.uint8)
    return np.concatenate([panels[0], gap, panels[1]], axis=1)


def _label(img: np.ndarray, text: str, org: tuple[int, int], col: Colour, s: float = 0.4) -> None:
    font = cv2.FONT_HERSHEY_SIMPLEX
    (w, h), _ = cv2.getTextSize(text, font, s, 1)
    x, y = org
    cv2.rectangle(img, (x, y - h - 3), (x + w + 2, y + 2), col, -1)
    cv2.putText(img, text, (x + 1, y - 1), font, s, (0, 0, 0), 1, cv2.LINE_AA)
