"""Which assignments of the interchangeable groups are worth planning, best first.

Every assignment is a complete, fixed-goal problem (:func:`planning.interchange.relabel`);
planning all of them is too dear, so they are ranked by cheap estimates and the
planner (``planning.api.plan``) plans the first few. The estimate is the cost of the
greedy completion (a real plan, so an upper bound on that assignment's optimum), ties
and greedy failures broken by the admissible heuristic ``h(s0)``. With many assignments
only the best :data:`GREEDY_RANKED` by ``h(s0)`` are given to the greedy; beyond
:data:`MAX_ENUMERATED` assignments none are enumerated and the candidates are the
identity and the per-group Hungarian assignment (nearest start to goal,
``scipy.optimize.linear_sum_assignment``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from planning.catalogue import Catalogue
from planning.greedy import greedy_complete
from planning.heuristic import Heuristic
from planning.interchange import Assignment, assignments, count_assignments, identity, relabel
from planning.problem import Problem, compile_problem
from planning.scene import Scene, resolve_positions
from planning.simulate import simulate_valid
from planning.state import initial_state

MAX_ENUMERATED = 5040  # 7!: every assignment gets h(s0) (a few ms each)
GREEDY_RANKED = 24  # how many of them (best h first) get a greedy completion


@dataclass(frozen=True)
class Candidate:
    """One assignment with its estimates: ``greedy`` (a plan's cost, inf when the greedy
    got stuck) and ``h`` (a lower bound)."""

    sigma: Assignment
    greedy: float
    h: float

    @property
    def key(self) -> tuple[float, float]:
        return (self.greedy, self.h)


def relabel_problem(p: Problem, sigma: Assignment) -> Problem:
    """``p`` with the goals of ``sigma`` (the start, sizes and rules stay), without
    compiling the scene again."""
    scene = relabel(p.scene, sigma)
    idx = {oid: i for i, oid in enumerate(scene.ids)}
    gp = resolve_positions(scene, "goal")
    return replace(
        p,
        scene=scene,
        goal_below=tuple(idx[o.goal.on] if o.goal.on else -1 for o in scene.objects),
        goal_pos=tuple(
            (o.goal.at[0], o.goal.at[1]) if o.goal.on is None and o.goal.at else None
            for o in scene.objects
        ),
        final_pos=tuple((gp[o][0], gp[o][1]) for o in scene.ids),
    )


def hungarian(p: Problem) -> Assignment:
    """Per group, the assignment of objects to slots that minimises the summed distance
    from each object's start cell to its slot's final cell (as written)."""
    from scipy.optimize import linear_sum_assignment  # only here: import planning stays light

    scene = p.scene
    idx = {oid: i for i, oid in enumerate(scene.ids)}
    sigma = identity(scene)
    for group in scene.interchangeable:
        cost = np.array(
            [[p.d(p.start_pos[idx[o]], p.final_pos[idx[s]]) for o in group] for s in group]
        )
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols):
            sigma[group[r]] = group[c]
    return sigma


def _estimate(p: Problem, sigma: Assignment, h: float | None = None) -> Candidate:
    q = relabel_problem(p, sigma)
    s0 = initial_state(q)
    if h is None:
        h = Heuristic(q)(s0)
    acts = greedy_complete(q, s0, np.random.default_rng(0))
    greedy = simulate_valid(q, acts).total if acts is not None else math.inf
    return Candidate(sigma, greedy, h)


def rank_assignments(
    scene: Scene,
    stacking: str = "ds",
    catalogue: Catalogue | None = None,
    problem: Problem | None = None,
) -> list[Candidate]:
    """Candidate assignments of ``scene``'s groups, best estimate first (deterministic:
    ties keep the enumeration order, identity first)."""
    p = problem or compile_problem(scene, stacking, catalogue)
    if count_assignments(scene) > MAX_ENUMERATED:
        sigmas = [identity(scene), hungarian(p)]
        if sigmas[1] == sigmas[0]:
            sigmas.pop()
        return sorted((_estimate(p, s) for s in sigmas), key=lambda c: c.key)
    scored = []
    for sigma in assignments(scene):
        q = relabel_problem(p, sigma)
        scored.append((Heuristic(q)(initial_state(q)), sigma))
    best = sorted(range(len(scored)), key=lambda k: scored[k][0])[:GREEDY_RANKED]
    hung = hungarian(p)
    chosen = [scored[k] for k in sorted(best)]
    if all(s != hung for _, s in chosen):
        chosen.append((-1.0, hung))
    cands = [_estimate(p, s, h if h >= 0 else None) for h, s in chosen]
    return sorted(cands, key=lambda c: c.key)
