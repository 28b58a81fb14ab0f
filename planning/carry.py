"""Carry insertion: a plan-level neighbourhood that builds dynamic buffers on purpose.

The greedy completions that feed the search rarely stack an object on another
just so that it rides along; the authors' best mobile plans do it all the
time. This move takes one action of object ``i`` (going to ``X``), and
instead stacks ``i`` on an object ``j`` somewhere before one of ``j``'s moves,
then puts ``i`` at ``X`` somewhere after it: ``i`` travels with ``j`` for free.
Repeated, it builds chains (``i`` on ``j`` on ``l``) and relays (``i`` on ``j``,
then on ``l``). Every candidate is replayed exactly from the first action it
changes and kept only when the whole plan gets strictly cheaper, so the move
can never break a plan.
"""

from __future__ import annotations

import time

from planning.problem import Problem
from planning.simulate import Trace, simulate, simulate_valid, suffix_cost
from planning.state import Act, State, initial_state

EPS = 1e-9


def carry_candidates(
    p: Problem, acts: list[Act], m: int, j: int, before: int | None = None, after: int | None = None
) -> list[tuple[int, list[Act]]]:
    """Plans in which object ``i = acts[m].obj`` rides on ``j`` instead of making the
    action ``acts[m]``: ``stack i on j`` goes up to ``before`` slots ahead of a move of
    ``j``, and an action of ``i`` up to ``after`` slots after that move (``None``:
    anywhere; narrow windows missed most of the gains on the authors' mobile scenes).

    Two variants: *detour* re-inserts ``acts[m]`` itself (``i``'s later actions
    stay); *deliver* drops all of ``i``'s actions from ``m`` on and re-inserts only
    its last one (the ride replaces ``i``'s whole remaining route). Each candidate
    comes with the index of its first change."""
    i = acts[m].obj
    prev_i = max((t for t in range(m) if acts[t].obj == i), default=-1)
    later = [t for t in range(m + 1, len(acts)) if acts[t].obj == i]
    variants = [(acts[m], acts[:m] + acts[m + 1 :])]
    if later:
        variants.append((acts[later[-1]], [b for t, b in enumerate(acts) if t < m or b.obj != i]))
    before = len(acts) if before is None else before
    after = len(acts) if after is None else after
    ride = Act("stack", i, on=j)
    out: list[tuple[int, list[Act]]] = []
    for a, rest in variants:
        for k, b in enumerate(rest):
            if b.obj != j:
                continue
            for t in range(max(prev_i + 1, k - before + 1), k + 1):
                with_ride = rest[:t] + [ride] + rest[t:]
                kk = k + 1  # j's move, shifted by the inserted stack
                for u in range(kk + 1, min(len(with_ride), kk + after) + 1):
                    out.append((min(t, m), with_ride[:u] + [a] + with_ride[u:]))
    return out


class _OutOfTime(Exception):
    pass


def _scan(
    p: Problem,
    acts: list[Act],
    trace: Trace,
    deadline: float | None,
    keep: int = 0,
    bound: float = float("inf"),
) -> list[tuple[float, list[Act]]]:
    """The cheapest ``max(1, keep)`` valid carry neighbours of ``acts`` that cost less
    than ``bound``, cheapest first. Raises :class:`_OutOfTime` past the deadline."""
    n_keep = max(1, keep)
    found: list[tuple[float, list[Act]]] = []
    worst = bound
    for m in range(len(acts)):
        i = acts[m].obj
        for j in range(p.n):
            if j == i or not p.can_stack[i, j]:
                continue
            for frm, cand in carry_candidates(p, acts, m, j):
                if deadline is not None and time.perf_counter() > deadline:
                    raise _OutOfTime
                c = suffix_cost(p, trace, cand, frm, bound=worst)
                if c is None:
                    continue
                found.append((c, cand))
                if len(found) > 4 * n_keep:  # trim now and then; the bound tightens
                    found.sort(key=lambda t: t[0])
                    del found[n_keep:]
                    worst = found[-1][0]
    found.sort(key=lambda t: t[0])
    return found[:n_keep]


def improve_by_carrying(
    p: Problem,
    acts: list[Act],
    start: State | None = None,
    deadline: float | None = None,
    max_rounds: int = 8,
    lookahead: int = 0,
) -> list[Act]:
    """Hill-climb with :func:`carry_candidates` over every action and base (best
    improvement per round); stops at a local optimum, the deadline or ``max_rounds``.

    With ``lookahead = K``, a local optimum is not the end: the ``K`` cheapest
    non-improving neighbours are tried as stepping stones, and one is taken if a
    neighbour of it beats the plan (an object relayed from one carrier to another
    often pays only after both rides are in)."""
    if p.stacking != "ds":
        return acts  # a stack that carries may not move: nothing can ride
    start = start or initial_state(p)
    first = simulate(p, acts, start)
    if first is None:
        return acts
    trace, best = first, first.total
    try:
        for _ in range(max_rounds):
            found = _scan(
                p,
                acts,
                trace,
                deadline,
                keep=lookahead,
                bound=float("inf") if lookahead else best - EPS,
            )
            if found and found[0][0] < best - EPS:
                best, acts = found[0][0], found[0][1]
                trace = simulate_valid(p, acts, start)
                continue
            step = None
            for _c, stone in found[:lookahead]:
                t2 = simulate_valid(p, stone, start)
                nxt = _scan(p, stone, t2, deadline, bound=best - EPS)
                if nxt and nxt[0][0] < best - EPS:
                    step = nxt[0]
                    break
            if step is None:
                break
            best, acts = step
            trace = simulate_valid(p, acts, start)
    except _OutOfTime:
        pass
    return acts
