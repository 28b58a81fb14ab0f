"""The cheapest order of a plan's actions, found exactly.

Local reordering (:func:`planning.refine.reorder`) relocates one or two actions
at a time, and misses orders that need several to move together, such as
putting a stack action before its base travels so that the object rides along.
This search keeps the plan's actions and each object's own order of them, and
finds the cheapest valid interleaving of the objects' sequences by A* over
(actions done per object, state). Every action costs at least ``c_pp``, so
``c_pp`` times the actions left is an admissible heuristic; the plan's own cost
bounds the search from above, so only strictly cheaper orders are explored.

With n objects and k actions the graph has at most ``prod(k_i + 1)`` action
counts times the arm's k places (rides make a few more states), a few thousand
for the paper's scenes; ``node_limit`` bounds it for larger plans.
"""

from __future__ import annotations

import heapq
import itertools
import time

from planning.problem import Problem
from planning.simulate import legal, simulate
from planning.state import Act, State, apply, initial_state, is_goal, return_cost

EPS = 1e-9


def best_order(
    p: Problem,
    acts: list[Act],
    start: State | None = None,
    node_limit: int = 5000,
    deadline: float | None = None,
) -> list[Act]:
    """The cheapest valid interleaving of ``acts`` that keeps each object's actions in
    order; ``acts`` itself when none is cheaper or the search runs out of nodes or time."""
    start = start or initial_state(p)
    if deadline is not None and time.perf_counter() > deadline:
        return acts
    trace = simulate(p, acts, start)
    if trace is None or len(acts) < 3:
        return acts
    bound = trace.total - EPS
    chains: dict[int, list[int]] = {}
    for k, a in enumerate(acts):
        chains.setdefault(a.obj, []).append(k)
    objs = sorted(chains)
    lengths = tuple(len(chains[o]) for o in objs)
    total = len(acts)
    c_pp = p.c_pp
    tie = itertools.count()
    done0 = (0,) * len(objs)
    best_g = {(done0, start.key): 0.0}
    # entries: (f, tie, g, done, state, order so far, finished)
    heap: list = [(c_pp * total, next(tie), 0.0, done0, start, (), False)]
    popped = 0
    while heap:
        f, _, g, done, s, order, finished = heapq.heappop(heap)
        if f >= bound:
            break
        if finished:
            return [acts[k] for k in order]
        if best_g.get((done, s.key), float("inf")) < g - 1e-12:
            continue
        popped += 1
        if popped > node_limit or (deadline is not None and time.perf_counter() > deadline):
            break
        left = total - len(order) - 1
        for oi, o in enumerate(objs):
            if done[oi] == lengths[oi]:
                continue
            k = chains[o][done[oi]]
            a = acts[k]
            if not legal(p, s, a):
                continue
            s2, c = apply(p, s, a)
            g2 = g + c
            done2 = done[:oi] + (done[oi] + 1,) + done[oi + 1 :]
            key = (done2, s2.key)
            if g2 >= best_g.get(key, float("inf")) - 1e-12:
                continue
            if left == 0:
                if not is_goal(p, s2):
                    continue
                f2 = g2 + return_cost(p, s2)
            else:
                f2 = g2 + c_pp * left
            if f2 >= bound:
                continue
            best_g[key] = g2
            heapq.heappush(heap, (f2, next(tie), g2, done2, s2, order + (k,), left == 0))
    return acts
