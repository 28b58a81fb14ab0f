"""The heuristic never overestimates: checked against exhaustive search on tiny scenes."""

import pytest

from planning.heuristic import Heuristic
from planning.problem import compile_problem
from tests.planning.helpers import obj, optimal_costs, tiny_scene

SCENES = {
    # spoon and bowl far from their goals, which sit side by side: carrying pays
    "carry": [
        obj("spoon", "spoon", (0, 0), (2, 3)),
        obj("bowl", "bowl", (0, 1), (2, 2)),
        obj("box", "box", (1, 3), (0, 3)),
    ],
    # a swap that needs a buffer, plus a stack goal
    "swap": [
        obj("apple", "apple", (0, 0), (2, 0)),
        obj("pear", "pear", (2, 0), (0, 0)),
        obj("box", "box", (1, 2), (1, 3)),
    ],
    "stack-goal": [
        obj("spoon", "spoon", (0, 0), "mug"),
        obj("mug", "mug", (2, 3), (0, 3)),
        obj("pot", "pot", (1, 1), (2, 1)),
    ],
    "start-stack": [
        obj("fork", "fork", "basket", (2, 3)),
        obj("basket", "basket", (0, 0), (0, 3)),
        obj("cup", "paper-cup", (2, 0), (1, 2)),
    ],
}


@pytest.mark.parametrize("mode", ["stationary", "mobile"])
@pytest.mark.parametrize("stacking", ["ds", "ss", "ns"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_admissible_against_exhaustive_search(name, stacking, mode):
    if stacking == "ns" and name in ("stack-goal", "start-stack"):
        pytest.skip("goal or start stacks need stacking")
    scene = tiny_scene(SCENES[name], mode=mode)
    p = compile_problem(scene, stacking)
    h = Heuristic(p)
    table = optimal_costs(p)
    checked = 0
    for _, (s, hstar) in table.items():
        if hstar == float("inf"):
            continue
        assert h(s) <= hstar + 1e-9, (s, h(s), hstar)
        checked += 1
    assert checked > 100


def test_exact_at_goal_and_informative():
    scene = tiny_scene(SCENES["swap"], mode="stationary")
    p = compile_problem(scene, "ds")
    h = Heuristic(p)
    table = optimal_costs(p)
    ratios = []
    for s, hstar in table.values():
        if hstar == float("inf"):
            continue
        if (
            hstar == 0
            or all(s.below[i] == p.goal_below[i] for i in range(p.n))
            and s.pos == tuple(p.goal_pos[i] for i in range(p.n))
        ):
            assert abs(h(s) - hstar) < 1e-9
        elif hstar > 0:
            ratios.append(h(s) / hstar)
    # a useful heuristic, not a trivial zero
    assert sum(ratios) / len(ratios) > 0.5


def _authors_heuristic(p, s):
    """The paper's h with Euclidean distance (as the authors' code measures it)."""
    import math

    total, n_rem = 0.0, 0
    above = s.above()
    for i in range(p.n):
        if s.below[i] == p.goal_below[i] and (p.goal_below[i] != -1 or s.pos[i] == p.goal_pos[i]):
            continue
        n_rem += 1
        best = math.dist(s.pos[i], p.final_pos[i])
        for j in range(p.n):
            if j != i and p.can_stack[i, j] and above[j] == -1:
                best = min(best, math.dist(s.pos[i], s.pos[j]) + p.c_pp / p.nu)
        total += best
    return p.nu * total + n_rem * p.c_pp


def test_the_exhaustive_check_catches_an_overestimating_heuristic():
    """The same check rejects the authors' heuristic in mobile mode, so it has teeth."""
    # moving inward from an edge costs no base travel on the ring, but Euclid counts it
    objs = [obj("spoon", "spoon", (0, 2), (2, 2)), obj("bowl", "bowl", (4, 0), (4, 4))]
    scene = tiny_scene(objs, grid=(5, 5), mode="mobile")
    p = compile_problem(scene, "ds")
    table = optimal_costs(p)
    over = [
        s
        for s, hstar in table.values()
        if hstar < float("inf") and _authors_heuristic(p, s) > hstar + 1e-9
    ]
    assert over
