"""Travel metrics and the plan cost of docs/architecture.md "Cost", in grid cells.

``c(a) = nu * (d(arm, pick) + d(pick, place)) + c_pp`` and
``J = sum c(a) + nu * d(arm_last, home)`` with ``nu = 1 / min(H, W)``.

- stationary: Euclidean distance between cells;
- mobile: both points projected onto the nearest table edge and measured along
  the perimeter ring (length ``2(H-1) + 2(W-1)``) the shorter way round.

:class:`PaperRingMetric` reproduces the authors' own ring numbering, which is
one cell off on the bottom row and the left column; use it only to compare
with their stored costs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class Metric:
    """A distance on grid cells (a metric or pseudo-metric; the triangle inequality holds)."""

    name = "metric"

    def d(self, a: tuple[int, int], b: tuple[int, int]) -> float:
        raise NotImplementedError

    def d_many(self, a: tuple[int, int], pts: np.ndarray) -> np.ndarray:
        """Distances from one cell to an ``(m, 2)`` array of cells."""
        return np.array([self.d(a, (int(p[0]), int(p[1]))) for p in pts], dtype=float)


class EuclideanMetric(Metric):
    name = "euclidean"

    def d(self, a, b) -> float:
        return math.hypot(a[0] - b[0], a[1] - b[1])

    def d_many(self, a, pts: np.ndarray) -> np.ndarray:
        diff = pts - np.asarray(a)
        return np.hypot(diff[:, 0], diff[:, 1])


_RING_TABLES: dict[tuple[type, int, int], np.ndarray] = {}


@dataclass
class RingMetric(Metric):
    """Mobile-base travel along the table's perimeter ring."""

    H: int
    W: int
    name = "ring"

    def __post_init__(self) -> None:
        self.P = 2 * (self.H - 1) + 2 * (self.W - 1)
        self._cache: dict[tuple[int, int], float] = {}
        self._table: np.ndarray | None = None

    def edge(self, x: int, y: int) -> int:
        """Nearest edge: 0 is ``x = 0``, 1 ``y = W-1``, 2 ``x = H-1``, 3 ``y = 0`` (ties in
        that order)."""
        dists = (x, self.W - 1 - y, self.H - 1 - x, y)
        return min(range(4), key=lambda k: (dists[k], k))

    offsets = (0, 0, 0, 0)  # per edge, added to the true ring position (see PaperRingMetric)

    def index(self, p: tuple[int, int]) -> float:
        """Position of a cell's projection along the ring, clockwise from cell (0, 0)."""
        got = self._cache.get(p)
        if got is not None:
            return got
        x, y = p
        H, W = self.H, self.W
        e = self.edge(x, y)
        v = (y, (W - 1) + x, (W - 1) + (H - 1) + (W - 1 - y), self.P - x)[e] + self.offsets[e]
        pos = float(v % self.P)
        self._cache[p] = pos
        return pos

    def d(self, a, b) -> float:
        # the hottest call of the mobile planner: the cached indices read inline
        cache = self._cache
        ia = cache.get(a)
        if ia is None:
            ia = self.index(a)
        ib = cache.get(b)
        if ib is None:
            ib = self.index(b)
        P = self.P
        diff = abs(ia - ib) % P
        return diff if diff <= P - diff else P - diff

    def d_many(self, a, pts: np.ndarray) -> np.ndarray:
        ia = self.index((int(a[0]), int(a[1])))
        idx = self.index_many(pts)
        diff = np.abs(idx - ia) % self.P
        return np.minimum(diff, self.P - diff)

    def index_many(self, pts: np.ndarray) -> np.ndarray:
        """Ring positions of an ``(m, 2)`` array of cells: a lookup in the table of every
        cell's position, computed once per metric (the planners ask this for every free
        cell of a state, many times per plan)."""
        table = self._table
        if table is None:
            key = (type(self), self.H, self.W)
            table = _RING_TABLES.get(key)
            if table is None:  # once per table size and numbering in a process
                xs, ys = np.meshgrid(np.arange(self.H), np.arange(self.W), indexing="ij")
                table = self._positions(np.stack([xs.ravel(), ys.ravel()], axis=1))
                table = _RING_TABLES[key] = table.reshape(self.H, self.W)
                table.flags.writeable = False
            self._table = table
        pts = np.asarray(pts)
        if pts.size and (pts.min() < 0 or pts[:, 0].max() >= self.H or pts[:, 1].max() >= self.W):
            return self._positions(pts)  # off the table: the formula, never a wrapped index
        return table[pts[:, 0], pts[:, 1]]

    def _positions(self, pts: np.ndarray) -> np.ndarray:
        x = pts[:, 0].astype(float)
        y = pts[:, 1].astype(float)
        H, W = self.H, self.W
        dists = np.stack([x, W - 1 - y, H - 1 - x, y], axis=1)
        e = np.argmin(dists, axis=1)  # argmin returns the first minimum: the tie order
        v = np.choose(e, [y, (W - 1) + x, (W - 1) + (H - 1) + (W - 1 - y), self.P - x])
        return np.mod(v + np.asarray(self.offsets, dtype=float)[e], self.P)


@dataclass
class PaperRingMetric(RingMetric):
    """The authors' ring numbering: their code numbers the bottom row and the left column
    one cell further on than the true ring (``W + (H-1) + (W-1-y)`` and ``P - x + 1``)."""

    name = "paper-ring"
    offsets = (0, 0, 1, 1)


def make_metric(mode: str, grid: tuple[int, int], paper: bool = False) -> Metric:
    """The travel metric of a robot mode; ``paper=True`` gives the authors' ring numbering."""
    if mode == "stationary":
        return EuclideanMetric()
    if mode == "mobile":
        return PaperRingMetric(*grid) if paper else RingMetric(*grid)
    raise ValueError(f"unknown robot mode {mode!r}")


def normaliser(grid: tuple[int, int]) -> float:
    """``nu = 1 / min(H, W)``: travel is measured in table widths."""
    return 1.0 / min(grid)
