"""A first plan for dense scenes: best-first search over parking moves.

The cost-aware greedy (:mod:`planning.greedy`) parks a blocker where the detour
is smallest, which in a dense scene (five 31-cell squares on a 100 x 100 table,
none stackable) is usually right in front of the next goal; the scene then
looks unsolvable to it, and MCTS needs a few hundred random rollouts to find a
plan. Here the search is for feasibility first: a state is better the more
objects are at their goal (ties: cheaper so far), and a blocker is parked only
at the *extreme* cells of where it fits (the free cells furthest towards each of
the four table corners, among the cells that cover no other goal when there are
any, and among all), plus the free cell nearest its own goal. Extreme cells
leave the most room behind, which is what a sliding puzzle needs. It is not
complete (the candidate cells are a sample), so it is one goal attempter among
others in :mod:`planning.astar`; every plan it returns replays.
"""

from __future__ import annotations

import heapq
import itertools
import time

import numpy as np

from planning.expansion import FreeSpace, _cells, is_valid_base, valid_bases
from planning.freespace import fits_among
from planning.problem import Problem
from planning.state import Act, State, apply, at_goal, extents_of

# the four corner directions: a cell's score is dx * x + dy * y
_CORNERS = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])


def parking_cells(p: Problem, fs: FreeSpace, b: int) -> list[tuple[int, int]]:
    """Candidate cells to park ``b`` in: per corner direction the furthest free cell,
    among the cells that keep every other goal clear (when there are any) and among
    all, and the free cell nearest ``b``'s own final cell."""
    mask = fs.mask(b)
    if not mask.any():
        return []
    out: list[tuple[int, int]] = []
    clear = mask & fs.goal_clear(b)
    for use in (clear, mask) if clear.any() else (mask,):
        cells = _cells(p.grid)[np.flatnonzero(use.ravel())]
        for k in np.argmax(cells @ _CORNERS.T, axis=0):
            out.append((int(cells[k, 0]), int(cells[k, 1])))
        near = int(np.argmin(p.metric.d_many(p.final_pos[b], cells)))
        out.append((int(cells[near, 0]), int(cells[near, 1])))
    return list(dict.fromkeys(out))  # distinct, in order


def successors(p: Problem, s: State) -> list[Act]:
    """Goal moves where a goal is free; otherwise parking moves and stacks for every
    object (an object at its goal may block another's)."""
    fs = FreeSpace(p, s)
    above = s.above()
    out: list[Act] = []
    for k in range(p.n):
        if p.stacking != "ds" and above[k] != -1:
            continue
        if not at_goal(p, s, k):
            gb, goal = p.goal_below[k], p.goal_pos[k]
            if gb == -1 and goal is not None and fs.free(k, goal):
                out.append(Act("move", k, to=goal))
                continue
            if gb != -1 and is_valid_base(p, s, k, gb, above):
                out.append(Act("stack", k, on=gb))
                continue
        out.extend(Act("move", k, to=q) for q in parking_cells(p, fs, k))
        out.extend(Act("stack", k, on=j) for j in valid_bases(p, s, k, above))
    return out


def park_search(
    p: Problem,
    start: State,
    max_expansions: int = 400,
    deadline: float | None = None,
) -> list[Act] | None:
    """A plan from ``start`` by best-first search on (objects not at goal, cost so far),
    or ``None`` within ``max_expansions`` expanded states or the deadline."""
    tie = itertools.count()

    def left(s: State) -> int:
        """Objects not at goal, counted twice when their goal is not free now."""
        ext = extents_of(p, s)
        out = 0
        for i in range(p.n):
            if at_goal(p, s, i):
                continue
            out += 1
            goal = p.goal_pos[i]
            if goal is not None and not fits_among(p.grid, s.pos, s.below, ext, i, goal):
                out += 1
        return out

    heap: list[tuple[int, float, int, State, tuple[Act, ...]]] = [
        (left(start), 0.0, next(tie), start, ())
    ]
    seen = {start.key}
    expanded = 0
    while heap and expanded < max_expansions:
        if deadline is not None and time.perf_counter() > deadline:
            return None
        rem, g, _, s, path = heapq.heappop(heap)
        if rem == 0:
            return list(path)
        expanded += 1
        for a in successors(p, s):
            s2, c = apply(p, s, a)
            if s2.key in seen:
                continue
            seen.add(s2.key)
            r2 = left(s2)
            if r2 == 0:
                return list(path + (a,))  # feasibility first: the first plan found
            heapq.heappush(heap, (r2, g + c, next(tie), s2, path + (a,)))
    return None
