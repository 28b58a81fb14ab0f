"""The detector network: a small centre-based CNN (CenterNet-like) with stride 4 output.

Heads (``docs/architecture.md``, "Perception"):

- one centre heatmap per class (12): where an object's top centre (``top_px``) is;
- one regression map per stacking group (4), each with 10 channels: the sub-cell
  offset of the centre (2), the full box (4: left, top, right, bottom distances from
  the centre) and the visible box (4), in output cells.

Stacked objects share (nearly) a centre but never a group, so the per-group maps never
have to say two things at one cell.
"""

from __future__ import annotations

import torch
from torch import nn

STRIDE = 4
REG_CHANNELS = 10  # dx, dy, full l t r b, visible l t r b
HEAT_PRIOR = -2.19  # sigmoid = 0.1: the focal loss's usual start


def _cbr(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


def _pw(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(True))


class CentreDetector(nn.Module):
    """Encoder to stride 16 (with dilated context), decoder back to stride 4."""

    def __init__(self, n_classes: int = 12, n_groups: int = 4, width: int = 32) -> None:
        super().__init__()
        w = width
        self.n_classes, self.n_groups = n_classes, n_groups
        self.s2 = nn.Sequential(_cbr(3, w // 2, 2), _cbr(w // 2, w, 2), _cbr(w, w))  # /4
        self.s3 = nn.Sequential(_cbr(w, 2 * w, 2), _cbr(2 * w, 2 * w))  # /8
        self.s4 = nn.Sequential(
            _cbr(2 * w, 3 * w, 2),
            _cbr(3 * w, 3 * w),
            _cbr(3 * w, 3 * w, dilation=2),
            _cbr(3 * w, 3 * w, dilation=4),
        )  # /16
        self.lat3 = _pw(5 * w, 2 * w)
        self.up3 = _cbr(2 * w, 2 * w)
        self.lat2 = _pw(3 * w, w)
        self.up2 = _cbr(w, w)
        self.head = _cbr(w, w)
        self.heat = nn.Conv2d(w, n_classes, 1)
        self.reg = nn.Conv2d(w, n_groups * REG_CHANNELS, 1)
        nn.init.constant_(self.heat.bias, HEAT_PRIOR)
        nn.init.normal_(self.reg.weight, std=0.01)
        nn.init.zeros_(self.reg.bias)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``x``: ``(B, 3, H, W)`` in [0, 1]; returns heat logits ``(B, C, H/4, W/4)`` and
        regression ``(B, G, 10, H/4, W/4)``."""
        x = (x - 0.45) / 0.25
        f2 = self.s2(x)
        f3 = self.s3(f2)
        f4 = self.s4(f3)
        u3 = nn.functional.interpolate(f4, size=f3.shape[-2:], mode="nearest")
        u3 = self.up3(self.lat3(torch.cat([u3, f3], 1)))
        u2 = nn.functional.interpolate(u3, size=f2.shape[-2:], mode="nearest")
        u2 = self.up2(self.lat2(torch.cat([u2, f2], 1)))
        h = self.head(u2)
        b, _, hh, ww = h.shape
        return self.heat(h), self.reg(h).view(b, self.n_groups, REG_CHANNELS, hh, ww)
