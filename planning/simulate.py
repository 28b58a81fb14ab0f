"""Fast replay of planner-level action lists (index-based), used inside planners.

:mod:`planning.validate` is the independent checker for finished plans; this
module is the quick one that refinement calls hundreds of times.
"""

from __future__ import annotations

from dataclasses import dataclass

from planning.freespace import fits_among
from planning.problem import Problem
from planning.state import (
    Act,
    State,
    apply,
    extents_of,
    initial_state,
    is_goal,
    may_pick,
    may_stack,
    return_cost,
)


@dataclass
class Trace:
    states: list[State]  # states[0] is the start, states[k+1] after action k
    costs: list[float]  # per action
    total: float  # including the return home


def place_of(states: list[State], acts: list[Act], k: int) -> tuple[int, int]:
    """Where action ``k`` puts its object, ``states[k]`` being the state before it."""
    a = acts[k]
    if a.kind == "move":
        assert a.to is not None
        return a.to
    assert a.on is not None
    return states[k].pos[a.on]


def legal(p: Problem, s: State, a: Act) -> bool:
    if a.kind == "stack":
        return a.on is not None and may_stack(p, s, a.obj, a.on, s.above())
    # dynamic stacking may pick anything: no need for the ``above`` list then
    if a.to is None or (p.stacking != "ds" and not may_pick(p, s, a.obj, s.above())):
        return False
    return fits_among(p.grid, s.pos, s.below, extents_of(p, s), a.obj, a.to)


def simulate(
    p: Problem, acts: list[Act], start: State | None = None, require_goal: bool = True
) -> Trace | None:
    """Replay ``acts``; ``None`` when an action is illegal or the goal is not reached."""
    s = start or initial_state(p)
    states, costs = [s], []
    for a in acts:
        if not legal(p, s, a):
            return None
        s, c = apply(p, s, a)
        states.append(s)
        costs.append(c)
    if require_goal and not is_goal(p, s):
        return None
    return Trace(states=states, costs=costs, total=sum(costs) + return_cost(p, s))


def simulate_valid(p: Problem, acts: list[Act], start: State | None = None) -> Trace:
    """:func:`simulate` for a plan the planner built itself, which must replay: a ``None``
    there is a planner bug, raised as such instead of surfacing as an attribute error."""
    t = simulate(p, acts, start)
    if t is None:
        raise RuntimeError(
            f"internal error: a planner's own plan of {len(acts)} actions does not replay"
        )
    return t


def plan_cost(p: Problem, acts: list[Act], start: State | None = None) -> float | None:
    t = simulate(p, acts, start)
    return None if t is None else t.total


def suffix_cost(
    p: Problem, trace: Trace, acts: list[Act], frm: int, bound: float = float("inf")
) -> float | None:
    """Total cost of ``acts`` when its first ``frm`` actions equal the traced plan's;
    ``None`` when it is invalid or (checked first, without the costly legality tests)
    not below ``bound``."""
    head = sum(trace.costs[:frm])
    s = trace.states[frm]
    c = _cost_only(p, s, acts, frm, head)
    if c is None or c >= bound:
        return None
    tail = simulate(p, acts[frm:], trace.states[frm])
    return None if tail is None else head + tail.total


def _cost_only(p: Problem, s: State, acts: list[Act], frm: int, head: float) -> float | None:
    """``head`` plus the cost of ``acts[frm:]`` from ``s`` and the return home, without
    the legality tests and without building states: the same sums in the same order as
    :func:`planning.state.apply`, on mutable lists (the pre-check that refinement runs on
    thousands of candidates, most of them costlier). ``None`` when an action would put
    a stack on itself (only an illegal plan does that; its replay would never end)."""
    pos, below = list(s.pos), list(s.below)
    got = advance_cost(p, pos, below, s.arm, head, acts, frm)
    if got is None:
        return None
    arm, c = got
    return c + p.nu * p.d(arm, p.home)


def advance_cost(
    p: Problem,
    pos: list[tuple[int, int]],
    below: list[int],
    arm: tuple[int, int],
    c: float,
    acts: list[Act],
    frm: int = 0,
    to: int | None = None,
) -> tuple[tuple[int, int], float] | None:
    """The cost-only replay of :func:`_cost_only` over ``acts[frm:to]``, on the caller's
    ``pos`` and ``below`` lists (updated in place): the arm's cell and ``c`` plus the
    actions' costs, added one by one in order (so a replay cut in two sums bit for bit
    what one replay sums), or ``None`` as there."""
    d, nu, c_pp, n = p.d, p.nu, p.c_pp, p.n
    for a in acts[frm:to]:
        i = a.obj
        pick = pos[i]
        on = -1 if a.kind == "move" or a.on is None else a.on
        place = a.to if on == -1 else pos[on]
        if place is None:
            return None  # a move without its cell: not a plan
        k, moved = i, [i]
        while k in below:
            k = below.index(k)
            moved.append(k)
            if len(moved) > n:
                return None
        below[i] = on
        for k in moved:
            pos[k] = place
        c += nu * (d(arm, pick) + d(pick, place)) + c_pp
        arm = place
    return arm, c
