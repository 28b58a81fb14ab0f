r"""A lower bound over every assignment of a scene's interchangeable groups.

A bound for one fixed assignment is no bound when the plan may end in another. Every
valid plan for a scene with groups ends in the goal of some assignment ``sigma`` (that
is what the validator accepts), so it is a valid plan for the fixed-goal scene
``relabel(scene, sigma)`` and costs at least ``LB(sigma)``,
:func:`planning.bound.lower_bound` for that scene; hence at least ``min_sigma
LB(sigma)``. The minimum is taken lazily: assignments in increasing order of
``h_sigma(s0) <= LB(sigma)``; once ``h`` of the next one is no smaller than the best
``LB`` so far, no later one can be smaller, and after :data:`MAX_BOUNDED` evaluations
the value is ``min(best LB so far, h of the next)``, below every remaining ``LB``.
Beyond :data:`planning.goal_choice.MAX_ENUMERATED` assignments the bound is ``c_pp *
m``, ``m`` the objects that are off their goal under every assignment (an object outside
the groups whose goal names no group member, or a member that stands on none of its
group's slots' table cells or plain bases): each owns an action (fact 1 of
:mod:`planning.bound`, for every ``sigma``). Tests check it against exhaustive search
over every assignment on tiny scenes, with a goal stack on an interchangeable base.

See docs/architecture.md ("Interchangeable objects").
"""

from __future__ import annotations

from planning.bound import MAX_EXACT, MILP_TIME_LIMIT, Bound, lower_bound
from planning.catalogue import Catalogue
from planning.heuristic import Heuristic
from planning.problem import Problem, compile_problem
from planning.scene import Scene
from planning.state import initial_state

MAX_BOUNDED = 24  # exact bounds computed over assignments; the rest by h(s0)


def bound_over_assignments(
    scene: Scene,
    stacking: str = "ds",
    catalogue: Catalogue | None = None,
    paper_metric: bool = False,
    max_exact: int = MAX_EXACT,
    time_limit: float = MILP_TIME_LIMIT,
    max_bounded: int = MAX_BOUNDED,
) -> Bound:
    """A lower bound on every valid plan of ``scene``, whatever assignment of its
    interchangeable groups the plan ends in (the scene's own bound without groups);
    the proof is the module docstring."""
    from planning.goal_choice import MAX_ENUMERATED, relabel_problem
    from planning.interchange import assignments, count_assignments

    p = compile_problem(scene, stacking, catalogue, paper_metric=paper_metric)
    if not scene.interchangeable:
        return lower_bound(p, max_exact, time_limit)
    if count_assignments(scene) > MAX_ENUMERATED:
        return _count_bound(p)
    probs = [relabel_problem(p, sigma) for sigma in assignments(scene)]
    hs = [Heuristic(q)(initial_state(q)) for q in probs]
    order = sorted(range(len(probs)), key=lambda k: hs[k])
    best: Bound | None = None
    done = 0
    for k in order:
        if best is not None and hs[k] >= best.value:
            break  # LB >= h >= best for this one and every later one
        if done == max_bounded:
            assert best is not None
            value = min(best.value, hs[k])
            return Bound(
                value,
                best.method if value == best.value else "heuristic",
                min(best.heuristic, hs[k]),
                done,
            )
        b = lower_bound(probs[k], max_exact, time_limit)
        done += 1
        if best is None or b.value < best.value:
            best = b
    assert best is not None
    return Bound(best.value, best.method, best.heuristic, done, best.parts)


def _count_bound(p: Problem) -> Bound:
    """``c_pp`` per object off its goal under every assignment (too many to enumerate)."""
    scene = p.scene
    members = {oid for g in scene.interchangeable for oid in g}
    objs = {o.id: o for o in scene.objects}
    must = 0
    for o in scene.objects:
        if o.id in members:
            group = next(g for g in scene.interchangeable if o.id in g)
            fits = False
            for slot in group:
                g = objs[slot].goal
                if g.on is None:
                    fits |= o.start.on is None and o.start.at == g.at
                else:  # a base in a group may be filled by anyone: assume it fits
                    fits |= g.on in members or o.start.on == g.on
            must += not fits
        elif o.goal.on is None:
            must += not (o.start.on is None and o.start.at == o.goal.at)
        elif o.goal.on not in members:
            must += o.start.on != o.goal.on
    return Bound(p.c_pp * must, "count", 0.0, 0)
