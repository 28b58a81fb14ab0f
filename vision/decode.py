"""Detector output to detections: peaks per stacking group, boxes from that group's map.

Duplicates are suppressed here, per image: within a group, peaks of confusable
classes at one place are one object (the group's heat is the maximum over its
classes, so one peak), and near-identical boxes from two groups are one object too
(stacked objects differ in size, so their boxes never nearly coincide).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from vision.detector import STRIDE
from vision.preprocess import Resize

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class Detection:
    """One object found in one image, in that image's pixels. ``class_scores`` are the
    heatmap values of the classes at its peak (not normalised); ``score`` is the best."""

    cls: str
    score: float
    class_scores: dict[str, float]
    point: tuple[float, float]
    box_full: Box
    box_visible: Box
    # the heat of the classes of the other groups at the same cell, and what every
    # group's map says there (point, full box, visible box): used only when the two
    # images disagree about the group (a box seen as a bowl in one of them)
    other_scores: dict[str, float] = field(default_factory=dict)
    by_group: tuple = ()

    def probabilities(self, sharpness: float = 1.0) -> dict[str, float]:
        """Class scores raised to ``sharpness`` and normalised to sum to one."""
        q = {c: v**sharpness for c, v in self.class_scores.items()}
        total = sum(q.values()) or 1.0
        return {c: v / total for c, v in q.items()}


def box_iou(a: Box | np.ndarray, b: Box | np.ndarray) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    ua = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / ua if ua > 0 else 0.0


def decode(
    heat_logits: torch.Tensor,
    reg: torch.Tensor,
    resize: Resize,
    classes: list[str],
    class_groups: list[int],
    threshold: float = 0.1,
    max_per_group: int = 40,
    cross_group_iou: float = 0.7,
) -> list[Detection]:
    """One image's outputs (``(C, h, w)`` logits, ``(G, 10, h, w)``) to detections."""
    heat = torch.sigmoid(heat_logits)
    n_groups = reg.shape[0]
    groups = torch.tensor(class_groups)
    valid_h = -(-resize.size[1] // STRIDE)
    valid_w = -(-resize.size[0] // STRIDE)
    heat = heat[:, :valid_h, :valid_w]
    heat_np = heat.numpy()
    reg_np = reg[:, :, :valid_h, :valid_w].numpy()
    out: list[Detection] = []
    for g in range(n_groups):
        members = [c for c in range(len(classes)) if class_groups[c] == g]
        if not members:
            continue
        gh = heat[groups == g].amax(0)
        peak = torch.nn.functional.max_pool2d(gh[None, None], 3, 1, 1)[0, 0]
        keep = (gh == peak) & (gh >= threshold)
        ys, xs = torch.nonzero(keep, as_tuple=True)
        scores = gh[ys, xs]
        order = torch.argsort(scores, descending=True)[:max_per_group]
        group_dets: list[Detection] = []
        for k in order.tolist():
            y, x = int(ys[k]), int(xs[k])
            readings = tuple(_reading(reg_np[gg, :, y, x], x, y, resize) for gg in range(n_groups))
            pt, full, vis = readings[g]
            cs = {classes[c]: float(heat_np[c, y, x]) for c in members}
            others = {
                classes[c]: float(heat_np[c, y, x])
                for c in range(len(classes))
                if class_groups[c] != g
            }
            best = max(cs, key=cs.__getitem__)
            det = Detection(best, cs[best], cs, pt, full, vis, others, readings)
            # within a group, two peaks are one object when their boxes overlap heavily,
            # one's centre lies in the core of the other's box, or one box lies mostly in
            # the other (a knife's handle read apart from its blade): objects of one
            # group never stack, so they are never that close
            if any(
                box_iou(det.box_full, o.box_full) > 0.5
                or _in_core(det.point, o.box_visible)
                or _in_core(o.point, det.box_visible)
                or _contained(det.box_full, o.box_full) > CONTAINED
                for o in group_dets
            ):
                continue
            group_dets.append(det)
        out += group_dets
    return suppress_cross_group(out, cross_group_iou)


def _reading(r: np.ndarray, x: int, y: int, resize: Resize) -> tuple:
    """One group map's reading at cell ``(x, y)``: (point, full box, visible box) in
    image pixels."""
    p = np.array([(x + r[0]) * STRIDE, (y + r[1]) * STRIDE])
    full = np.array(
        [p[0] - r[2] * STRIDE, p[1] - r[3] * STRIDE, p[0] + r[4] * STRIDE, p[1] + r[5] * STRIDE]
    )
    vis = np.array(
        [p[0] - r[6] * STRIDE, p[1] - r[7] * STRIDE, p[0] + r[8] * STRIDE, p[1] + r[9] * STRIDE]
    )
    full, vis = resize.box_to_image(full), resize.box_to_image(vis)
    pt = resize.to_image(p)
    return (
        (float(pt[0]), float(pt[1])),
        tuple(float(v) for v in _ordered(full)),
        tuple(float(v) for v in _ordered(vis)),
    )


def regroup(d: Detection, cls: str, group: int) -> Detection:
    """The detection read from another group's map (after the two images voted for a
    class of that group); unchanged when it has no reading for it."""
    if group >= len(d.by_group):
        return d
    pt, full, vis = d.by_group[group]
    return Detection(cls, d.score, d.class_scores, pt, full, vis, d.other_scores, d.by_group)


CONTAINED = 0.6  # share of the smaller box inside the larger one that makes them one object


def _contained(a: Box | np.ndarray, b: Box | np.ndarray) -> float:
    """The share of the smaller of two boxes that lies inside the other."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    small = min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))
    return ix * iy / small if small > 0 else 0.0


def _in_core(p: tuple[float, float], box: Box, share: float = 0.5) -> bool:
    """True when ``p`` lies in ``box`` shrunk about its centre to ``share`` of its size."""
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    hw, hh = (box[2] - box[0]) * share / 2, (box[3] - box[1]) * share / 2
    return abs(p[0] - cx) <= hw and abs(p[1] - cy) <= hh


def _ordered(b: np.ndarray) -> np.ndarray:
    return np.array([min(b[0], b[2]), min(b[1], b[3]), max(b[0], b[2]), max(b[1], b[3])])


def suppress_cross_group(dets: list[Detection], iou: float) -> list[Detection]:
    """Near-identical full boxes from different groups are one object: the stronger
    detection stays and keeps the other's class scores as the other groups' evidence
    (used when the two images disagree about the group)."""
    dets = sorted(dets, key=lambda d: -d.score)
    kept: list[Detection] = []
    for d in dets:
        twin = next((k for k, o in enumerate(kept) if box_iou(o.box_full, d.box_full) > iou), None)
        if twin is None:
            kept.append(d)
            continue
        o = kept[twin]
        others = dict(o.other_scores)
        for k, v in d.class_scores.items():
            others[k] = max(others.get(k, 0.0), v)
        kept[twin] = Detection(
            o.cls,
            o.score,
            o.class_scores,
            o.point,
            o.box_full,
            o.box_visible,
            others,
            o.by_group,
        )
    return kept
