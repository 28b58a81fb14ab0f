"""Pixels to table metres at each object's own height.

An object's top centre is at ``top_z`` above the table: its class's height over the
height it stands at: 0 on the table; inside a container it fits in (its footprint
within the container's, less the walls and some play) the base's bottom plus the
base's ``rest``; otherwise (a spoon across a mug) it lies across the rim, at the
base's full height. The same rule as the stand-in's (``docs/architecture.md``). The detector points at that
top centre, so ``PinholeCamera.pixel_to_table`` at ``top_z`` gives the object's own
footprint centre; a tall pot's rim is not at table height.
"""

from __future__ import annotations

import numpy as np

from planning.camera import PinholeCamera
from planning.catalogue import Catalogue

WALL = 0.006  # m, a container's wall
FIT_MARGIN = 0.004  # m of play a child needs to drop inside


def support_height(catalogue: Catalogue, child: str, base: str) -> float:
    """Height above the base's bottom at which a child of class ``child`` rests (bases
    are square, so the turn of either does not matter)."""
    b = catalogue.get(base)
    if b.rest >= b.height - 1e-9:
        return b.height  # not a container: on its top
    room = min(b.footprint) - 2 * WALL - FIT_MARGIN
    return b.rest if max(catalogue.get(child).footprint) <= room else b.height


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
            z = bottom_of(base, depth + 1) + support_height(catalogue, classes[i], classes[base])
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


def box_of(
    camera: PinholeCamera,
    xy: np.ndarray,
    footprint: tuple[float, float],
    bottom_z: float,
    top_z: float,
) -> np.ndarray:
    """The pixel box of an upright box-shaped object of ``footprint`` (along x, y)
    standing at ``xy`` between ``bottom_z`` and ``top_z``."""
    hx, hy = footprint[0] / 2, footprint[1] / 2
    corners = np.array(
        [
            [xy[0] + sx * hx, xy[1] + sy * hy, z]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for z in (bottom_z, top_z)
        ]
    )
    px = camera.project(corners)
    return np.array([px[:, 0].min(), px[:, 1].min(), px[:, 0].max(), px[:, 1].max()])


def position_from_box(
    camera: PinholeCamera,
    box: tuple[float, float, float, float],
    footprint: tuple[float, float],
    bottom_z: float,
    top_z: float,
    start: np.ndarray,
    iterations: int = 4,
) -> np.ndarray:
    """The table position whose projected 3-D box best fits the detected full box (least
    squares over its four sides, Gauss-Newton from ``start``): a second reading of an
    object's position, from its outline rather than its centre."""
    xy = np.asarray(start, float).copy()
    target = np.asarray(box, float)
    eps = 1e-3
    for _ in range(iterations):
        r = box_of(camera, xy, footprint, bottom_z, top_z) - target
        J = np.stack(
            [
                (box_of(camera, xy + d, footprint, bottom_z, top_z) - target - r) / eps
                for d in (np.array([eps, 0.0]), np.array([0.0, eps]))
            ],
            axis=1,
        )
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        xy = xy + step
        if np.abs(step).max() < 1e-5:
            break
    return xy
