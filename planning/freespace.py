"""Free placements: an occupancy grid and a summed-area table.

``valid_centres`` answers "where may this footprint go?" for every cell of the
table in one vectorised pass: a placement is free when the window sum of the
occupancy grid under its footprint is zero.
"""

from __future__ import annotations

import numpy as np


def chain_extents(below, sizes: np.ndarray) -> np.ndarray:
    """``(n, 2)``: per object, the footprint of what moves with it (itself and everything
    above it), the per-axis maximum of their sizes. A spoon lying across a mug makes the
    mug's stack as long as the spoon; the planner must keep that much room free."""
    n = len(below)
    ext = np.array(sizes, dtype=int).reshape(n, 2).copy()
    above = [-1] * n
    for i, b in enumerate(below):
        if b != -1:
            above[b] = i
    for i in range(n):
        k = above[i]
        while k != -1:
            ext[i] = np.maximum(ext[i], sizes[k])
            k = above[k]
    return ext


def occupancy(
    grid: tuple[int, int],
    pos,
    below,
    sizes: np.ndarray,
    exclude: int = -1,
    extents: np.ndarray | None = None,
) -> np.ndarray:
    """Count of table-level stack footprints covering each cell (``exclude``: a stack left
    out). A stack covers its root's cell with the extent of everything in it."""
    occ = np.zeros(grid, dtype=np.int16)
    ext = chain_extents(below, sizes) if extents is None else extents
    for i, (p, b) in enumerate(zip(pos, below)):
        if b != -1 or i == exclude:
            continue
        sx, sy = ext[i]
        x0, y0 = p[0] - sx // 2, p[1] - sy // 2
        occ[max(x0, 0) : x0 + sx, max(y0, 0) : y0 + sy] += 1
    return occ


def fits_among(grid: tuple[int, int], pos, below, ext, i: int, centre) -> bool:
    """Whether ``i``'s stack (extent ``ext[i]``) fits at ``centre``: inside the table and
    overlapping no other table-level stack. The same answer as :func:`is_free` on
    ``occupancy(..., exclude=i)``, by rectangle tests instead of a grid: one placement
    query costs O(n), not O(H W)."""
    if isinstance(ext, np.ndarray):
        ext = ext.tolist()  # one conversion beats two numpy scalar reads per object
    sx, sy = ext[i]
    x0, y0 = centre[0] - sx // 2, centre[1] - sy // 2
    if x0 < 0 or y0 < 0 or x0 + sx > grid[0] or y0 + sy > grid[1]:
        return False
    x1, y1 = x0 + sx, y0 + sy
    for k, (q, b) in enumerate(zip(pos, below)):
        if b != -1 or k == i:
            continue
        kx, ky = ext[k]
        kx0, ky0 = q[0] - kx // 2, q[1] - ky // 2
        if kx0 < x1 and x0 < kx0 + kx and ky0 < y1 and y0 < ky0 + ky:
            return False
    return True


def summed_area(occ: np.ndarray) -> np.ndarray:
    """Zero-padded integral image: ``S[i, j] = occ[:i, :j].sum()``."""
    s = np.zeros((occ.shape[0] + 1, occ.shape[1] + 1), dtype=np.int32)
    np.cumsum(np.cumsum(occ, axis=0, dtype=np.int32), axis=1, out=s[1:, 1:])
    return s


def valid_centres(sat: np.ndarray, size) -> np.ndarray:
    """Boolean ``(H, W)`` mask of centre cells where a footprint of ``size`` fits, free."""
    H, W = sat.shape[0] - 1, sat.shape[1] - 1
    sx, sy = int(size[0]), int(size[1])
    mask = np.zeros((H, W), dtype=bool)
    if sx > H or sy > W:
        return mask
    win = sat[sx:, sy:] - sat[:-sx, sy:] - sat[sx:, :-sy] + sat[:-sx, :-sy]
    mask[sx // 2 : sx // 2 + win.shape[0], sy // 2 : sy // 2 + win.shape[1]] = win == 0
    return mask


def is_free(occ: np.ndarray, centre, size) -> bool:
    """Whether one footprint fits at ``centre`` (inside the table and on free cells)."""
    H, W = occ.shape
    sx, sy = int(size[0]), int(size[1])
    x0, y0 = centre[0] - sx // 2, centre[1] - sy // 2
    if x0 < 0 or y0 < 0 or x0 + sx > H or y0 + sy > W:
        return False
    return not occ[x0 : x0 + sx, y0 : y0 + sy].any()
