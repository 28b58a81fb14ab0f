"""A colour descriptor per detection, to tell instances of one class apart across the
two images (the renderer colours each instance from its class's palette).

The descriptor is the mean colour of the object's own pixels (the inner part of its
visible box, without the pixels of smaller detections inside it, i.e. what stands on
it, without table-coloured pixels and without pixels of the colour just around the
box, i.e. what it lies on: a thin fork's box is mostly the lid of the box under it)
divided by the table's colour, in log units.
Both images of a pair show the same table, so dividing by it cancels most of what the
light changes between them (gain, tint); what is left is the object's own colour.
"""

from __future__ import annotations

from collections.abc import Callable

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


CLIPPED = 250  # a pixel with a channel this bright has lost its hue to the highlight
CLIPPED_SHARE = 0.5  # clipped pixels are left out only while they are fewer than this
OCCLUDER_SCORE = 0.25  # detections this sure hide what lies under their box


def _region(d: Detection, shrink: float, w: int, h: int) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = d.box_visible
    bw, bh = x1 - x0, y1 - y0
    c0, c1 = int(max(0, x0 + shrink * bw)), int(min(w, x1 - shrink * bw + 1))
    r0, r1 = int(max(0, y0 + shrink * bh)), int(min(h, y1 - shrink * bh + 1))
    return c0, c1, r0, r1


RING_PX = 3  # width of the ring around a box whose colour is the object's surround
# (share of the box cut from each side, leave out what stands on it, leave out the
# surround's colour): tried in order until enough of the object's own pixels are left
ATTEMPTS = (
    (SHRINK, True, True),
    (0.05, True, True),
    (SHRINK, True, False),
    (0.05, True, False),
    (SHRINK, False, False),
)


def surround_colour(bgr: np.ndarray, box, table: np.ndarray) -> np.ndarray:
    """The median colour (log ratio to the table) of a thin ring just outside ``box``:
    what the object stands on or lies in (a box's lid under a fork, a pot's inside
    around an apple), the table where it stands alone."""
    h, w = bgr.shape[:2]
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    a0, b0 = max(0, x0 - RING_PX), max(0, y0 - RING_PX)
    a1, b1 = min(w, x1 + RING_PX + 1), min(h, y1 + RING_PX + 1)
    parts = [
        bgr[b0 : max(b0, y0), a0:a1],
        bgr[min(b1, y1 + 1) : b1, a0:a1],
        bgr[max(b0, y0) : min(b1, y1 + 1), a0 : max(a0, x0)],
        bgr[max(b0, y0) : min(b1, y1 + 1), min(a1, x1 + 1) : a1],
    ]
    px = np.concatenate([p.reshape(-1, 3) for p in parts])
    if len(px) == 0:
        return np.zeros(3, np.float32)
    return np.log((np.median(px, axis=0).astype(np.float32) + 1.0) / table)


def descriptors(
    bgr: np.ndarray,
    dets: list[Detection],
    may_stand_on: Callable[[str, str], bool] | None = None,
) -> np.ndarray:
    """``(N, 3)`` log colour ratios (object over table, per BGR channel). The inner
    part of the box is tried first; where what stands on the object covers it (a bowl
    in a pot), the whole box less that cover is used, so the pot is described by its
    rim, not by the bowl. A cover is a smaller detection, or, given ``may_stand_on``
    (child class, base class: the catalogue's rule), any detection that may stand on
    this one: a knife laid across a paper cup has the larger box, yet hides the cup."""
    table = table_colour(bgr).astype(np.float32) + 1.0
    h, w = bgr.shape[:2]
    out = np.zeros((len(dets), 3), np.float32)
    covers = [o for o in dets if o.score >= OCCLUDER_SCORE]
    for k, d in enumerate(dets):
        area = (d.box_visible[2] - d.box_visible[0]) * (d.box_visible[3] - d.box_visible[1])
        around = surround_colour(bgr, d.box_visible, table)
        chosen = None
        for shrink, exclude, surround in ATTEMPTS:
            c0, c1, r0, r1 = _region(d, shrink, w, h)
            if c1 <= c0 or r1 <= r0:
                continue
            raw = bgr[r0:r1, c0:c1]
            patch = np.log((raw.astype(np.float32) + 1.0) / table)
            sel = np.abs(patch).max(axis=2) > TABLE_LOG
            if surround:  # clipped highlights say nothing of the hue; when most of the
                # object is clipped (a strong light), what is left is no better
                unclipped = sel & (raw.max(axis=2) < CLIPPED)
                if unclipped.sum() >= CLIPPED_SHARE * sel.sum():
                    sel = unclipped
            if surround:
                sel &= np.abs(patch - around).max(axis=2) > TABLE_LOG
            if exclude:
                for o in covers:
                    if o is d:
                        continue
                    ox0, oy0, ox1, oy1 = o.box_visible
                    smaller = (ox1 - ox0) * (oy1 - oy0) < area
                    if not smaller and not (may_stand_on and may_stand_on(o.cls, d.cls)):
                        continue
                    a0, a1 = int(max(ox0, c0)) - c0, int(min(ox1 + 1, c1)) - c0
                    b0, b1 = int(max(oy0, r0)) - r0, int(min(oy1 + 1, r1)) - r0
                    if a1 > a0 and b1 > b0:
                        sel[b0:b1, a0:a1] = False
            if sel.sum() >= max(8, 0.05 * sel.size):
                chosen = patch[sel]
                break
            if chosen is None and sel.sum() >= 4:
                chosen = patch[sel]
        if chosen is None:
            c0, c1, r0, r1 = _region(d, 0.0, w, h)
            if c1 <= c0 or r1 <= r0:
                continue
            chosen = np.log((bgr[r0:r1, c0:c1].astype(np.float32) + 1.0) / table).reshape(-1, 3)
        out[k] = np.log(np.exp(chosen).mean(axis=0))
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


# Within one image, how light an instance is against the others of its class: the light
# and the shading shift every instance of a class alike between the two images, so the
# order of two grey forks (one dark, one light) survives where their lightness against
# the table does not (seed 9001 pair 252: 2.36 + 1.63 nats for the right match, 2.34 +
# 1.46 for the swap). Weight per log unit, from tools/matching_sweep.py on 2,200 pairs
# the weights never saw (seed 4, 1,600 pairs; seed 10 with camera and light jitter, 600):
# pairs with a wrong match at 0 / 1.5 / 3 / 6 were 31 / 24 / 27 / 35 and 32 / 25 / 30 /
# 39. The 6 used before had been chosen on the 220 pairs of validation seeds 5, 7 and 8,
# where it still does better (2 pairs with a wrong match against 5 at 1.5): ten times as
# many pairs say otherwise. A stacked object's shading, or a neighbour's shadow, moves
# its lightness by more than the gap to the next instance of its class. The
# chroma of the same centred descriptors only hurt (seeds 5, 7, 8 at 10: 203 of 220).
RELATIVE_LIGHTNESS_WEIGHT = 1.5


def class_relative(desc: np.ndarray, dets: list[Detection], min_score: float) -> np.ndarray:
    """Each descriptor less the mean of its class's descriptors in the same image, over
    the detections of at least ``min_score`` (the ones that will be objects); zero for a
    class with fewer than two of them, which has no order to keep."""
    out = np.zeros_like(desc)
    for cls in {d.cls for d in dets}:
        sure = [k for k, d in enumerate(dets) if d.cls == cls and d.score >= min_score]
        if len(sure) < 2:
            continue
        mean = desc[sure].mean(axis=0)
        for k, d in enumerate(dets):
            if d.cls == cls:
                out[k] = desc[k] - mean
    return out


def relative_lightness_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise costs ``(len(a), len(b))`` in nats between :func:`class_relative`
    descriptors: their lightness only (the mean of the log ratios)."""
    return RELATIVE_LIGHTNESS_WEIGHT * np.abs(a.mean(axis=1)[:, None] - b.mean(axis=1)[None, :])
