"""Which way an object points, as a cue for instance matching.

The robot has no wrist: it never turns an object, so a knife whose handle points left in
the initial image points left in the target image too. Of two knives with the same
handle colour, one pointing left and one right, the heading tells which is which where
the colour cannot (docs/architecture.md, "Consensus and matching").

The cue is read from pixels, without a network: each detection's visible box is cut
out, turned so that a long box lies along the crop's width, shrunk to a small grid of
log colours (less their mean, split into chroma and lightness) and compared with the
other image's crop as it is and turned by a half turn (and by quarter turns where the
box is square). The *gap* is how much worse the crop matches as it is than turned
(negative: it points the same way; positive: it looks turned).

Not every class has a heading one can see: a bowl or a box looks the same turned, and
the perspective of the camera changes a round object's crop more than its stem or
handle does. So the cue is used per class, from a fit on rendered pairs whose labels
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
    """The detection's visible box as a small grid ``(rows, cols, 4)``: log colour less
    its mean, as chroma (3 channels) and lightness (1); a long box turned to lie along
    the width. None for a box under two pixels wide."""
    h, w = bgr.shape[:2]
    x0, y0, x1, y1 = det.box_visible
    a0, b0 = int(max(0, math.floor(x0))), int(max(0, math.floor(y0)))
    a1, b1 = int(min(w, math.ceil(x1) + 1)), int(min(h, math.ceil(y1) + 1))
    if a1 <= a0 + 1 or b1 <= b0 + 1:
        return None
    x = np.log(bgr[b0:b1, a0:a1].astype(np.float32) + 1.0)
    way = lie(det.box_full)
    if way == -1:
        x = cv2.rotate(x, cv2.ROTATE_90_CLOCKWISE)
    size = (4 * GRID, GRID) if way else (2 * GRID, 2 * GRID)
    x = cv2.resize(x, size, interpolation=cv2.INTER_AREA)
    x = x - x.reshape(-1, 3).mean(axis=0)
    light = x.mean(axis=2, keepdims=True)
    return np.concatenate([x - light, light], axis=2)


def signatures(bgr: np.ndarray, dets: list[Detection]) -> list[np.ndarray | None]:
    return [signature(bgr, d) for d in dets]


def gap(a: np.ndarray, b: np.ndarray, way: int) -> float:
    """How much worse ``b`` matches ``a`` as it is than turned (a half turn; for a square
    box also the quarter turns): negative when it points the same way."""
    same = float(np.abs(a - b).mean())
    turns = (2,) if way else (1, 2, 3)
    turned = min(float(np.abs(a - np.rot90(b, k)).mean()) for k in turns)
    return same - turned


@dataclass(frozen=True)
class ClassHeading:
    """The gap of one class's same instance in both images, and of two instances that
    point different ways, as normal distributions (mean, sigma)."""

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


@dataclass(frozen=True)
class HeadingModel:
    """The classes whose heading the matching uses, from a weights sidecar."""

    classes: dict[str, ClassHeading]

    @classmethod
    def from_sidecar(cls, side: dict) -> HeadingModel | None:
        """The sidecar's ``headings`` entry (None without one: the cue is then not used);
        raises :class:`HeadingError` naming the field that is wrong."""
        entry = side.get("headings")
        if entry is None:
            return None
        try:
            rows = entry["classes"]
            out = {
                name: ClassHeading(
                    (float(r["same"][0]), float(r["same"][1])),
                    (float(r["turned"][0]), float(r["turned"][1])),
                )
                for name, r in rows.items()
                if r.get("used")
            }
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise HeadingError(
                f"field 'headings' is malformed ({type(exc).__name__}: {exc})"
            ) from None
        for name, c in out.items():
            if not (c.same[1] > 0 and c.turned[1] > 0):
                raise HeadingError(f"field 'headings': class {name!r} has a spread of 0 or less")
        return cls(out)

    def costs(
        self,
        dets_a: list[Detection],
        dets_b: list[Detection],
        sig_a: list[np.ndarray | None],
        sig_b: list[np.ndarray | None],
    ) -> np.ndarray:
        """Pairing costs ``(len(a), len(b))``: for two detections of one class that lie
        the same way (a quarter turn apart is the consensus's own penalty), the class's
        cost of their gap; 0 elsewhere."""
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
                out[i, j] = model.cost(gap(sa, sb, way))
        return out
