"""Buffer insertion: give an object one more stop, then find the best order again.

A plan's set of actions fixes what the arm must do; reordering (local or exact,
:mod:`planning.order`) and carry insertion (:mod:`planning.carry`) can only
rearrange or merge those. Some cheaper plans need an action the plan does not
have: a box moved early to a spot where it can collect a bowl and then a mug on
its way to its goal, or an apple parked by the edge the base passes anyway.

:func:`insertion_candidates` puts one extra action of object ``o`` before
action ``k``, for every ``k`` and every object that is moved again later: a
move to a table cell free from ``k`` until ``o``'s next action (the few cells
cheapest by the legs they change), or a stack on any base ``o`` may stand on.
:func:`improve_by_inserting` replays them all, takes the cheapest few (an extra
action alone nearly always costs more), and keeps the first whose best order
(:func:`planning.order.best_order`) is strictly cheaper than the plan.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from planning.expansion import FreeSpace, _cells
from planning.order import best_order
from planning.problem import Problem
from planning.simulate import Trace, place_of, simulate, simulate_valid, suffix_cost
from planning.state import Act, State, initial_state

EPS = 1e-9


def insertion_candidates(
    p: Problem, acts: list[Act], trace: Trace, cells_per_slot: int = 2
) -> Iterator[tuple[int, list[Act]]]:
    """``(k, plan)``: plans with one extra action of some object ``o`` before action
    ``k``, where ``o`` acts again later (so the extra stop is a buffer, left again).
    A generator: a caller with a deadline may stop it between any two plans."""
    states = trace.states
    built: dict[int, FreeSpace] = {}

    def free_at(t: int) -> FreeSpace:
        """State ``t``'s free space, built on first use (masks lazily, per object): a
        caller that stops the generator early pays only for the states it reached."""
        fs = built.get(t)
        if fs is None:
            fs = built[t] = FreeSpace(p, states[t])
        return fs

    cells = _cells(p.grid)
    for k in range(len(acts)):
        nxt = acts[k]
        for o in range(p.n):
            if nxt.obj == o or (k > 0 and acts[k - 1].obj == o):
                continue  # next to one of o's own actions the extra stop would merge away
            i = next((t for t in range(k + 1, len(acts)) if acts[t].obj == o), None)
            if i is None:
                continue
            mask = free_at(k).mask(o).copy()
            for t in range(k + 1, i + 1):
                mask &= free_at(t).mask(o)
                if not mask.any():
                    break
            if mask.any():
                at = cells[np.flatnonzero(mask.ravel())]
                # the legs that change with the cell q: o's pick -> q, q -> the next pick,
                # and at o's next action: the arm -> q, q -> that action's place
                score = (
                    p.metric.d_many(states[k].pos[o], at)
                    + p.metric.d_many(states[k].pos[nxt.obj], at)
                    + p.metric.d_many(states[i].arm, at)
                    + p.metric.d_many(place_of(states, acts, i), at)
                )
                m = min(cells_per_slot, score.size)
                for c in np.argpartition(score, m - 1)[:m]:
                    yield (
                        k,
                        acts[:k] + [Act("move", o, to=(int(at[c, 0]), int(at[c, 1])))] + acts[k:],
                    )
            if p.stacking != "ns":
                for j in np.flatnonzero(p.can_stack[o]):
                    yield k, acts[:k] + [Act("stack", o, on=int(j))] + acts[k:]


def improve_by_inserting(
    p: Problem,
    acts: list[Act],
    start: State | None = None,
    deadline: float | None = None,
    keep: int = 12,
    max_rounds: int = 6,
    order_nodes: int = 3000,
) -> list[Act]:
    """Hill-climb on buffer insertion: per round, order the cheapest ``keep`` valid
    insertions exactly and take the first that beats the plan; stop when none does."""
    start = start or initial_state(p)
    if deadline is not None and time.perf_counter() > deadline:
        return acts
    trace = simulate(p, acts, start)
    if trace is None:
        return acts
    best = trace.total
    for _ in range(max_rounds):
        scored: list[tuple[float, int, list[Act]]] = []
        worst = float("inf")
        for n, (k, cand) in enumerate(insertion_candidates(p, acts, trace)):
            if deadline is not None and n % 16 == 0 and time.perf_counter() > deadline:
                return acts
            c = suffix_cost(p, trace, cand, k, bound=worst)
            if c is None:
                continue
            scored.append((c, n, cand))
            if len(scored) > 4 * keep:  # keep the cheapest; the bound skips costlier replays
                scored.sort(key=lambda x: (x[0], x[1]))
                del scored[keep:]
                worst = scored[-1][0] + EPS
        scored.sort(key=lambda x: (x[0], x[1]))
        found = False
        for _, _, cand in scored[:keep]:
            if deadline is not None and time.perf_counter() > deadline:
                return acts
            ordered = best_order(p, cand, start, node_limit=order_nodes, deadline=deadline)
            t = simulate_valid(p, ordered, start)
            if t.total < best - EPS:
                acts, trace, best, found = ordered, t, t.total, True
                break
        if not found:
            break
    return acts
