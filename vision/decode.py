"""Detector output to detections: peaks per stacking group, boxes from that group's map.

Duplicates are suppressed here, per image: within a group, peaks of confusable
classes at one place are one object (the group's heat is the maximum over its
classes, so one peak), and near-identical boxes from two groups are one object too
(stacked objects differ in size, so their boxes never nearly coincide).
"""

from __future__ import annotations

from dataclasses import dataclass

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

    def probabilities(self) -> dict[str, float]:
        """Class scores normalised to sum to one."""
        total = sum(self.class_scores.values()) or 1.0
        return {c: v / total for c, v in self.class_scores.items()}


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
            r = reg_np[g, :, y, x]
            p = np.array([(x + r[0]) * STRIDE, (y + r[1]) * STRIDE])
            full = np.array(
                [
                    p[0] - r[2] * STRIDE,
                    p[1] - r[3] * STRIDE,
                    p[0] + r[4] * STRIDE,
                    p[1] + r[5] * STRIDE,
                ]
            )
            vis = np.array(
                [
                    p[0] - r[6] * STRIDE,
                    p[1] - r[7] * STRIDE,
                    p[0] + r[8] * STRIDE,
                    p[1] + r[9] * STRIDE,
                ]
            )
            full, vis = resize.box_to_image(full), resize.box_to_image(vis)
            pt = resize.to_image(p)
            cs = {classes[c]: float(heat_np[c, y, x]) for c in members}
            best = max(cs, key=cs.__getitem__)
            det = Detection(
                best,
                cs[best],
                cs,
                (float(pt[0]), float(pt[1])),
                tuple(float(v) for v in _ordered(full)),  # type: ignore[arg-type]
                tuple(float(v) for v in _ordered(vis)),  # type: ignore[arg-type]
            )
            # within a group, two peaks with heavily overlapping boxes are one object
            if any(box_iou(det.box_full, o.box_full) > 0.5 for o in group_dets):
                continue
            group_dets.append(det)
        out += group_dets
    return suppress_cross_group(out, cross_group_iou)


def _ordered(b: np.ndarray) -> np.ndarray:
    return np.array([min(b[0], b[2]), min(b[1], b[3]), max(b[0], b[2]), max(b[1], b[3])])


def suppress_cross_group(dets: list[Detection], iou: float) -> list[Detection]:
    """Near-identical full boxes from different groups are one object: the stronger
    detection stays and takes the other's class scores into its own."""
    dets = sorted(dets, key=lambda d: -d.score)
    kept: list[Detection] = []
    for d in dets:
        twin = next((k for k, o in enumerate(kept) if box_iou(o.box_full, d.box_full) > iou), None)
        if twin is None:
            kept.append(d)
            continue
        o = kept[twin]
        merged = dict(d.class_scores)
        merged.update(o.class_scores)
        kept[twin] = Detection(o.cls, o.score, merged, o.point, o.box_full, o.box_visible)
    return kept
