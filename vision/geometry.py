"""Pixels to table metres at each object's own height.

An object's top centre is at ``top_z`` above the table: its class's height over the
height it stands at (0 on the table, else its base's bottom plus the base's ``rest``,
the height at which a child rests, from the catalogue). The detector points at that
top centre, so ``PinholeCamera.pixel_to_table`` at ``top_z`` gives the object's own
footprint centre; a tall pot's rim is not at table height.
"""

from __future__ import annotations

import numpy as np

from planning.camera import PinholeCamera
from planning.catalogue import Catalogue


def heights(
    classes: list[str], on: list[int | None], catalogue: Catalogue
) -> tuple[list[float], list[float]]:
    """(bottom_z, top_z) of every object, following each stack down to the table."""
    n = len(classes)
    bottom: list[float | None] = [None] * n

    def bottom_of(i: int, depth: int = 0) -> float:
        if bottom[i] is not None:
            return bottom[i]  # type: ignore[return-value]
        base = on[i]
        if base is None or depth > n:
            z = 0.0
        else:
            z = bottom_of(base, depth + 1) + catalogue.get(classes[base]).rest
        bottom[i] = z
        return z

    bots = [bottom_of(i) for i in range(n)]
    tops = [b + catalogue.get(c).height for b, c in zip(bots, classes)]
    return bots, tops


def table_positions(camera: PinholeCamera, points: np.ndarray, top_z: list[float]) -> np.ndarray:
    """``(N, 2)`` table positions of the pixels ``points`` at heights ``top_z``."""
    if len(points) == 0:
        return np.zeros((0, 2))
    return camera.pixel_to_table(np.asarray(points, float), np.asarray(top_z, float))


def root_of(on: list[int | None], i: int) -> int:
    """The bottom of the stack object ``i`` is in (itself when on the table)."""
    seen = 0
    while on[i] is not None and seen <= len(on):
        i = on[i]  # type: ignore[assignment]
        seen += 1
    return i


def footprint_on_table(
    camera: PinholeCamera,
    box: tuple[float, float, float, float],
    z: float,
    footprint: tuple[float, float],
) -> tuple[float, float]:
    """The catalogue footprint turned to match the box: the box's extent on the table
    (at height ``z``) says whether the long side runs along ``x`` or ``y``."""
    a, b = footprint
    if abs(a - b) < 1e-9:
        return footprint
    corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[0], box[3]], [box[2], box[3]]])
    xy = camera.pixel_to_table(corners, z)
    ex, ey = np.ptp(xy[:, 0]), np.ptp(xy[:, 1])
    long_x = ex >= ey
    return (max(a, b), min(a, b)) if long_x else (min(a, b), max(a, b))
