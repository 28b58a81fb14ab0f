"""A colour descriptor per detection, to tell instances of one class apart across the
two images (the renderer colours each instance from its class's palette).

The descriptor is the mean CIE Lab colour of the object's own pixels: the inner part
of its visible box, without the pixels of smaller detections inside it (what stands
on it) and without table-coloured pixels. Light changes between the two images
mostly change lightness, so the distance weighs chroma more than lightness.
"""

from __future__ import annotations

import cv2
import numpy as np

from vision.decode import Detection

SHRINK = 0.2  # share of the box cut from each side
TABLE_DISTANCE = 12.0  # Lab units: closer than this to the table colour = table
L_WEIGHT = 0.4


def table_colour(lab: np.ndarray) -> np.ndarray:
    """The table's colour: the median of the image border (objects rarely cover it)."""
    border = np.concatenate(
        [
            lab[:4].reshape(-1, 3),
            lab[-4:].reshape(-1, 3),
            lab[:, :4].reshape(-1, 3),
            lab[:, -4:].reshape(-1, 3),
        ]
    )
    return np.median(border, axis=0)


def descriptors(bgr: np.ndarray, dets: list[Detection]) -> np.ndarray:
    """``(N, 3)`` mean Lab colours (float, L in 0..100) of the detections."""
    lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2LAB).astype(np.float32)
    lab[..., 0] *= 100.0 / 255.0
    lab[..., 1:] -= 128.0
    table = table_colour(lab)
    h, w = lab.shape[:2]
    out = np.zeros((len(dets), 3), np.float32)
    for k, d in enumerate(dets):
        x0, y0, x1, y1 = d.box_visible
        bw, bh = x1 - x0, y1 - y0
        c0, c1 = int(max(0, x0 + SHRINK * bw)), int(min(w, x1 - SHRINK * bw + 1))
        r0, r1 = int(max(0, y0 + SHRINK * bh)), int(min(h, y1 - SHRINK * bh + 1))
        if c1 <= c0 or r1 <= r0:
            c0, c1 = int(max(0, d.point[0] - 1)), int(min(w, d.point[0] + 2))
            r0, r1 = int(max(0, d.point[1] - 1)), int(min(h, d.point[1] + 2))
        keep = np.ones((max(r1 - r0, 0), max(c1 - c0, 0)), bool)
        area = bw * bh
        for o in dets:
            if o is d:
                continue
            ox0, oy0, ox1, oy1 = o.box_visible
            if (ox1 - ox0) * (oy1 - oy0) >= area:
                continue
            a0, a1 = int(max(ox0, c0)) - c0, int(min(ox1 + 1, c1)) - c0
            b0, b1 = int(max(oy0, r0)) - r0, int(min(oy1 + 1, r1)) - r0
            if a1 > a0 and b1 > b0:
                keep[b0:b1, a0:a1] = False
        patch = lab[r0:r1, c0:c1]
        if patch.size == 0:
            continue
        not_table = np.linalg.norm(patch - table, axis=2) > TABLE_DISTANCE
        sel = keep & not_table
        if sel.sum() < 4:
            sel = keep if keep.sum() >= 4 else np.ones_like(keep)
        out[k] = patch[sel].mean(axis=0)
    return out


def colour_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise distances ``(len(a), len(b))`` between descriptors."""
    d = a[:, None, :] - b[None, :, :]
    d[..., 0] *= L_WEIGHT
    return np.linalg.norm(d, axis=2)
