"""Image preparation shared by training and perception: downscale, pad, normalise.

The detector sees the image downscaled so that its long side is ``input_size`` pixels
(the speed target of 0.25 s per image pair on two CPU cores decides that size), padded
on the right and bottom to a multiple of the network's coarsest stride. Points map
between the two with the pixel-centre convention of ``planning.camera``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

PAD_MULTIPLE = 16


@dataclass(frozen=True)
class Resize:
    """The map from an original image to the network input: ``scale`` per axis, the
    resized size and the padded size (width, height)."""

    scale: tuple[float, float]
    size: tuple[int, int]
    padded: tuple[int, int]

    def to_input(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float)
        return (uv + 0.5) * np.asarray(self.scale) - 0.5

    def to_image(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float)
        return (uv + 0.5) / np.asarray(self.scale) - 0.5

    def box_to_image(self, box: np.ndarray) -> np.ndarray:
        """Boxes ``(..., 4)`` in input pixels to image pixels."""
        box = np.asarray(box, dtype=float)
        sx, sy = self.scale
        s = np.array([sx, sy, sx, sy])
        return (box + 0.5) / s - 0.5


def plan_resize(width: int, height: int, input_size: int) -> Resize:
    """How an image of ``width x height`` is brought to the network's input."""
    s = input_size / max(width, height)
    w, h = max(1, int(round(width * s))), max(1, int(round(height * s)))
    pw = -(-w // PAD_MULTIPLE) * PAD_MULTIPLE
    ph = -(-h // PAD_MULTIPLE) * PAD_MULTIPLE
    return Resize((w / width, h / height), (w, h), (pw, ph))


def prepare(bgr: np.ndarray, input_size: int) -> tuple[np.ndarray, Resize]:
    """BGR uint8 image to a float32 ``(3, H, W)`` array in [0, 1] (RGB order) and its map."""
    h, w = bgr.shape[:2]
    rs = plan_resize(w, h, input_size)
    small = bgr if rs.size == (w, h) else cv2.resize(bgr, rs.size, interpolation=cv2.INTER_AREA)
    out = np.zeros((3, rs.padded[1], rs.padded[0]), dtype=np.float32)
    out[:, : rs.size[1], : rs.size[0]] = small[:, :, ::-1].transpose(2, 0, 1) / 255.0
    return out, rs


def read_image(path) -> np.ndarray:
    """A BGR uint8 image; ``ValueError`` naming the file when it cannot be read."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"{path}: not a readable image")
    return img
