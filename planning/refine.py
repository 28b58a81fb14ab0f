"""Plan refinement: redundancy pruning, then buffer optimality (static and dynamic).

Every candidate change is replayed exactly (:func:`planning.simulate.simulate`)
in the mode's true metric and kept only if the plan stays valid and gets
strictly cheaper, so refinement can never make a plan invalid or costlier.
"""

from __future__ import annotations

import time

import numpy as np

from planning.carry import improve_by_carrying
from planning.expansion import _cells
from planning.freespace import occupancy, summed_area, valid_centres
from planning.insertion import improve_by_inserting
from planning.order import best_order
from planning.problem import Problem
from planning.simulate import (
    Trace,
    advance_cost,
    place_of,
    simulate,
    simulate_valid,
    suffix_cost,
)
from planning.state import Act, State, extents_of, initial_state

EPS = 1e-9


def _cost(p: Problem, acts: list[Act], start: State) -> float | None:
    t = simulate(p, acts, start)
    return None if t is None else t.total


def prune(
    p: Problem, acts: list[Act], start: State | None = None, deadline: float | None = None
) -> list[Act]:
    """Redundancy pruning: merge consecutive actions on one object into the last, drop
    actions that change nothing, then drop any single action whose removal keeps the
    plan valid and makes it cheaper; repeat until nothing changes. The same decisions as
    a full replay per candidate (tested)."""
    start = start or initial_state(p)
    best = _cost(p, acts, start)
    if best is None:
        return acts
    # consecutive actions on the same object: keep the last
    merged: list[Act] = []
    for a in acts:
        if merged and merged[-1].obj == a.obj:
            cand = merged[:-1] + [a]
            merged = cand
        else:
            merged.append(a)
    c = _cost(p, merged, start)
    if c is not None and c <= best + EPS:
        acts, best = merged, c
    # single removals: the candidate equals the plan before k, so it is replayed from k
    # after the cost-only pre-check (planning.simulate.suffix_cost), as in reorder
    trace = simulate_valid(p, acts, start)  # acts replays: best is its cost
    changed = True
    while changed:
        changed = False
        for k in range(len(acts)):
            if deadline is not None and time.perf_counter() > deadline:
                return acts
            cand = acts[:k] + acts[k + 1 :]
            c = suffix_cost(p, trace, cand, k, bound=best - EPS)
            if c is not None:
                acts, best, changed = cand, c, True
                trace = simulate_valid(p, acts, start)
                break
    return acts


def _next_on(acts: list[Act], b: int) -> int | None:
    o = acts[b].obj
    for i in range(b + 1, len(acts)):
        if acts[i].obj == o:
            return i
    return None


def buffer_optimality(
    p: Problem,
    acts: list[Act],
    start: State | None = None,
    max_passes: int = 4,
    top_k: int = 4,
    deadline: float | None = None,
) -> list[Act]:
    """Re-choose every buffer (an action on an object that is moved again later) among
    the free cells for the whole interval and the bases that stay clear through it."""
    start = start or initial_state(p)
    trace = simulate(p, acts, start)
    if trace is None:
        return acts
    best = trace.total
    for _ in range(max_passes):
        improved = False
        for b in range(len(acts)):
            if deadline is not None and time.perf_counter() > deadline:
                return acts
            i = _next_on(acts, b)
            if i is None:
                continue
            o = acts[b].obj
            states = trace.states
            cands: list[Act] = []
            # static buffers: free for o in every state from after b to before i
            mask = None
            for t in range(b + 1, i + 1):
                s = states[t]
                ext = extents_of(p, s)
                occ = occupancy(p.grid, s.pos, s.below, p.sizes, exclude=o, extents=ext)
                m = valid_centres(summed_area(occ), ext[o])
                mask = m if mask is None else (mask & m)
                if not mask.any():
                    break
            if mask is not None and mask.any():
                cells = _cells(p.grid)[np.flatnonzero(mask.ravel())]
                pick_b = states[b].pos[o]
                score = p.metric.d_many(pick_b, cells)
                if i == b + 1:
                    score = score + p.metric.d_many(place_of(states, acts, i), cells)
                else:
                    # legs: pick_b -> q, q -> next pick, last place before i -> q, q -> place_i
                    score = score + p.metric.d_many(states[b + 1].pos[acts[b + 1].obj], cells)
                    score = score + p.metric.d_many(states[i].arm, cells)
                    score = score + p.metric.d_many(place_of(states, acts, i), cells)
                k = min(top_k, score.size)
                for c in np.argpartition(score, k - 1)[:k] if k < score.size else range(score.size):
                    q = (int(cells[c, 0]), int(cells[c, 1]))
                    if acts[b].kind != "move" or acts[b].to != q:
                        cands.append(Act("move", o, to=q))
            # dynamic buffers: any base o may stand on
            if p.stacking != "ns":
                for j in range(p.n):
                    if p.can_stack[o, j] and not (acts[b].kind == "stack" and acts[b].on == j):
                        cands.append(Act("stack", o, on=j))
            for a in cands:
                cand = acts[:b] + [a] + acts[b + 1 :]
                t2 = simulate(p, cand, start)
                if t2 is not None and t2.total < best - EPS:
                    acts, best, trace, improved = cand, t2.total, t2, True
        if not improved:
            break
    return acts


class _Later:
    """Or-opt moves of the block at ``i`` to a later place ``j``: the candidate
    ``rest[:j] + block + rest[j:]`` first differs from the plan at ``i``, but shares
    ``rest[:j]`` with every later candidate, so the cost-only pre-check of ``rest[i:j]``
    is run once, extended by one action per ``j``, instead of once per candidate. The
    same sums in the same order as :func:`planning.simulate.suffix_cost` from ``i``,
    hence the same decisions; a candidate that passes is replayed with the legality
    tests from ``i``, as there."""

    def __init__(self, p: Problem, trace: Trace, i: int, rest: list[Act]) -> None:
        self.p, self.trace, self.i, self.rest = p, trace, i, rest
        self.head = sum(trace.costs[:i])
        s = trace.states[i]
        self.pos, self.below, self.arm, self.c = list(s.pos), list(s.below), s.arm, self.head
        self.done = i  # rest[i:done] replayed into pos, below, arm, c
        self.broken = False  # rest[i:done] is no plan: nor is any candidate from here on

    def cost(self, cand: list[Act], block: list[Act], j: int, bound: float) -> float | None:
        """``suffix_cost(p, trace, cand, i, bound)`` for ``cand = rest[:j] + block +
        rest[j:]``, ``j > i``, called with increasing ``j``."""
        p = self.p
        if self.broken:
            return None
        got = advance_cost(p, self.pos, self.below, self.arm, self.c, self.rest, self.done, j)
        if got is None:
            self.broken = True
            return None
        self.arm, self.c = got
        self.done = j
        pos, below = list(self.pos), list(self.below)
        mid = advance_cost(p, pos, below, self.arm, self.c, block)
        end = None if mid is None else advance_cost(p, pos, below, mid[0], mid[1], self.rest, j)
        if end is None or end[1] + p.nu * p.d(end[0], p.home) >= bound:
            return None
        tail = simulate(p, cand[self.i :], self.trace.states[self.i])
        return None if tail is None else self.head + tail.total


def reorder(
    p: Problem,
    acts: list[Act],
    start: State | None = None,
    deadline: float | None = None,
    max_passes: int = 4,
    widths: tuple[int, ...] = (1, 2),
    two_opt: bool = True,
) -> list[Act]:
    """Reorder the sequence (the order is a tour of the arm): relocate single actions
    and pairs (or-opt), reverse segments (2-opt); keep strictly cheaper valid orders.

    A candidate equals the plan up to its first changed position, so it is replayed
    from there (:func:`planning.simulate.suffix_cost`: the states before it are the
    plan's), and its cost is summed first without the legality tests: a candidate that
    is not cheaper (most of them) is dropped without them. The same decisions as a
    full replay per candidate (tested)."""
    start = start or initial_state(p)
    trace = simulate(p, acts, start)
    if trace is None:
        return acts
    best = trace.total
    for _ in range(max_passes):
        improved = False
        # or-opt: relocate blocks of one or two consecutive actions
        for width in widths:
            for i in range(len(acts) - width + 1):
                block = acts[i : i + width]
                rest = acts[:i] + acts[i + width :]
                choice = None
                later = _Later(p, trace, i, rest)
                for j in range(len(rest) + 1):
                    if j == i:
                        continue
                    if deadline is not None and time.perf_counter() > deadline:
                        return acts
                    cand = rest[:j] + block + rest[j:]
                    if j < i:
                        c = suffix_cost(p, trace, cand, j, bound=best - EPS)
                    else:
                        c = later.cost(cand, block, j, bound=best - EPS)
                    if c is not None:
                        best, choice = c, cand
                if choice is not None:
                    acts, improved = choice, True
                    trace = simulate_valid(p, acts, start)
        # 2-opt: reverse a segment of the arm's tour
        for i in range(len(acts) - 1 if two_opt else 0):
            for j in range(i + 2, len(acts) + 1):
                if deadline is not None and time.perf_counter() > deadline:
                    return acts
                cand = acts[:i] + acts[i:j][::-1] + acts[j:]
                c = suffix_cost(p, trace, cand, i, bound=best - EPS)
                if c is not None:
                    acts, best, improved = cand, c, True
                    trace = simulate_valid(p, acts, start)
        if not improved:
            break
    return acts


def refine(
    p: Problem,
    acts: list[Act],
    start: State | None = None,
    deadline: float | None = None,
    max_passes: int = 4,
    carry_lookahead: int = 25,
    order_nodes: int = 20000,
) -> list[Act]:
    """Pruning, buffer optimality, reordering (local, then exact up to ``order_nodes``
    search nodes: :func:`planning.order.best_order`), carry insertion, buffer insertion
    (:mod:`planning.insertion`), pruning again; repeated while it pays (bounded)."""
    start = start or initial_state(p)
    acts = prune(p, acts, start, deadline)
    best = _cost(p, acts, start)
    assert best is not None, "refine needs a plan that replays"
    steps = (
        lambda a: buffer_optimality(p, a, start, max_passes=max_passes, deadline=deadline),
        lambda a: reorder(p, a, start, deadline=deadline, max_passes=max_passes),
        lambda a: (
            best_order(p, a, start, node_limit=order_nodes, deadline=deadline) if order_nodes else a
        ),
        lambda a: improve_by_carrying(p, a, start, deadline=deadline, lookahead=carry_lookahead),
        lambda a: improve_by_inserting(p, a, start, deadline=deadline),
        lambda a: prune(p, a, start, deadline),
    )
    for _ in range(max_passes):
        for step in steps:
            if deadline is not None and time.perf_counter() > deadline:
                return acts  # every step keeps the plan valid, so stopping between two is safe
            acts = step(acts)
        c = _cost(p, acts, start)
        if c is None or c > best - EPS:
            break
        best = c
    return acts
