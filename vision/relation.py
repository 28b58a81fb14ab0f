"""The stacking-relation network on pair crops: "a on b", "b on a" or "none".

A crop is the square around both objects' full boxes (with a margin), resized to
``CROP`` pixels, with two extra channels that mark object ``a`` and object ``b``
(their full boxes at 0.5, a dot at their centre points at 1.0). It runs only on
candidate pairs: boxes that overlap and classes that may stack one way or the other.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from torch import nn

CROP = 64
A_ON_B, B_ON_A, NONE = 0, 1, 2
MARGIN = 0.15

Box = tuple[float, float, float, float]


def _cbr(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(True)
    )


class RelationNet(nn.Module):
    """Five input channels (RGB and the two masks) to three logits."""

    def __init__(self, width: int = 32) -> None:
        super().__init__()
        w = width
        self.body = nn.Sequential(
            _cbr(5, w, 2),
            _cbr(w, w),
            _cbr(w, 2 * w, 2),
            _cbr(2 * w, 2 * w),
            _cbr(2 * w, 3 * w, 2),
            _cbr(3 * w, 4 * w, 2),
        )
        self.fc = nn.Sequential(nn.Linear(4 * w, 64), nn.ReLU(True), nn.Linear(64, 3))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        f = self.body(x).mean(dim=(2, 3))
        return self.fc(f)


def boxes_overlap(a: Box, b: Box, pad: float = 2.0) -> bool:
    """True when two boxes overlap or touch (within ``pad`` pixels)."""
    return not (a[2] + pad < b[0] or b[2] + pad < a[0] or a[3] + pad < b[1] or b[3] + pad < a[1])


def crop_pair(
    bgr: np.ndarray,
    box_a: Box,
    box_b: Box,
    point_a: tuple[float, float],
    point_b: tuple[float, float],
) -> np.ndarray:
    """The network input for one ordered pair: ``(5, CROP, CROP)`` float32."""
    x0 = min(box_a[0], box_b[0])
    y0 = min(box_a[1], box_b[1])
    x1 = max(box_a[2], box_b[2])
    y1 = max(box_a[3], box_b[3])
    side = max(x1 - x0, y1 - y0) * (1 + 2 * MARGIN) + 4
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    s = CROP / side
    # affine map: image -> crop
    m = np.array([[s, 0, CROP / 2 - 0.5 - s * cx], [0, s, CROP / 2 - 0.5 - s * cy]], np.float32)
    patch = cv2.warpAffine(
        bgr, m, (CROP, CROP), flags=cv2.INTER_AREA, borderMode=cv2.BORDER_REPLICATE
    )
    out = np.zeros((5, CROP, CROP), np.float32)
    out[:3] = patch[:, :, ::-1].transpose(2, 0, 1) / 255.0
    for ch, box, pt in ((3, box_a, point_a), (4, box_b, point_b)):
        bx = np.array([box[0], box[1], box[2], box[3]]) * s
        bx[[0, 2]] += m[0, 2]
        bx[[1, 3]] += m[1, 2]
        c0, r0 = int(np.clip(np.floor(bx[0]), 0, CROP)), int(np.clip(np.floor(bx[1]), 0, CROP))
        c1, r1 = (
            int(np.clip(np.ceil(bx[2]) + 1, 0, CROP)),
            int(np.clip(np.ceil(bx[3]) + 1, 0, CROP)),
        )
        out[ch, r0:r1, c0:c1] = 0.5
        px = int(np.clip(round(pt[0] * s + m[0, 2]), 0, CROP - 1))
        py = int(np.clip(round(pt[1] * s + m[1, 2]), 0, CROP - 1))
        out[ch, max(0, py - 1) : py + 2, max(0, px - 1) : px + 2] = 1.0
    return out


def relation_probabilities(net: RelationNet, crops: np.ndarray) -> np.ndarray:
    """Softmax probabilities ``(N, 3)`` for ``N`` crops, averaged with the swapped
    pair (``a``/``b`` exchanged) so that the answer does not depend on the order."""
    if len(crops) == 0:
        return np.zeros((0, 3), np.float32)
    x = torch.from_numpy(np.ascontiguousarray(crops))
    swapped = x[:, [0, 1, 2, 4, 3]]
    with torch.no_grad():
        p = torch.softmax(net(torch.cat([x, swapped])), 1).numpy()
    n = len(crops)
    direct, other = p[:n], p[n:]
    return (direct + other[:, [B_ON_A, A_ON_B, NONE]]) / 2
