"""A camera image as terminal text: each character cell shows two pixels (upper half
block, foreground the top pixel, background the bottom one), with marks drawn on top.
Enough to see what a camera looks at and where calibration points fall, in any colour
terminal and without an image protocol."""

from __future__ import annotations

import numpy as np
from rich.text import Text

MARKED = (255, 60, 60)  # where a point was marked (red)
PROJECTED = (60, 255, 60)  # where the calibrated camera puts it (green)


def image_text(
    bgr: np.ndarray,
    width: int = 48,
    marks: list[tuple[np.ndarray, tuple[int, int, int]]] | None = None,
) -> Text:
    """``bgr`` (H, W, 3) downscaled to ``width`` cells; ``marks``: (pixels (N, 2), colour)."""
    import cv2

    h, w = bgr.shape[:2]
    rows = max(1, round(width * h / w / 2))
    small = cv2.resize(bgr, (width, 2 * rows), interpolation=cv2.INTER_AREA)
    rgb = small[:, :, ::-1].astype(int)
    for pts, colour in marks or []:
        for u, v in np.asarray(pts, float).reshape(-1, 2):
            x, y = int(u * width / w), int(v * 2 * rows / h)
            if 0 <= x < width and 0 <= y < 2 * rows:
                rgb[y, x] = colour
    t = Text()
    for r in range(rows):
        for c in range(width):
            top, bottom = rgb[2 * r, c], rgb[2 * r + 1, c]
            t.append(
                "▀",
                style=f"rgb({top[0]},{top[1]},{top[2]}) on rgb({bottom[0]},"
                f"{bottom[1]},{bottom[2]})",
            )
        if r < rows - 1:
            t.append("\n")
    return t
