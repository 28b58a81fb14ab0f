"""A colour descriptor per detection, to tell instances of one class apart across the
two images (the renderer colours each instance from its class's palette).

The descriptor is the mean colour of the object's own pixels (the inner part of its
visible box, without the pixels of smaller detections inside it, i.e. what stands on
it, and without table-coloured pixels) divided by the table's colour, in log units.
Both images of a pair show the same table, so dividing by it cancels most of what the
light changes between them (gain, tint); what is left is the object's own colour.
"""

from __future__ import annotations

import numpy as np

from vision.decode import Detection

SHRINK = 0.2  # share of the box cut from each side
TABLE_LOG = 0.06  # pixels within this (log units, every channel) of the table = table


def table_colour(img: np.ndarray) -> np.ndarray:
    """The table's colour: the median of the image border (objects rarely cover it)."""
    border = np.concatenate(
        [
            img[:4].reshape(-1, 3),
            img[-4:].reshape(-1, 3),
            img[:, :4].reshape(-1, 3),
            img[:, -4:].reshape(-1, 3),
        ]
    )
    return np.median(border, axis=0)


def descriptors(bgr: np.ndarray, dets: list[Detection]) -> np.ndarray:
    """``(N, 3)`` log colour ratios (object over table, per BGR channel)."""
    table = table_colour(bgr).astype(np.float32) + 1.0
    h, w = bgr.shape[:2]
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
        if r1 <= r0 or c1 <= c0:
            continue
        patch = np.log((bgr[r0:r1, c0:c1].astype(np.float32) + 1.0) / table)
        if patch.size == 0:
            continue
        not_table = np.abs(patch).max(axis=2) > TABLE_LOG
        sel = keep & not_table
        if sel.sum() < 4:
            sel = keep if keep.sum() >= 4 else np.ones_like(keep)
        out[k] = np.log(np.exp(patch[sel]).mean(axis=0))
    return out


CHROMA_WEIGHT = 20.0  # per log unit of hue / saturation difference
INTENSITY_WEIGHT = 3.0  # per log unit of lightness difference (shading blurs it)


def colour_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise costs ``(len(a), len(b))`` between descriptors, in nats: chroma (the
    log ratios less their mean) weighs much more than lightness, which the light
    direction changes on a curved object (measured on rendered pairs: the same
    instance differs by 0.02 in chroma at the median, other instances by 0.2)."""
    ia, ib = a.mean(axis=1, keepdims=True), b.mean(axis=1, keepdims=True)
    ca, cb = a - ia, b - ib
    chroma = np.linalg.norm(ca[:, None, :] - cb[None, :, :], axis=2)
    light = np.abs(ia[:, None, 0] - ib[None, :, 0])
    return CHROMA_WEIGHT * chroma + INTENSITY_WEIGHT * light
