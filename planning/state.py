"""Search states and the move / stack transitions with dynamic buffers.

A state is the relational graph (who stands on whom), every object's cell and
the arm's cell. Stacked objects share their root's cell, so moving a base moves
everything above it at no extra cost (the dynamic buffer). Under static
stacking (``ss``) an object that carries another may not move; under no
stacking (``ns``) stack actions are never legal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.freespace import chain_extents, fits_among, is_free
from planning.problem import Problem


@dataclass(frozen=True, slots=True)
class Act:
    """A planner-level action on object indices: ``move`` to a cell or ``stack`` on a base."""

    kind: str  # "move" | "stack"
    obj: int
    to: tuple[int, int] | None = None
    on: int | None = None


@dataclass(frozen=True, slots=True)
class State:
    pos: tuple[tuple[int, int], ...]
    below: tuple[int, ...]
    arm: tuple[int, int]

    @property
    def key(self) -> tuple:
        return (self.pos, self.below, self.arm)

    def above(self) -> list[int]:
        """``above[j]``: the object standing on ``j`` or -1."""
        out = [-1] * len(self.below)
        for i, b in enumerate(self.below):
            if b != -1:
                out[b] = i
        return out


def initial_state(p: Problem) -> State:
    return State(pos=p.start_pos, below=p.start_below, arm=p.home)


def at_goal(p: Problem, s: State, i: int) -> bool:
    gb = p.goal_below[i]
    if s.below[i] != gb:
        return False
    return gb != -1 or s.pos[i] == p.goal_pos[i]


def remaining(p: Problem, s: State) -> list[int]:
    return [i for i in range(p.n) if not at_goal(p, s, i)]


def is_goal(p: Problem, s: State) -> bool:
    """Every object at its goal (:func:`at_goal` for all, in one pass: a table goal has a
    cell and ``goal_below == -1``, a stacked goal no cell)."""
    if s.below != p.goal_below:
        return False
    pos = s.pos
    for i, g in enumerate(p.goal_pos):  # noqa: SIM110 (a generator is slower here)
        if g is not None and pos[i] != g:
            return False
    return True


def carried_by(s: State, i: int) -> list[int]:
    """``i`` and everything stacked above it, bottom first. The object on ``k`` is the
    one whose ``below`` is ``k`` (at most one), found by the tuple's own C search: this
    runs on every transition, and building the whole ``above`` list cost more."""
    below = s.below
    out = [i]
    k = i
    while k in below:
        k = below.index(k)
        out.append(k)
    return out


def may_pick(p: Problem, s: State, i: int, above: list[int] | None = None) -> bool:
    """Whether ``i`` may be picked at all under the stacking mode."""
    if p.stacking == "ds":
        return True
    above = above if above is not None else s.above()
    return above[i] == -1


def may_stack(p: Problem, s: State, i: int, j: int, above: list[int] | None = None) -> bool:
    """Whether ``i`` (with its stack) may be placed on ``j`` now."""
    if p.stacking == "ns" or i == j or not p.can_stack[i, j]:
        return False
    above = above if above is not None else s.above()
    if above[j] != -1 or s.below[i] == j:
        return False
    # j must not be inside i's own stack (that would make a cycle)
    k = above[i]
    while k != -1:
        if k == j:
            return False
        k = above[k]
    return may_pick(p, s, i, above) and stack_fits(p, s, i, j)


EXTENTS_CACHED = 20_000  # footprint arrays kept per problem (about 2 KB each at n = 100)


def extents_of(p: Problem, s: State) -> np.ndarray:
    """Stack footprints of ``s`` (:func:`planning.freespace.chain_extents`); when every
    object has one size they are just the sizes, and nothing is computed. They depend on
    ``s.below`` alone, which the replays of refinement meet again and again: cached per
    problem (read-only arrays; the cache is emptied when full)."""
    if not p.wide_children:
        return p.sizes
    cache = p.extents_cache
    ext = cache.get(s.below)
    if ext is None:
        if len(cache) >= EXTENTS_CACHED:
            cache.clear()
        ext = chain_extents(s.below, p.sizes)
        ext.setflags(write=False)
        cache[s.below] = ext
    return ext


def root_of(s: State, j: int) -> int:
    while s.below[j] != -1:
        j = s.below[j]
    return j


def stack_fits(p: Problem, s: State, i: int, j: int, extents: np.ndarray | None = None) -> bool:
    """Whether the stack under ``j`` still has room on the table once ``i``'s stack is put
    on it (a wider child makes the stack's footprint grow). Always true when ``i``'s
    stack is no wider than ``j``'s root stack."""
    return stack_fits_many(p, s, i, [j], extents)[0]


def stack_fits_many(
    p: Problem, s: State, i: int, bases: list[int], extents: np.ndarray | None = None
) -> list[bool]:
    """:func:`stack_fits` for several bases of one object at once: the grown footprint at
    the base's root must lie inside the table and overlap no other table-level stack
    (``i``'s own stack leaves its place). Rectangle tests on the roots' footprints, set
    up once per call, instead of an occupancy grid per base: the same answer as
    :func:`planning.freespace.is_free` on that grid (every footprint lies on the table),
    at a few microseconds per base instead of tens."""
    if not p.wide_children:
        return [True] * len(bases)
    ext = extents_of(p, s) if extents is None else extents
    out: list[bool] = []
    rects = None
    for j in bases:
        r = root_of(s, j)
        grown = np.maximum(ext[r], ext[i])
        if (grown <= ext[r]).all():
            out.append(True)
            continue
        if rects is None:
            rects = _root_rects(s, i, ext)
        roots, x0, x1, y0, y1 = rects
        sx, sy = int(grown[0]), int(grown[1])
        wx0, wy0 = s.pos[r][0] - sx // 2, s.pos[r][1] - sy // 2
        wx1, wy1 = wx0 + sx, wy0 + sy
        if wx0 < 0 or wy0 < 0 or wx1 > p.grid[0] or wy1 > p.grid[1]:
            out.append(False)
            continue
        hit = (x0 < wx1) & (wx0 < x1) & (y0 < wy1) & (wy0 < y1) & (roots != r)
        out.append(not bool(hit.any()))
    return out


def _root_rects(s: State, i: int, ext: np.ndarray) -> tuple[np.ndarray, ...]:
    """Indices and footprint rectangles (``x0, x1, y0, y1``, half-open) of the stacks
    standing on the table, ``i``'s own stack left out."""
    roots = np.array([k for k, b in enumerate(s.below) if b == -1 and k != i], dtype=int)
    if roots.size == 0:
        z = np.zeros(0, dtype=int)
        return roots, z, z, z, z
    pos = np.array(s.pos, dtype=int)[roots]
    e = np.asarray(ext, dtype=int)[roots]
    x0 = pos[:, 0] - e[:, 0] // 2
    y0 = pos[:, 1] - e[:, 1] // 2
    return roots, x0, x0 + e[:, 0], y0, y0 + e[:, 1]


def may_move(
    p: Problem, s: State, i: int, to: tuple[int, int], occ: np.ndarray | None = None
) -> bool:
    """Whether ``i`` (with its stack) may be put on the table at ``to``."""
    if not may_pick(p, s, i):
        return False
    ext = extents_of(p, s)
    if occ is None:
        return fits_among(p.grid, s.pos, s.below, ext, i, to)
    return is_free(occ, to, ext[i])


def apply(p: Problem, s: State, a: Act) -> tuple[State, float]:
    """Successor state and the action's cost (no legality check: see ``may_*``)."""
    pick = s.pos[a.obj]
    if a.kind == "move":
        assert a.to is not None
        place = a.to
        below = list(s.below)
        below[a.obj] = -1
    else:
        assert a.on is not None
        place = s.pos[a.on]
        below = list(s.below)
        below[a.obj] = a.on
    pos = list(s.pos)
    for k in carried_by(s, a.obj):
        pos[k] = place
    d = p.d
    cost = p.nu * (d(s.arm, pick) + d(pick, place)) + p.c_pp
    return State(pos=tuple(pos), below=tuple(below), arm=place), cost


def return_cost(p: Problem, s: State) -> float:
    return p.nu * p.d(s.arm, p.home)
