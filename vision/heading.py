"""Which way an object points, as a cue for instance matching.

The robot has no wrist: it never turns an object, so a knife whose handle points left in
the initial image points left in the target image too. Of two knives with the same
handle colour, one pointing left and one right, the heading tells which is which where
the colour cannot (docs/architecture.md, "Consensus and matching").

The cue is read from pixels, without a network. A long box (a utensil, a banana): each
such detection's visible box is cut out, turned to lie along the crop's
width, shrunk to a small grid of log colours (less their mean, split into chroma and
lightness) and compared with the other image's crop as it is and turned by a half turn.
The *gap* is how much worse the crop matches as it is than turned (negative: it points
the same way; positive: it looks turned).

A square box (a pear, an apple, a cup) is read by its *lean*: where its dark part (a
pear's stem: darker than the body and off its hue) lies from its top centre, on the table
in metres, each image through its own camera at the class's height (:func:`lean`). A
crop of a round object is no cue: the perspective of the camera and the shading change
it between two places on the table more than the stem does, and a stem's place within
the box moves with the perspective too (docs/benchmarks/vision/matching.md); on the
table, the stem of an object the robot never turned lies the same way from its centre
wherever it stands. Its gap compares the two leans as they are and turned by quarter
turns.

Not every long class has a heading one can see either (a box's lid looks the same
turned). So the cue is used per class, from a fit on rendered pairs whose labels
say how each instance lies (:mod:`vision.heading_fit`, ``dbrp vision fit-headings``,
written into the weights' sidecar as ``headings``): the gap of the same instance in
both images and of two instances that lie differently, each as a robust normal
distribution; a class is used when the two are well apart, and a pairing then pays the
log-likelihood ratio of "turned" over "the same" (at most :data:`HEADING_CAP` nats;
nothing when the gap looks like the same object's, since two instances may also point
the same way).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from planning.camera import PinholeCamera
from vision.decode import Box, Detection

GRID = 4  # a long box is read on GRID x 4 GRID cells, a square one on 2 GRID x 2 GRID
LONG = 1.6  # a full box this many times longer one way than the other is long
HEADING_CAP = 6.0  # nats, at most, for a pairing that looks turned


def lie(box: Box) -> int:
    """+1 for a box long across the image, -1 for one long along it, 0 otherwise."""
    w, h = box[2] - box[0], box[3] - box[1]
    if w >= LONG * h:
        return 1
    if h >= LONG * w:
        return -1
    return 0


def signature(
    bgr: np.ndarray,
    det: Detection,
    camera: PinholeCamera | None = None,
    height: float | None = None,
) -> np.ndarray | None:
    """A long detection's visible box as a small grid ``(rows, cols, 4)``: log colour
    less its mean, as chroma (3 channels) and lightness (1), turned to lie along the
    width; a square one's :func:`lean` (with a ``camera`` and the class's ``height``).
    None for a box under two pixels wide or high, one that is not finite, or a square
    box with no dark part."""
    way = lie(det.box_full)
    if way == 0:
        if camera is None or height is None:
            return None
        return lean(bgr, det, camera, height)
    if not all(math.isfinite(v) for v in det.box_visible):
        return None
    h, w = bgr.shape[:2]
    x0, y0, x1, y1 = det.box_visible
    a0, b0 = int(max(0, math.floor(x0))), int(max(0, math.floor(y0)))
    a1, b1 = int(min(w, math.ceil(x1) + 1)), int(min(h, math.ceil(y1) + 1))
    if a1 <= a0 + 1 or b1 <= b0 + 1:
        return None
    x = np.log(bgr[b0:b1, a0:a1].astype(np.float32) + 1.0)
    if way == -1:
        x = cv2.rotate(x, cv2.ROTATE_90_CLOCKWISE)
    x = cv2.resize(x, (4 * GRID, GRID), interpolation=cv2.INTER_AREA)
    x = x - x.reshape(-1, 3).mean(axis=0)
    light = x.mean(axis=2, keepdims=True)
    return np.concatenate([x - light, light], axis=2)


DARK = 0.5  # log units darker than the body: a stem (e^0.5 = 1.65 times darker)
DARK_CHROMA = 0.1  # and this far off the body's hue (log units): not its own shade
DARK_INSIDE = 0.8  # within this share of the box's inscribed ellipse (squared radius)
MIN_DARK = 3  # pixels a dark part needs


def dark_spot(bgr: np.ndarray, box: Box) -> tuple[float, float] | None:
    """The centre (image pixels) of the dark part inside ``box``: pixels darker than
    the body (the median of the box's middle half) by :data:`DARK` log units and off
    its hue by :data:`DARK_CHROMA`, inside the box's ellipse (the table shows in the
    corners) and inside the body's outline (the convex hull of the largest patch of the
    body's hue); None when there are fewer than :data:`MIN_DARK`. A shade darkens every
    channel alike, so it keeps the body's hue; a stem does not."""
    if not all(math.isfinite(v) for v in box):
        return None
    h, w = bgr.shape[:2]
    a0, b0 = int(max(0, math.floor(box[0]))), int(max(0, math.floor(box[1])))
    a1, b1 = int(min(w, math.ceil(box[2]) + 1)), int(min(h, math.ceil(box[3]) + 1))
    if a1 - a0 < 6 or b1 - b0 < 6:
        return None
    x = np.log(bgr[b0:b1, a0:a1].astype(np.float32) + 1.0)
    ch, cw = x.shape[:2]
    body = np.median(x[ch // 4 : 3 * ch // 4, cw // 4 : 3 * cw // 4].reshape(-1, 3), axis=0)
    light = x.mean(axis=2) - body.mean()
    hue = np.linalg.norm((x - x.mean(axis=2, keepdims=True)) - (body - body.mean()), axis=2)
    yy, xx = np.mgrid[0:ch, 0:cw]
    ring = ((xx - (cw - 1) / 2) / (cw / 2)) ** 2 + ((yy - (ch - 1) / 2) / (ch / 2)) ** 2
    # the body's outline: the largest patch of its own hue (lit or shaded), filled; a
    # stem lies within it, the dark floor of a pot or a shadow around it does not
    own = ((hue <= DARK_CHROMA) & (light > -2 * DARK)).astype(np.uint8)
    n, comp, stats, _ = cv2.connectedComponentsWithStats(own, connectivity=8)
    if n < 2:
        return None
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    pts = np.column_stack(np.nonzero(comp == biggest))[:, ::-1].astype(np.int32)
    outline = np.zeros((ch, cw), np.uint8)
    cv2.fillConvexPoly(outline, cv2.convexHull(pts), 1)
    outline = cv2.erode(outline, np.ones((3, 3), np.uint8), iterations=2)  # not its rim
    sel = (light < -DARK) & (hue > DARK_CHROMA) & (ring <= DARK_INSIDE) & (outline > 0)
    if int(sel.sum()) < MIN_DARK:
        return None
    return (a0 + float(xx[sel].mean()), b0 + float(yy[sel].mean()))


def lean(
    bgr: np.ndarray, det: Detection, camera: PinholeCamera, height: float
) -> np.ndarray | None:
    """Where a square detection's dark part lies from its top centre (``det.point``),
    on the table in metres ``(dx, dy)``: both pixels taken to the plane at ``height``
    through ``camera``. They lie close together at about that height, so an error in
    it scales the lean a little and does not turn it. None without a dark part."""
    spot = dark_spot(bgr, det.box_full)
    if spot is None or not all(math.isfinite(v) for v in det.point):
        return None
    stem, top = camera.pixel_to_table(np.array([spot, det.point], dtype=float), height)
    d = stem - top
    return d if bool(np.all(np.isfinite(d))) else None


def signatures(
    bgr: np.ndarray,
    dets: list[Detection],
    camera: PinholeCamera | None = None,
    heights: Mapping[str, float] | None = None,
) -> list[np.ndarray | None]:
    """:func:`signature` of each detection (square ones read only with a ``camera`` and
    the classes' ``heights``)."""
    hs = heights or {}
    return [signature(bgr, d, camera, hs.get(d.cls)) for d in dets]


QUARTERS = tuple(np.array([[c, -s], [s, c]]) for c, s in ((0, 1), (-1, 0), (0, -1)))


def gap(a: np.ndarray, b: np.ndarray) -> float:
    """How much worse signature ``b`` matches ``a`` as it is than turned: negative when
    it points the same way. Grids (long boxes): mean absolute difference, against a half
    turn; leans (square boxes, metres): distance, against the three quarter turns."""
    if a.ndim == 1:
        same = float(np.linalg.norm(a - b))
        return same - min(float(np.linalg.norm(a - q @ b)) for q in QUARTERS)
    return float(np.abs(a - b).mean()) - float(np.abs(a - np.rot90(b, 2)).mean())


@dataclass(frozen=True)
class ClassHeading:
    """The gap of one class's same instance in both images, and of two instances that
    point different ways, each as a normal distribution ``(centre, spread)``: the fit's
    median and MAD-based spread (:mod:`vision.heading_fit`)."""

    same: tuple[float, float]
    turned: tuple[float, float]

    @property
    def separation(self) -> float:
        (ms, ss), (mt, st) = self.same, self.turned
        return (mt - ms) / math.sqrt((ss * ss + st * st) / 2)

    def cost(self, g: float) -> float:
        """Nats for a pairing with gap ``g``: the log-likelihood ratio of turned over the
        same, capped; nothing at or below the same object's typical gap, and no less than
        at the turned mean beyond it (the ratio of two normals bends back in the tails)."""
        (ms, ss), (mt, st) = self.same, self.turned
        if g <= ms or mt <= ms:
            return 0.0
        log_same = -0.5 * ((g - ms) / ss) ** 2 - math.log(ss)
        dt = 0.0 if g >= mt else (g - mt) / st
        log_turned = -0.5 * dt * dt - math.log(st)
        return min(HEADING_CAP, max(0.0, log_turned - log_same))


class HeadingError(ValueError):
    """A ``headings`` entry of a sidecar that cannot be used (the message says why)."""


def _pair(row: dict, key: str, where: str) -> tuple[float, float]:
    """``row[key]`` as (centre, spread): two finite numbers, the spread above 0."""
    v = row.get(key)
    numbers = isinstance(v, list) and all(
        isinstance(x, int | float) and not isinstance(x, bool) for x in v
    )
    if not isinstance(v, list) or not numbers or len(v) != 2 or not all(map(math.isfinite, v)):
        raise HeadingError(f"{where}: {key!r} must be two finite numbers, got {v!r}")
    centre, spread = float(v[0]), float(v[1])
    if spread <= 0:
        raise HeadingError(f"{where}: {key!r} has a spread of 0 or less")
    return centre, spread


@dataclass(frozen=True)
class HeadingModel:
    """The classes whose heading the matching uses, from a weights sidecar."""

    classes: dict[str, ClassHeading]

    @classmethod
    def from_sidecar(cls, side: dict, classes: list[str] | None = None) -> HeadingModel | None:
        """The sidecar's ``headings`` entry (None without one: the cue is then not used);
        raises :class:`HeadingError` naming the field that is wrong. ``classes``: the
        weights' classes, the only names a row may have."""
        entry = side.get("headings")
        if entry is None:
            return None
        rows = entry.get("classes") if isinstance(entry, dict) else None
        if not isinstance(rows, dict):
            raise HeadingError("field 'headings' is malformed (no 'classes' table)")
        out: dict[str, ClassHeading] = {}
        for name, r in rows.items():
            where = f"field 'headings', class {name!r}"
            if classes is not None and name not in classes:
                raise HeadingError(f"{where}: not a class of these weights")
            if not isinstance(r, dict) or not isinstance(r.get("used"), bool):
                raise HeadingError(f"{where}: 'used' must be true or false")
            if r["used"]:
                out[name] = ClassHeading(_pair(r, "same", where), _pair(r, "turned", where))
        return cls(out)

    def costs(
        self,
        dets_a: list[Detection],
        dets_b: list[Detection],
        sig_a: list[np.ndarray | None],
        sig_b: list[np.ndarray | None],
    ) -> np.ndarray:
        """Pairing costs ``(len(a), len(b))``: for two detections of one class that lie
        the same way (two long ones a quarter turn apart pay the consensus's own
        penalty; two square ones always lie the same way), the class's cost of their
        gap; 0 elsewhere."""
        out = np.zeros((len(dets_a), len(dets_b)))
        ways_b = [lie(d.box_full) for d in dets_b]
        for i, a in enumerate(dets_a):
            model, sa = self.classes.get(a.cls), sig_a[i]
            if model is None or sa is None:
                continue
            way = lie(a.box_full)
            for j, b in enumerate(dets_b):
                sb = sig_b[j]
                if b.cls != a.cls or ways_b[j] != way or sb is None:
                    continue
                out[i, j] = model.cost(gap(sa, sb))
        return out
