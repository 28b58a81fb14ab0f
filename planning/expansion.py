"""Successor generation (the paper's Algorithm 1) and free-placement queries.

For every object not at its goal: up to ``N_stack = max(floor(0.6 N_buf), 1)``
stack actions onto sampled valid bases, then moves: only the goal when the goal
is free, else ``N_buf - #stacks`` sampled free cells. Our sampler is
cost-aware: half of the buffer samples are drawn among the cells with the
smallest detour ``d(p, q) + d(q, F)`` (pick to buffer to final cell), half
uniformly, so the search sees both cheap and diverse buffers.
"""

from __future__ import annotations

import numpy as np

from planning.freespace import occupancy, summed_area
from planning.problem import Problem
from planning.state import Act, State, extents_of, stack_fits_many


class FreeSpace:
    """Free-centre masks of one state, computed lazily per object.

    One summed-area table per distinct footprint size gives the occupancy under
    every window; an object's own footprint is then subtracted analytically
    (the overlap of two equal rectangles is a product of two 1-D terms), so
    excluding the object costs no second table.
    """

    def __init__(self, p: Problem, s: State) -> None:
        self.p = p
        self.s = s
        self.ext = extents_of(p, s)
        self.base = occupancy(p.grid, s.pos, s.below, p.sizes, extents=self.ext)
        self._cache: dict[int, np.ndarray] = {}
        self._win: dict[tuple[int, int], np.ndarray] = {}
        self._goal_cover: np.ndarray | None = None
        self._goal_win: dict[tuple[int, int], np.ndarray] = {}
        self._clear: dict[int, np.ndarray] = {}

    def _windows(self, grid: np.ndarray, store: dict, size: tuple[int, int]) -> np.ndarray:
        w = store.get(size)
        if w is None:
            sat = summed_area(grid)
            sx, sy = size
            w = sat[sx:, sy:] - sat[:-sx, sy:] - sat[sx:, :-sy] + sat[:-sx, :-sy]
            store[size] = w
        return w

    def _masked(
        self, win: np.ndarray, size: tuple[int, int], own: tuple[int, int] | None
    ) -> np.ndarray:
        """Valid centres (H, W) where ``win`` minus the overlap with ``own`` is zero."""
        H, W = self.p.grid
        sx, sy = size
        mask = np.zeros((H, W), dtype=bool)
        if sx > H or sy > W:
            return mask
        if own is None:
            free = win == 0
        else:
            cx = np.arange(win.shape[0]) + sx // 2
            cy = np.arange(win.shape[1]) + sy // 2
            ox = np.maximum(0, sx - np.abs(cx - own[0]))
            oy = np.maximum(0, sy - np.abs(cy - own[1]))
            free = (win - np.outer(ox, oy)) == 0
        mask[sx // 2 : sx // 2 + win.shape[0], sy // 2 : sy // 2 + win.shape[1]] = free
        return mask

    def mask(self, i: int) -> np.ndarray:
        m = self._cache.get(i)
        if m is None:
            size = (int(self.ext[i][0]), int(self.ext[i][1]))
            own = self.s.pos[i] if self.s.below[i] == -1 else None
            if size[0] > self.p.grid[0] or size[1] > self.p.grid[1]:
                m = np.zeros(self.p.grid, dtype=bool)
            else:
                m = self._masked(self._windows(self.base, self._win, size), size, own)
            if own is not None:
                m[own] = False  # staying put is not a move
            self._cache[i] = m
        return m

    def goal_clear(self, i: int) -> np.ndarray:
        """Centres where ``i`` would not cover the goal of another object still to place."""
        m = self._clear.get(i)
        if m is None:
            p, s = self.p, self.s
            if self._goal_cover is None:
                cover = np.zeros(p.grid, dtype=np.int16)
                for j in range(p.n):
                    if p.goal_below[j] != -1 or (s.below[j] == -1 and s.pos[j] == p.goal_pos[j]):
                        continue
                    goal = p.goal_pos[j]
                    assert goal is not None  # goal_below == -1: the goal is a table cell
                    (gx, gy), (sx, sy) = goal, p.sizes[j]
                    x0, y0 = gx - sx // 2, gy - sy // 2
                    cover[max(x0, 0) : x0 + sx, max(y0, 0) : y0 + sy] += 1
                self._goal_cover = cover
            size = (int(p.sizes[i][0]), int(p.sizes[i][1]))
            own_goal = (
                p.goal_pos[i]
                if (p.goal_below[i] == -1 and not (s.below[i] == -1 and s.pos[i] == p.goal_pos[i]))
                else None
            )
            if size[0] > p.grid[0] or size[1] > p.grid[1]:
                m = np.zeros(p.grid, dtype=bool)
            else:
                m = self._masked(
                    self._windows(self._goal_cover, self._goal_win, size), size, own_goal
                )
            self._clear[i] = m
        return m

    def free(self, i: int, cell: tuple[int, int]) -> bool:
        """One placement query; cheaper than the full mask when that is not cached."""
        m = self._cache.get(i)
        if m is not None:
            return bool(m[cell])
        p, s = self.p, self.s
        H, W = p.grid
        sx, sy = int(self.ext[i][0]), int(self.ext[i][1])
        x0, y0 = cell[0] - sx // 2, cell[1] - sy // 2
        if x0 < 0 or y0 < 0 or x0 + sx > H or y0 + sy > W:
            return False
        if s.below[i] == -1 and tuple(s.pos[i]) == tuple(cell):
            return False
        covered = int(self.base[x0 : x0 + sx, y0 : y0 + sy].sum())
        if covered and s.below[i] == -1:
            ox0, oy0 = s.pos[i][0] - sx // 2, s.pos[i][1] - sy // 2
            ix = max(0, min(x0 + sx, ox0 + sx) - max(x0, ox0))
            iy = max(0, min(y0 + sy, oy0 + sy) - max(y0, oy0))
            covered -= ix * iy
        return covered == 0


_GRID_CACHE: dict[tuple[int, int], np.ndarray] = {}


def _cells(grid: tuple[int, int]) -> np.ndarray:
    c = _GRID_CACHE.get(grid)
    if c is None:
        xs, ys = np.meshgrid(np.arange(grid[0]), np.arange(grid[1]), indexing="ij")
        c = np.stack([xs.ravel(), ys.ravel()], axis=1)
        _GRID_CACHE[grid] = c
    return c


def sample_buffers(
    p: Problem,
    mask: np.ndarray,
    pick: tuple[int, int],
    final: tuple[int, int],
    k: int,
    rng: np.random.Generator,
    greedy_share: float = 0.5,
) -> list[tuple[int, int]]:
    """Up to ``k`` free cells: the cheapest detours first (``greedy_share`` of them),
    the rest uniformly at random, without repeats."""
    flat = np.flatnonzero(mask.ravel())
    if flat.size == 0 or k <= 0:
        return []
    cells = _cells(p.grid)[flat]
    out: list[int] = []
    n_greedy = int(round(k * greedy_share))
    if n_greedy > 0:
        detour = p.metric.d_many(pick, cells) + p.metric.d_many(final, cells)
        # a little noise keeps equal-detour cells from always winning in the same order
        detour = detour + rng.random(detour.size) * 1e-3
        take = min(n_greedy, detour.size)
        best = (
            np.argpartition(detour, take - 1)[:take]
            if take < detour.size
            else np.arange(detour.size)
        )
        out.extend(int(b) for b in best)
    rest = k - len(out)
    if rest > 0:
        taken = set(out)
        draws = rng.choice(
            cells.shape[0], size=min(cells.shape[0], rest + len(taken)), replace=False
        )
        out.extend(int(b) for b in draws if int(b) not in taken)
        out = out[:k]
    return [(int(cells[b, 0]), int(cells[b, 1])) for b in out]


def valid_bases(p: Problem, s: State, i: int, above: list[int]) -> list[int]:
    """Bases ``i`` may be stacked on now (stable, top clear, not in ``i``'s own stack)."""
    if p.stacking == "ns":
        return []
    if p.stacking == "ss" and above[i] != -1:
        return []
    own = _own_stack(i, above)
    row = p.can_stack[i]
    out = [
        j
        for j in range(p.n)
        if row[j] and above[j] == -1 and j != i and j not in own and s.below[i] != j
    ]
    if out and p.wide_children:
        fits = stack_fits_many(p, s, i, out, extents_of(p, s))
        out = [j for j, ok in zip(out, fits) if ok]
    return out


def is_valid_base(p: Problem, s: State, i: int, j: int, above: list[int]) -> bool:
    """``j in valid_bases(p, s, i, above)``, without testing every other base (the
    greedy and the rollouts ask this of the goal base alone, once per object)."""
    if p.stacking == "ns" or (p.stacking == "ss" and above[i] != -1):
        return False
    if not (0 <= j < p.n) or j == i or not p.can_stack[i, j] or above[j] != -1:
        return False
    if s.below[i] == j or j in _own_stack(i, above):
        return False
    return not p.wide_children or stack_fits_many(p, s, i, [j])[0]


def _own_stack(i: int, above: list[int]) -> set[int]:
    """The objects standing (directly or not) on ``i``."""
    own = set()
    k = above[i]
    while k != -1:
        own.add(k)
        k = above[k]
    return own


def expand(
    p: Problem,
    s: State,
    rng: np.random.Generator,
    n_buf: int = 4,
    last_obj: int = -1,
    fs: FreeSpace | None = None,
    remaining: list[int] | None = None,
    greedy_share: float = 0.5,
) -> list[Act]:
    """Algorithm 1: the sampled successor actions of ``s``."""
    fs = fs or FreeSpace(p, s)
    above = s.above()
    n_stack = max(int(np.floor(0.6 * n_buf)), 1)
    acts: list[Act] = []
    rem = (
        remaining
        if remaining is not None
        else [
            i
            for i in range(p.n)
            if not (
                s.below[i] == p.goal_below[i]
                and (p.goal_below[i] != -1 or s.pos[i] == p.goal_pos[i])
            )
        ]
    )
    for k in rem:
        if k == last_obj:
            continue
        if p.stacking != "ds" and above[k] != -1:
            continue
        bases = valid_bases(p, s, k, above)
        gb = p.goal_below[k]
        stacks: list[int] = []
        if gb != -1 and gb in bases:
            stacks.append(gb)  # the goal itself is always offered
            bases = [b for b in bases if b != gb]
        if bases and p.stacking != "ns":
            want = n_stack - len(stacks)
            if want > 0:
                if len(bases) > want:
                    chosen = rng.choice(len(bases), size=want, replace=False)
                    bases = [bases[c] for c in sorted(chosen)]
                stacks.extend(bases)
        acts.extend(Act("stack", k, on=j) for j in stacks)
        n_move = n_buf - len(stacks)
        goal = p.goal_pos[k]
        if gb == -1 and goal is not None and fs.free(k, goal):
            acts.append(Act("move", k, to=goal))
        elif n_move > 0:
            for q in sample_buffers(
                p, fs.mask(k), s.pos[k], p.final_pos[k], n_move, rng, greedy_share
            ):
                acts.append(Act("move", k, to=q))
    return acts
