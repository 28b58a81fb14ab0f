"""Where an object stands in a later look against where the target image shows it, read
from the pixels of both images, not from two readings (docs/architecture.md, "Settling
to the target image").

A reading of a partly hidden object is biased by what hides it: a knife behind a
basket's wall is read 1.4 cm off (pipeline task 20 of seed 12). The bias changes as the
object moves, because the wall then hides another share of it, so the difference of two
readings does not say how far the object lies from where the target image shows it, and
servoing on readings stalls (``tools/settle_probe.py --servo``). The pixels do say it:
the object's visible part, moved by ``d`` on the table, looks the same in the look as
in the target image, moved by ``d``.

So both images are rectified onto the plane of the object's top, around the target
image's reading, at :data:`RESOLUTION` (metres per pixel; each image through its own
camera, so two camera poses compare). The template is the target patch's *object
pixels*: those inside the footprint grown by :data:`RIM` whose colour lies far from the
table's (robust distance over the patch's table pixels), less the silhouettes of the
other objects (their footprint prisms projected). Without that, the table's own pattern,
which does not move, pins the search to no shift. The template is searched in the look's
patch over shifts up to :data:`SEARCH` and small turns (:data:`TURNS`: a target image's
object is turned by a few degrees, the robot sets it down square) by normalised
cross-correlation; the best shift is refined to a fraction of a pixel.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from planning.camera import PinholeCamera

RESOLUTION = 0.001  # m per rectified pixel
MARGIN = 0.03  # m of table around the footprint in the patch (for the table's colour)
RIM = 0.015  # m around the footprint in which the object's own pixels are looked for
SEARCH = 0.02  # m the search reaches each way
TURNS = tuple(float(t) for t in range(-6, 7))  # degrees tried
FOREGROUND = 6.0  # robust distance from the table's colour (in spreads) of an object pixel
MIN_PIXELS = 40  # object pixels a template needs (a knife's visible handle has hundreds)


@dataclass(frozen=True)
class Footprint:
    """An object as the target image shows it: footprint centre (m, table frame),
    footprint (m, x by y) and its bottom and top heights (m)."""

    xy: tuple[float, float]
    size: tuple[float, float]
    bottom: float
    top: float


@dataclass(frozen=True)
class Alignment:
    """``shift``: where the object stands in the look less where the target image
    shows it (m, table frame); ``turn``: degrees; ``score``: the normalised
    cross-correlation of its pixels (-1..1); ``pixels``: how many were compared."""

    shift: tuple[float, float]
    turn: float
    score: float
    pixels: int

    @property
    def distance(self) -> float:
        return float(np.hypot(*self.shift))


def rectify(
    image: np.ndarray,
    camera: PinholeCamera,
    centre: tuple[float, float],
    shape: tuple[int, int],
    z: float,
) -> np.ndarray:
    """``image`` resampled onto a table-frame grid of ``shape`` (rows, columns) centred
    on ``centre`` at height ``z``: columns along x, rows along y, :data:`RESOLUTION`
    apart."""
    rows, cols = shape
    xs = centre[0] + (np.arange(cols) - (cols - 1) / 2) * RESOLUTION
    ys = centre[1] + (np.arange(rows) - (rows - 1) / 2) * RESOLUTION
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
    uv = camera.project(pts).reshape(gx.shape + (2,)).astype(np.float32)
    return cv2.remap(
        image, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


def silhouettes(
    shape: tuple[int, ...], camera: PinholeCamera, others: Sequence[Footprint]
) -> np.ndarray:
    """A mask (uint8, 255 inside) of where ``others`` show in an image of ``shape``: the
    convex hull of each footprint prism's eight corners."""
    mask = np.zeros(shape[:2], np.uint8)
    for o in others:
        hx, hy = o.size[0] / 2, o.size[1] / 2
        corners = np.array(
            [
                [o.xy[0] + sx * hx, o.xy[1] + sy * hy, z]
                for sx in (-1, 1)
                for sy in (-1, 1)
                for z in (o.bottom, o.top)
            ]
        )
        hull = cv2.convexHull(camera.project(corners).astype(np.float32)).astype(np.int32)
        cv2.fillConvexPoly(mask, hull, 255)
    return mask


def object_pixels(patch_lab: np.ndarray, free: np.ndarray, size: tuple[float, float]) -> np.ndarray:
    """Which pixels of a rectified patch (Lab, float) are the object's: inside its
    footprint grown by :data:`RIM`, in ``free`` (no other object), and far from the
    table's colour, which is read robustly (median and spread) from the free pixels
    outside that rim. Grown by two pixels so that the object's edges are in."""
    h, w = free.shape
    yy, xx = np.mgrid[0:h, 0:w]
    rim = RIM / RESOLUTION
    inner = (np.abs(xx - (w - 1) / 2) < size[0] / 2 / RESOLUTION + rim) & (
        np.abs(yy - (h - 1) / 2) < size[1] / 2 / RESOLUTION + rim
    )
    table = patch_lab[free & ~inner]
    if len(table) < 50:
        return np.zeros_like(free)
    med = np.median(table, axis=0)
    spread = np.median(np.abs(table - med), axis=0) * 1.4826 + 1.0
    far = np.sqrt((((patch_lab - med) / spread) ** 2).sum(axis=2)) > FOREGROUND
    far = cv2.dilate(far.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    return far & free & inner


def align(
    target: np.ndarray,
    target_camera: PinholeCamera,
    look: np.ndarray,
    look_camera: PinholeCamera,
    obj: Footprint,
    others: Sequence[Footprint] = (),
) -> Alignment | None:
    """How far ``obj`` (as the target image shows it, among ``others``) has moved in
    ``look``; None where the target image shows too little of it to compare."""
    shape = (
        int(round((obj.size[1] + 2 * MARGIN) / RESOLUTION)),
        int(round((obj.size[0] + 2 * MARGIN) / RESOLUTION)),
    )
    tpatch = rectify(target, target_camera, obj.xy, shape, obj.top)
    shown = silhouettes(target.shape, target_camera, others)
    hidden = rectify(shown, target_camera, obj.xy, shape, obj.top)
    free = cv2.erode((hidden < 128).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    tlab = cv2.cvtColor(tpatch, cv2.COLOR_BGR2LAB).astype(np.float32)
    mine = object_pixels(tlab, free, obj.size)
    if int(mine.sum()) < MIN_PIXELS:
        return None
    reach = int(round(SEARCH / RESOLUTION))
    h, w = shape
    lpatch = rectify(look, look_camera, obj.xy, (h + 2 * reach, w + 2 * reach), obj.top)
    llab = cv2.cvtColor(lpatch, cv2.COLOR_BGR2LAB).astype(np.float32)
    centre = ((w - 1) / 2, (h - 1) / 2)
    best: tuple[float, float, np.ndarray, tuple[int, int], int] | None = None
    for turn in TURNS:
        rot = cv2.getRotationMatrix2D(centre, turn, 1.0)
        tmpl = cv2.warpAffine(
            tlab, rot, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        m = cv2.warpAffine(mine.astype(np.uint8) * 255, rot, (w, h), flags=cv2.INTER_NEAREST)
        count = int((m > 0).sum())
        if count < MIN_PIXELS:
            continue
        r = cv2.matchTemplate(llab, tmpl, cv2.TM_CCOEFF_NORMED, mask=m.astype(np.float32))
        r = np.nan_to_num(r, nan=-1.0, posinf=-1.0, neginf=-1.0)
        _, top, _, loc = cv2.minMaxLoc(r)
        if best is None or top > best[0]:
            best = (top, turn, r, loc, count)
    if best is None:
        return None
    score, turn, r, (u, v), count = best
    du, dv = _peak(r, u, v)
    shift = ((u + du - reach) * RESOLUTION, (v + dv - reach) * RESOLUTION)
    return Alignment(shift, turn, float(score), count)


def _peak(r: np.ndarray, u: int, v: int) -> tuple[float, float]:
    """A parabola's offset through the correlation's peak and its neighbours, per axis."""

    def off(a: float, b: float, c: float) -> float:
        den = a - 2 * b + c
        return 0.0 if den >= 0 else float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))

    h, w = r.shape
    du = off(r[v, u - 1], r[v, u], r[v, u + 1]) if 0 < u < w - 1 else 0.0
    dv = off(r[v - 1, u], r[v, u], r[v + 1, u]) if 0 < v < h - 1 else 0.0
    return du, dv
