"""Which way an object points, as a cue for instance matching.

The robot has no wrist: it never turns an object, so a knife whose handle points left in
the initial image points left in the target image too. Of two knives with the same
handle colour, one pointing left and one right, the heading tells which is which where
the colour cannot (docs/architecture.md, "Consensus and matching").

The cue is read from pixels, without a network, for long boxes only (a utensil, a
banana): each such detection's visible box is cut out, turned to lie along the crop's
width, shrunk to a small grid of log colours (less their mean, split into chroma and
lightness) and compared with the other image's crop as it is and turned by a half turn.
The *gap* is how much worse the crop matches as it is than turned (negative: it points
the same way; positive: it looks turned). A square box is not read: the perspective of
the camera and the shading change a round object's crop between two places on the
table more than its stem or handle does (docs/benchmarks/vision/matching.md).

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
from dataclasses import dataclass

import cv2
import numpy as np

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


def signature(bgr: np.ndarray, det: Detection) -> np.ndarray | None:
    """A long detection's visible box as a small grid ``(rows, cols, 4)``: log colour
    less its mean, as chroma (3 channels) and lightness (1), turned to lie along the
    width. None for a square full box (not read), a box under two pixels wide or high,
    or one that is not finite."""
    way = lie(det.box_full)
    if way == 0 or not all(math.isfinite(v) for v in det.box_visible):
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


def signatures(bgr: np.ndarray, dets: list[Detection]) -> list[np.ndarray | None]:
    return [signature(bgr, d) for d in dets]


def gap(a: np.ndarray, b: np.ndarray) -> float:
    """How much worse signature ``b`` matches ``a`` as it is than turned a half turn:
    negative when it points the same way."""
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
        """Pairing costs ``(len(a), len(b))``: for two long detections of one class that
        lie the same way (a quarter turn apart is the consensus's own penalty), the
        class's cost of their gap; 0 elsewhere."""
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
