"""Training targets for the detector and its loss (CenterNet's focal loss plus L1).

Targets are built in network-input pixels: each object puts a Gaussian peak on its
class's heatmap at its centre point (``top_px``), and at that cell writes into its
group's regression map the sub-cell offset and the distances to both box edges.
"""

from __future__ import annotations

import numpy as np
import torch

from vision.detector import REG_CHANNELS, STRIDE


def gaussian_sigma(box: np.ndarray) -> float:
    """Peak width in output cells from the object's (input pixel) box: small objects
    get a sharp peak, large ones a wider one."""
    side = min(box[2] - box[0], box[3] - box[1]) / STRIDE
    return float(np.clip(side / 8.0, 0.6, 2.0))


def encode(
    objects: list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]],
    n_classes: int,
    n_groups: int,
    out_hw: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``objects``: (class label, group index, point (2), full box (4), visible box (4))
    in input pixels. Returns heat ``(C, H, W)``, regression ``(G, 10, H, W)`` and its
    mask ``(G, H, W)``."""
    oh, ow = out_hw
    heat = np.zeros((n_classes, oh, ow), np.float32)
    reg = np.zeros((n_groups, REG_CHANNELS, oh, ow), np.float32)
    mask = np.zeros((n_groups, oh, ow), np.float32)
    ys, xs = np.mgrid[0:oh, 0:ow]
    for label, group, point, full, vis in objects:
        p = np.asarray(point, float) / STRIDE
        cx, cy = int(np.clip(np.floor(p[0]), 0, ow - 1)), int(np.clip(np.floor(p[1]), 0, oh - 1))
        s = gaussian_sigma(full)
        g = np.exp(-((xs - cx) ** 2 + (ys - cy) ** 2) / (2 * s * s)).astype(np.float32)
        np.maximum(heat[label], g, out=heat[label])
        heat[label, cy, cx] = 1.0
        pt = np.array([p[0], p[1]]) * STRIDE
        vals = [p[0] - cx, p[1] - cy]
        for box in (full, vis):
            vals += [
                (pt[0] - box[0]) / STRIDE,
                (pt[1] - box[1]) / STRIDE,
                (box[2] - pt[0]) / STRIDE,
                (box[3] - pt[1]) / STRIDE,
            ]
        reg[group, :, cy, cx] = vals
        mask[group, cy, cx] = 1.0
    return heat, reg, mask


def focal_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """CenterNet's penalty-reduced pixel-wise focal loss, normalised by the peaks."""
    pred = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    pos = target.eq(1).float()
    neg = 1.0 - pos
    pos_loss = torch.log(pred) * (1 - pred) ** 2 * pos
    neg_loss = torch.log(1 - pred) * pred**2 * (1 - target) ** 4 * neg
    n = pos.sum().clamp(min=1.0)
    return -(pos_loss.sum() + neg_loss.sum()) / n


def detector_loss(
    heat_logits: torch.Tensor,
    reg_pred: torch.Tensor,
    heat: torch.Tensor,
    reg: torch.Tensor,
    mask: torch.Tensor,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Total loss and its parts: focal on the heatmaps, L1 on offsets and box sides at
    the object centres only."""
    lh = focal_loss(heat_logits, heat)
    m = mask.unsqueeze(2)
    n = mask.sum().clamp(min=1.0)
    diff = (reg_pred - reg).abs() * m
    l_off = diff[:, :, 0:2].sum() / n
    l_box = diff[:, :, 2:].sum() / n
    total = lh + l_off + 0.1 * l_box
    return total, {"heat": lh.item(), "offset": l_off.item(), "box": l_box.item()}
