"""The load bound (``planning.bound_load``): exact where the walk is forced, below the
optimum at every reachable state of tiny scenes, and tighter than the DP alone where
objects must travel far for free in its other branch."""

import numpy as np
import pytest

from planning.bound import _dp_tracked, _events, lower_bound
from planning.bound_load import LoadBound, carry_table
from planning.problem import compile_problem
from planning.state import initial_state, remaining
from tests.planning.helpers import obj, optimal_costs, sampled_states, tiny_scene
from tools.bound_check import random_scene


def _load(scene, others: int = 0, stacking: str = "ds") -> float:
    p = compile_problem(scene, stacking)
    s = initial_state(p)
    rem = remaining(p, s)
    ev = _events(p, s, rem)
    return LoadBound(p, s, rem, ev.never_carried).travel(others)


def test_carry_table_counts_the_objects_no_stack_can_carry_together():
    # 0 may ride with 1, nothing else rides together
    together = np.zeros((3, 3), dtype=bool)
    together[0, 1] = together[1, 0] = True
    best = carry_table(together)
    assert best[0b011] == 1  # 0 and 1: one hop can carry both
    assert best[0b101] == 2 and best[0b110] == 2
    assert best[0b111] == 2  # {0, 2} or {1, 2}


def test_one_object_on_a_line_is_priced_exactly():
    """Home at the middle of an 11-cell row, an apple from one end to the other: the
    arm walks 5 + 10 + 5 cells, and every line across the row is crossed twice."""
    scene = tiny_scene([obj("apple", "apple", (0, 0), (0, 10))], grid=(1, 11))
    assert _load(scene) == pytest.approx(20.0)


def test_a_triangle_walk_is_priced_exactly_in_the_plane():
    """Home, start and goal in general position: the only walk is the triangle, and the
    Crofton integral of its projections is its perimeter (closed form, no quadrature)."""
    scene = tiny_scene([obj("apple", "apple", (0, 0), (6, 1))], grid=(7, 9))
    home = np.array([3.0, 4.0])
    a, b = np.array([0.0, 0.0]), np.array([6.0, 1.0])
    perimeter = np.linalg.norm(home - a) + np.linalg.norm(b - a) + np.linalg.norm(home - b)
    assert _load(scene) == pytest.approx(perimeter, rel=1e-9)


def test_two_objects_that_cannot_ride_together_take_two_trips():
    """A bowl and a fork from the left end of a 21-cell row to the right end, home in the
    middle: without riding, every line between them is crossed by two loaded hops each
    way round the trip (4 crossings over 18 cells, 2 over the two end cells: 76 cells);
    with the fork outside the direct branch it may ride in the bowl: one trip (40)."""
    pair = [obj("bowl", "bowl", (0, 0), (0, 20)), obj("fork", "fork", (0, 1), (0, 19))]
    scene = tiny_scene(pair, grid=(1, 21))
    assert _load(scene, others=0) == pytest.approx(76.0)
    assert _load(scene, others=0b10) == pytest.approx(40.0)
    assert _load(scene, others=0b10, stacking="ns") == pytest.approx(76.0)


@pytest.mark.parametrize(("seed", "mode"), [(2, "mobile"), (13, "mobile"), (6, "stationary")])
def test_tighter_than_the_dp_and_still_below_the_optimum(seed, mode):
    """Random tiny scenes where the DP lets an object travel free in its other branch:
    the load bound lifts the bound (to the optimum itself on the first two)."""
    p = compile_problem(random_scene(seed, mode, 3), "ds")
    s = initial_state(p)
    rem = remaining(p, s)
    opt = optimal_costs(p)[s.key][1]
    b = lower_bound(p)
    dp_only = max(b.heuristic, p.c_pp * len(rem) + p.nu * _dp_tracked(_events(p, s, rem)))
    assert dp_only + 0.05 < b.value <= opt + 1e-9


@pytest.mark.parametrize("mode", ["stationary", "mobile"])
def test_below_the_optimum_at_every_reachable_state(mode):
    """Not only the start: from every state of a few tiny scenes (any arm position, any
    stack), under each stacking mode, the bound stays at or below the exact cost-to-go,
    and it is strictly tighter than the DP alone somewhere."""
    tighter = checked = 0
    scenes = [(seed, random_scene(seed, mode, 3)) for seed in (7, 13)]
    for p, s, opt in sampled_states(scenes, per=40):
        rem = remaining(p, s)
        b = lower_bound(p, start=s)
        assert b.value <= opt + 1e-9, (p.scene.name, p.stacking, s.key, b, opt)
        dp_only = p.c_pp * len(rem) + p.nu * _dp_tracked(_events(p, s, rem))
        tighter += b.value > max(dp_only, b.heuristic) + 1e-9
        checked += 1
    assert checked > 100 and tighter > 0
