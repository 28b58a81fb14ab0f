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
pixels*: those inside the footprint grown by :data:`RIM` whose colour the table around
it does not show, less the silhouettes of the
other objects (their footprint prisms projected). Without that, the table's own pattern,
which does not move, pins the search to no shift. The template is searched in the look's
patch over shifts up to :data:`SEARCH` and small turns (:data:`TURNS`: a target image's
object is turned by a few degrees, the robot sets it down square) by normalised
cross-correlation; the best shift is refined to a fraction of a pixel.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy import ndimage

from planning.camera import PinholeCamera
from planning.catalogue import Catalogue, default_catalogue
from vision.geometry import root_of
from vision.perceived import PerceivedObject, PerceivedScene

RESOLUTION = 0.001  # m per rectified pixel
MARGIN = 0.03  # m of table around the footprint in the patch (for the table's colour)
RIM = 0.015  # m around the footprint in which the object's own pixels are looked for
SEARCH = 0.02  # m the search reaches each way
TURNS = tuple(float(t) for t in range(-6, 7))  # degrees tried
TABLE_BIN = 8.0  # Lab units (OpenCV's 8-bit scale) of a bin of the table's colours
BINS = int(256 // TABLE_BIN)
TABLE_COUNT = 3  # pixels that make a bin one of the table's colours
MIN_PIXELS = 40  # object pixels a template needs (a knife's visible handle has hundreds)
MIN_SHIFT = 0.005  # m: a shift below half the goal check's 1 cm is left alone
MIN_SCORE = 0.7  # least correlation of the object's pixels for a shift to be acted on
CONFIRM = 0.8  # a move is confirmed when the next look finds at most this share of its shift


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

    @property
    def trusted(self) -> bool:
        """Sure enough, and far enough, to move the object for: at least
        :data:`MIN_SHIFT`, a correlation of at least :data:`MIN_SCORE`, and off the
        search's border (a best shift there is a sign of a wrong match, not of a far
        move)."""
        if self.score < MIN_SCORE or self.distance < MIN_SHIFT:
            return False
        edge = SEARCH - 2 * RESOLUTION
        return abs(self.shift[0]) < edge and abs(self.shift[1]) < edge


def rectify(
    image: np.ndarray,
    camera: PinholeCamera,
    centre: tuple[float, float],
    shape: tuple[int, int],
    z: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``image`` resampled onto a table-frame grid of ``shape`` (rows, columns) centred
    on ``centre`` at height ``z``: columns along x, rows along y, :data:`RESOLUTION`
    apart; and which of its pixels the image saw (a grid point that projects off the
    image, or nowhere, is not seen: black, and False)."""
    rows, cols = shape
    xs = centre[0] + (np.arange(cols) - (cols - 1) / 2) * RESOLUTION
    ys = centre[1] + (np.arange(rows) - (rows - 1) / 2) * RESOLUTION
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
    with np.errstate(all="ignore"):
        uv = camera.project(pts).reshape(gx.shape + (2,))
    h, w = image.shape[:2]
    seen = np.isfinite(uv).all(axis=2)
    seen &= (uv[..., 0] >= 0) & (uv[..., 0] <= w - 1) & (uv[..., 1] >= 0) & (uv[..., 1] <= h - 1)
    uv = np.where(seen[..., None], uv, -1.0).astype(np.float32)
    out = cv2.remap(image, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    return out, seen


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


def object_pixels(
    patch_lab: np.ndarray,
    free: np.ndarray,
    size: tuple[float, float],
    own: np.ndarray | None = None,
) -> np.ndarray:
    """Which pixels of a rectified patch (Lab, float) are the object's: inside its
    footprint grown by :data:`RIM` (and inside its own silhouette ``own``, grown alike: a
    tall object's sides show beyond its footprint), in ``free`` (no other object), and of
    a colour the table does not show. The table's colours are those of the free pixels
    outside all that, binned (:data:`TABLE_BIN` Lab units, a bin's neighbours included),
    so that a pattern of several colours (stripes, a weave) is all table. Grown by two
    pixels so that the object's edges are in."""
    h, w = free.shape
    yy, xx = np.mgrid[0:h, 0:w]
    rim = RIM / RESOLUTION
    inner = (np.abs(xx - (w - 1) / 2) < size[0] / 2 / RESOLUTION + rim) & (
        np.abs(yy - (h - 1) / 2) < size[1] / 2 / RESOLUTION + rim
    )
    if own is not None:
        k = 2 * int(round(rim)) + 1
        inner |= cv2.dilate(own.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    ring = free & ~inner
    if ring.sum() < 50:
        return np.zeros_like(free)
    bins = np.clip((patch_lab / TABLE_BIN).astype(np.int32), 0, BINS - 1)
    flat = (bins[..., 0] * BINS + bins[..., 1]) * BINS + bins[..., 2]
    seen = np.bincount(flat[ring], minlength=BINS**3).reshape(BINS, BINS, BINS) >= TABLE_COUNT
    table = ndimage.binary_dilation(seen, structure=np.ones((3, 3, 3), bool))
    far = ~table.reshape(-1)[flat]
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
    margin = MARGIN + _sides(target_camera, obj)
    shape = (
        int(round((obj.size[1] + 2 * margin) / RESOLUTION)),
        int(round((obj.size[0] + 2 * margin) / RESOLUTION)),
    )
    tpatch, tseen = rectify(target, target_camera, obj.xy, shape, obj.top)
    own, _ = rectify(
        silhouettes(target.shape, target_camera, [obj]), target_camera, obj.xy, shape, obj.top
    )
    hidden, _ = rectify(
        silhouettes(target.shape, target_camera, others), target_camera, obj.xy, shape, obj.top
    )
    free = (hidden < 128) & tseen
    free = cv2.erode(free.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    tlab = cv2.cvtColor(tpatch, cv2.COLOR_BGR2LAB).astype(np.float32)
    mine = object_pixels(tlab, free, obj.size, own >= 128)
    if int(mine.sum()) < MIN_PIXELS:
        return None
    reach = int(round(SEARCH / RESOLUTION))
    h, w = shape
    wide = (h + 2 * reach, w + 2 * reach)
    lpatch, lseen = rectify(look, look_camera, obj.xy, wide, obj.top)
    llab = cv2.cvtColor(lpatch, cv2.COLOR_BGR2LAB).astype(np.float32)
    # what the look did not see (past the image's edge) is painted with the table's
    # colour, not copied from the edge
    blank = ~lseen
    if blank.all():
        return None
    llab[blank] = np.median(llab[~blank], axis=0)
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


def _sides(camera: PinholeCamera, obj: Footprint) -> float:
    """How far (m) a tall object's sides show beyond its footprint on the plane of its
    top: its bottom corners, seen through ``camera``, taken to that plane."""
    hx, hy = obj.size[0] / 2, obj.size[1] / 2
    corners = np.array(
        [[obj.xy[0] + sx * hx, obj.xy[1] + sy * hy] for sx in (-1, 1) for sy in (-1, 1)]
    )
    bottom = np.c_[corners, np.full(4, obj.bottom)]
    with np.errstate(all="ignore"):
        seen = camera.pixel_to_table(camera.project(bottom), obj.top)
    d = np.abs(seen - corners).max() if np.isfinite(seen).all() else 0.0
    return float(min(d, 0.1))


def _peak(r: np.ndarray, u: int, v: int) -> tuple[float, float]:
    """A parabola's offset through the correlation's peak and its neighbours, per axis."""

    def off(a: float, b: float, c: float) -> float:
        den = a - 2 * b + c
        return 0.0 if den >= 0 else float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))

    h, w = r.shape
    du = off(r[v, u - 1], r[v, u], r[v, u + 1]) if 0 < u < w - 1 else 0.0
    dv = off(r[v - 1, u], r[v, u], r[v + 1, u]) if 0 < v < h - 1 else 0.0
    return du, dv


def confirmed(before: float, after: Alignment | None) -> bool:
    """Whether the look after a move of ``before`` (m) confirms it: the object is found,
    and within :data:`MIN_SHIFT` of where the target image shows it or at least
    :data:`CONFIRM` nearer than before. A move the next look does not confirm was made on
    a wrong match and is undone (the settle passes)."""
    if after is None:
        return False
    return after.distance < MIN_SHIFT or after.distance <= CONFIRM * before


def footprint(o: PerceivedObject, cat: Catalogue) -> Footprint:
    """Where the target image shows ``o``: its reading, footprint and heights."""
    v = o.target
    return Footprint(tuple(v.xy), tuple(o.size), max(0.0, v.top_z - cat.get(o.cls).height), v.top_z)


def align_pair(
    pair: PerceivedScene,
    target: np.ndarray,
    target_camera: PinholeCamera,
    look: np.ndarray,
    look_camera: PinholeCamera,
    cat: Catalogue | None = None,
    extra: Sequence[Footprint] = (),
    only: set[str] | None = None,
) -> dict[str, Alignment | None]:
    """Every object of ``pair`` that stands on the table in the target image (of
    ``only``, if given), aligned between the target image and ``look`` (None: too little
    of it shows there). The other objects are masked where the target image shows them,
    and ``extra`` ones too (the console's: objects the operator added); what stands on
    it also where the robot stacks it: centred (the planner's model)."""
    cat = cat or default_catalogue()
    feet = {o.id: footprint(o, cat) for o in pair.objects}
    ids = [o.id for o in pair.objects]
    index = {oid: j for j, oid in enumerate(ids)}
    on = [index.get(o.target.on) if o.target.on is not None else None for o in pair.objects]
    out: dict[str, Alignment | None] = {}
    for o in pair.objects:
        if o.target.on is not None or (only is not None and o.id not in only):
            continue
        others = [f for k, f in feet.items() if k != o.id] + list(extra)
        # what stands on it is off-centre in the target image as set down by hand, and
        # centred on it where the robot stacked it: masked at both places
        me = index[o.id]
        others += [
            replace(feet[k], xy=feet[o.id].xy)
            for j, k in enumerate(ids)
            if j != me and root_of(on, j) == me
        ]
        out[o.id] = align(target, target_camera, look, look_camera, feet[o.id], others)
    return out
