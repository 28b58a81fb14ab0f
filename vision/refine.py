"""Sub-pixel positions of large containers from their outline in the image.

The detector reads boxes to a pixel or two (its box sides are trained with a small
weight), and a 25 cm basket's centre one or two pixels off is 0.5 cm off: enough to put
its goal in the neighbouring 1 cm cell. A box, basket, pot or bowl, though, has a known
shape (``drivers.sim_shapes``: a square prism, or a cylinder, at the catalogue's
footprint and height) and a crisp outline against the table. So, from the fused reading,
the outline the object would have at each nearby table position (and, for the square
ones, each turn of a few degrees) is projected with the image's camera, and the position
whose outline lies best on the image's edges wins: the score is the image gradient
across the outline (summed over the colour channels, so a brown basket on a brown table
still shows), averaged along it. A coarse grid of positions and turns first, then a fine
one around the best, each searched twice: the fit is the harmonic and the geometric mean
over the outline's sides, and the result (the harmonic one) is used only when both agree,
fit better than at the starting point and stay within :data:`REACH` of it
(``docs/architecture.md``, "Perception").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from planning.camera import PinholeCamera
from planning.catalogue import ObjectClass

REACH = 0.012  # m: the search's half width around the fused reading
SAMPLE_PX = 2.5  # spacing of the outline's samples, pixels
ROUND_POINTS = 48  # points per circle of a round outline
AGREE = 0.003  # m: the two means' best fits must lie this close to be trusted


def outline_shape(cls: ObjectClass) -> str | None:
    """``"square"``, ``"round"`` or None (not refined): the stand-in's bodies."""
    if cls.shape == "box" or (cls.shape == "tray" and cls.name != "pot"):
        return "square"
    if cls.name == "pot" or cls.shape == "bowl":
        return "round"
    return None


@dataclass(frozen=True)
class EdgeImage:
    """One BGR image whose gradients are read region by region (only around the
    objects refined: the whole image would cost more than the rest of perception)."""

    bgr: np.ndarray

    @classmethod
    def of(cls, bgr: np.ndarray) -> EdgeImage:
        return cls(bgr if bgr.ndim == 3 else bgr[..., None])

    def directional(
        self, box: tuple[int, int, int, int], directions: Iterable[int]
    ) -> DirectionalMaps:
        """The gradient across each of the ``directions`` (indices of
        :data:`DIRECTIONS` orientations; the others stay 0) inside ``box`` (u0, v0, u1,
        v1 pixels, clipped to the image): ``sum_c |grad_c . n|`` of the slightly
        smoothed image (Sobel, per channel)."""
        h, w = self.bgr.shape[:2]
        u0, v0 = max(0, box[0]), max(0, box[1])
        u1, v1 = min(w, box[2]), min(h, box[3])
        pad = 4
        a0, b0 = max(0, u0 - pad), max(0, v0 - pad)
        crop = self.bgr[b0 : min(h, v1 + pad), a0 : min(w, u1 + pad)].astype(np.float32)
        crop = cv2.GaussianBlur(crop, (0, 0), 0.8)
        gx = cv2.Sobel(crop, cv2.CV_32F, 1, 0, ksize=3) / 8.0
        gy = cv2.Sobel(crop, cv2.CV_32F, 0, 1, ksize=3) / 8.0
        if gx.ndim == 2:
            gx, gy = gx[..., None], gy[..., None]
        sl = (slice(v0 - b0, v1 - b0), slice(u0 - a0, u1 - a0))
        gx, gy = np.ascontiguousarray(gx[sl]), np.ascontiguousarray(gy[sl])
        maps = np.zeros((DIRECTIONS, v1 - v0, u1 - u0), np.float32)
        ones = np.ones((1, gx.shape[2]), np.float32)
        for d in sorted(set(directions)):
            ang = math.pi * d / DIRECTIONS
            across = cv2.addWeighted(gx, math.cos(ang), gy, math.sin(ang), 0.0)
            np.abs(across, out=across)
            maps[d] = cv2.transform(across, ones).reshape(maps.shape[1:])  # sum of channels
        return DirectionalMaps(maps, u0, v0)


DIRECTIONS = 8  # orientations (over half a turn) the gradient is read across


@dataclass(frozen=True)
class DirectionalMaps:
    """:meth:`EdgeImage.directional` of one region; ``(u0, v0)`` its top-left pixel."""

    maps: np.ndarray
    u0: int
    v0: int

    def read(self, pts: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The maps at ``pts`` (..., 2), each in its ``direction`` index, bilinear;
        0 outside the region."""
        _, h, w = self.maps.shape
        u = pts[..., 0].astype(np.float32) - self.u0
        v = pts[..., 1].astype(np.float32) - self.v0
        inside = (u >= 0) & (v >= 0) & (u <= w - 2) & (v <= h - 2)
        np.clip(u, 0, w - 2, out=u)
        np.clip(v, 0, h - 2, out=v)
        iu, iv = u.astype(np.intp), v.astype(np.intp)
        fu, fv = u - iu, v - iv
        flat = self.maps.ravel()
        idx = (direction * h + iv) * w + iu
        top = flat[idx] * (1 - fu) + flat[idx + 1] * fu
        bottom = flat[idx + w] * (1 - fu) + flat[idx + w + 1] * fu
        return (top * (1 - fv) + bottom * fv) * inside


def direction_index(normals: np.ndarray) -> np.ndarray:
    """The nearest of :data:`DIRECTIONS` orientations of each normal (sign ignored)."""
    a = np.arctan2(normals[..., 1], normals[..., 0]) % math.pi
    return np.round(a / math.pi * DIRECTIONS).astype(np.intp) % DIRECTIONS


def outline(
    camera: PinholeCamera,
    shape: str,
    xy: np.ndarray,
    turn: float,
    footprint: tuple[float, float],
    bottom_z: float,
    top_z: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Samples ``(N, 2)`` along the projected silhouette of the object at ``xy`` turned
    by ``turn`` (rad) and their outward normals ``(N, 2)``."""
    if shape == "square":
        hx, hy = footprint[0] / 2, footprint[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    else:
        r = min(footprint) / 2
        a = np.linspace(0, 2 * math.pi, ROUND_POINTS, endpoint=False)
        local = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    c, s = math.cos(turn), math.sin(turn)
    rot = local @ np.array([[c, s], [-s, c]])
    pts3 = np.concatenate(
        [np.column_stack([rot + xy, np.full(len(rot), z)]) for z in (bottom_z, top_z)]
    )
    px = camera.project(pts3).astype(np.float32)
    hull = cv2.convexHull(px.reshape(-1, 1, 2)).reshape(-1, 2).astype(float)
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    sign = 1.0 if area > 0 else -1.0
    samples, normals = [], []
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        d = b - a
        length = float(np.hypot(*d))
        if length < 1e-6:
            continue
        n = max(1, int(round(length / SAMPLE_PX)))
        t = (np.arange(n) + 0.5) / n
        samples.append(a + t[:, None] * d)
        # outward normal of an edge of a polygon whose signed area has sign ``sign``
        normals.append(np.repeat([[sign * d[1] / length, -sign * d[0] / length]], n, axis=0))
    return np.concatenate(samples), np.concatenate(normals)


def _jacobian(camera: PinholeCamera, xy: np.ndarray, z: float) -> np.ndarray:
    """Pixels per table metre at ``xy`` and height ``z`` (2 x 2)."""
    eps = 1e-3
    p0 = camera.project(np.array([[xy[0], xy[1], z]]))[0]
    cols = [
        (camera.project(np.array([[xy[0] + dx, xy[1] + dy, z]]))[0] - p0) / eps
        for dx, dy in ((eps, 0.0), (0.0, eps))
    ]
    return np.stack(cols, axis=1)


SECTORS = 8


def _sectors(normals: np.ndarray) -> np.ndarray:
    """Which of :data:`SECTORS` directions each outline sample faces (the nearest)."""
    a = np.arctan2(normals[:, 1], normals[:, 0])
    return np.round(a / (2 * math.pi) * SECTORS).astype(int) % SECTORS


def _grid(half: float, step: float) -> np.ndarray:
    k = int(round(half / step))
    g = np.arange(-k, k + 1) * step
    return np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)


@dataclass(frozen=True)
class Refined:
    """The outline's position (m) and turn (rad), its fit, the fit at the start, and
    whether it is to be used (:func:`refine_position`)."""

    xy: tuple[float, float]
    turn: float
    score: float
    start_score: float
    accepted: bool


# (half width m, step m, turns tried around the best so far in degrees, sample stride)
STAGES = (
    (REACH, 0.002, (-4.0, -2.0, 0.0, 2.0, 4.0), 2),
    (0.002, 0.0005, (-1.0, -0.5, 0.0, 0.5, 1.0), 1),
    (0.0005, 0.000125, (-0.25, 0.0, 0.25), 1),
)


def refine_position(
    edges: EdgeImage,
    camera: PinholeCamera,
    shape: str,
    xy: np.ndarray,
    footprint: tuple[float, float],
    bottom_z: float,
    top_z: float,
) -> Refined:
    """The table position near ``xy`` whose outline fits the image's edges best. The fit
    of a position is a mean over the outline's sides (square) or eighths (round) of the
    mean gradient across each, so that every side must lie on an edge: a strong edge
    inside the object (a bowl's bright inner ring) or a table tile's edge should not
    pull the outline off the others. Two such means are searched, the geometric and the
    harmonic (which punishes one side off its edge harder); where the object's own
    outline is faint (a grey bowl on grey tiles, a brown box on a brown table), each
    of them can be led astray by other edges, but seldom to the same place: on seed
    9001's test pairs the geometric mean put two bowls 1 cm off and the harmonic one
    two boxes and a bowl, never the same ones. So the result (the harmonic one) is used
    only where both agree within :data:`AGREE`, where it lies inside the search (the
    border means nothing better was found nearby) and fits better than the start."""
    xy = np.asarray(xy, float)
    jac = _jacobian(camera, xy, (bottom_z + top_z) / 2)
    outlines: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def shape_at(turn_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = round(turn_deg, 4) if shape == "square" else 0.0
        if key not in outlines:
            pts, nrm = outline(camera, shape, xy, math.radians(key), footprint, bottom_z, top_z)
            sector = _sectors(nrm)
            ks = np.unique(sector)
            weights = (sector[:, None] == ks[None]).astype(np.float32)
            outlines[key] = (pts, direction_index(nrm), weights)
        return outlines[key]

    first = shape_at(0.0)[0]
    margin = int(math.ceil(np.abs(jac).sum(axis=1).max() * (REACH + 0.002))) + 4
    lo, hi = np.floor(first.min(axis=0)), np.ceil(first.max(axis=0))
    # the turns tried (at most 5.5 degrees) move a normal by less than the orientations'
    # spacing, so the start's directions and their neighbours are all that is read
    used = {int(d) + k for d in np.unique(shape_at(0.0)[1]) for k in (-1, 0, 1)}
    region = edges.directional(
        (int(lo[0]) - margin, int(lo[1]) - margin, int(hi[0]) + margin, int(hi[1]) + margin),
        {d % DIRECTIONS for d in used},
    )

    def per_side(turn_deg: float, shifts: np.ndarray, stride: int) -> np.ndarray:
        pts, direction, weights = shape_at(turn_deg)
        pts, direction, weights = pts[::stride], direction[::stride], weights[::stride]
        weights = weights / np.maximum(weights.sum(axis=0), 1.0)
        moved = pts[None] + (shifts @ jac.T)[:, None, :]
        return region.read(moved, direction[None]) @ weights  # mean per side / eighth

    found = [_search(per_side, mean, shape) for mean in (_harmonic, _geometric)]
    (score, turn, shift), (_, _, other) = found
    start = float(_harmonic(per_side(0.0, np.zeros((1, 2)), 1))[0])
    out = xy + shift
    inside = float(np.abs(shift).max()) < REACH - 0.002
    agree = float(np.linalg.norm(shift - other)) <= AGREE
    return Refined(
        (float(out[0]), float(out[1])),
        math.radians(turn),
        score,
        start,
        inside and agree and score > start,
    )


def _geometric(per: np.ndarray) -> np.ndarray:
    return np.exp(np.log(per + 1.0).mean(axis=1))


def _harmonic(per: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 / (per + 1.0)).mean(axis=1)


def _search(
    per_side: Callable[[float, np.ndarray, int], np.ndarray],
    mean: Callable[[np.ndarray], np.ndarray],
    shape: str,
) -> tuple[float, float, np.ndarray]:
    """Coarse to fine over :data:`STAGES`: the best fit by ``mean``, its turn (degrees)
    and its shift from the start (m)."""
    score, turn, shift = -1.0, 0.0, np.zeros(2)
    for half, step, turns, stride in STAGES:
        grid = _grid(half, step) + shift
        best = (-1.0, turn, shift)
        for dt in turns if shape == "square" else (0.0,):
            t = turn + dt
            s = mean(per_side(t, grid, stride))
            k = int(np.argmax(s))
            if s[k] > best[0]:
                best = (float(s[k]), t, grid[k])
        score, turn, shift = best
    return score, turn, shift
