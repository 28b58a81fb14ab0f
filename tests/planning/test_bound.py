"""The lower bound never exceeds the optimum (exhaustive search on tiny scenes) and is
never looser than the heuristic at the start state."""

import random
from dataclasses import replace
from functools import cache

import pytest

from planning.bound import lower_bound
from planning.heuristic import Heuristic
from planning.problem import compile_problem
from planning.scene import check_scene
from planning.state import initial_state
from tests.planning.helpers import obj, optimal_costs, tiny_scene
from tests.planning.test_heuristic import SCENES as HEURISTIC_SCENES

SCENES = {
    **HEURISTIC_SCENES,
    # start stack and goal stack together: the fork starts in the basket, the cup must
    # end in it
    "stacks-both-ends": [
        obj("fork", "fork", "basket", (2, 3)),
        obj("basket", "basket", (0, 0), (0, 3)),
        obj("cup", "paper-cup", (2, 0), "basket"),
    ],
    # a three-cycle of goals: one object must take a buffer
    "cycle": [
        obj("apple", "apple", (0, 0), (0, 2)),
        obj("pear", "pear", (0, 2), (2, 2)),
        obj("banana", "banana", (2, 2), (0, 0)),
    ],
}

CLASSES = ["spoon", "apple", "paper-cup", "bowl", "basket", "box"]


def random_scene(seed: int, mode: str):
    """Three objects of random classes on a 3x3 table, random start and goal cells, and
    maybe a start or goal stack when the classes allow one."""
    rng = random.Random(seed)
    while True:
        cells = [(x, y) for x in range(3) for y in range(3)]
        starts = rng.sample(cells, 3)
        goals = rng.sample(cells, 3)
        classes = [rng.choice(CLASSES) for _ in range(3)]
        names = [f"{c}-{k}" for k, c in enumerate(classes)]
        start, goal = list(starts), list(goals)
        if rng.random() < 0.5:
            start[0] = names[1]
        if rng.random() < 0.5:
            goal[2] = names[1]
        objs = [obj(names[k], classes[k], start[k], goal[k]) for k in range(3)]
        scene = tiny_scene(objs, grid=(3, 3), mode=mode, name=f"random-{seed}")
        if not check_scene(scene):
            return scene


@cache
def solved(name: str, mode: str, stacking: str = "ds"):
    """(problem, optimum from the start) for a named or ``random-SEED`` scene."""
    if name.startswith("random-"):
        scene = random_scene(int(name.split("-")[1]), mode)
    else:
        scene = tiny_scene(SCENES[name], mode=mode)
    p = compile_problem(scene, stacking)
    return p, optimal_costs(p)[initial_state(p).key][1]


CASES = sorted(SCENES) + [f"random-{k}" for k in range(3)]


@pytest.mark.parametrize("mode", ["stationary", "mobile"])
@pytest.mark.parametrize("name", CASES)
def test_bound_below_the_optimum_and_above_the_heuristic(name, mode):
    p, opt = solved(name, mode)
    if opt == float("inf"):
        pytest.skip("no plan exists")
    h = Heuristic(p)(initial_state(p))
    exact = lower_bound(p)
    relaxed = lower_bound(p, max_exact=0)  # the assignment MILP, as for large scenes
    assert exact.method in ("dp", "heuristic", "goal")
    assert relaxed.method in ("assignment", "heuristic")
    for b in (exact, relaxed):
        assert h - 1e-9 <= b.value <= opt + 1e-9, (b, opt, h)
        assert b.heuristic == pytest.approx(h)
    assert relaxed.value <= exact.value + 1e-9  # the cycle cover relaxes the DP


def test_the_stacking_scene_is_one_where_stacking_beats_every_flat_plan():
    """The "carry" scene is the one the tests rely on for that: DS's optimum is below NS's."""
    _, ds = solved("carry", "stationary", "ds")
    _, ns = solved("carry", "stationary", "ns")
    assert ds < ns - 1e-6


@pytest.mark.parametrize("name", ["swap", "cycle", "stacks-both-ends"])
def test_much_tighter_than_the_heuristic(name):
    """The point of the bound: it closes a good part of the heuristic's gap."""
    p, opt = solved(name, "stationary")
    b = lower_bound(p)
    assert b.method == "dp"
    assert b.value - b.heuristic >= 0.3 * (opt - b.heuristic)


def test_a_swap_costs_a_buffer_action():
    """Two objects trading cells: one must take two actions (the precedence facts)."""
    p, _ = solved("swap", "stationary")
    # with a huge pick-and-place cost the bound must count four actions, not three
    assert lower_bound(replace(p, c_pp=10.0)).value >= 4 * 10.0


def test_goal_state_bound_is_the_return_home():
    scene = tiny_scene([obj("apple", "apple", (0, 0), (0, 0))])
    p = compile_problem(scene, "ds")
    b = lower_bound(p)
    assert b.method == "goal" and b.value == pytest.approx(p.nu * p.d(p.home, p.home))


@pytest.mark.parametrize(("name", "stacking"), [("swap", "ns"), ("stacks-both-ends", "ss")])
def test_bound_below_the_optimum_without_dynamic_stacking(name, stacking):
    """Under SS and NS nothing is ever carried, and the bound uses that: still valid."""
    p, opt = solved(name, "stationary", stacking)
    b = lower_bound(p)
    assert Heuristic(p)(initial_state(p)) - 1e-9 <= b.value <= opt + 1e-9


@pytest.mark.parametrize(
    ("name", "mode", "stacking"),
    [
        ("start-stack", "stationary", "ss"),
        ("random-2", "stationary", "ds"),
        ("random-1", "mobile", "ns"),
    ],
)
def test_pricing_a_buffered_objects_two_legs_tightens_the_bound_and_stays_below_the_optimum(
    name, mode, stacking
):
    """Scenes where an object that is never carried must be put aside and fetched again:
    the DP that tracks one such object's buffer (``_dp_tracked``) is above the one with
    point events only, and still no more than the optimum (exhaustive search)."""
    from planning.bound import _dp, _dp_tracked, _events
    from planning.state import remaining

    p, opt = solved(name, mode, stacking)
    s = initial_state(p)
    ev = _events(p, s, remaining(p, s))
    n = len(remaining(p, s))
    plain = p.c_pp * n + p.nu * _dp(ev)
    tracked = p.c_pp * n + p.nu * _dp_tracked(ev)
    assert plain + 1e-6 < tracked <= opt + 1e-9
    # the shipped bound adds the load bound (tests/planning/test_bound_load.py) on top
    assert max(tracked, Heuristic(p)(s)) - 1e-9 <= lower_bound(p).value <= opt + 1e-9


def test_a_buffers_legs_are_priced_by_the_best_pairing_of_their_ends():
    """``_buffer_extra``: with the buffer's four walk ends (p, e, x, F) the legs are at least
    the best of the three pairings through one point, less the point events' own travel."""
    import numpy as np

    from planning.bound import _buffer_extra, _Events

    # one object, p at 1, F at 2 (x = 0 is the arm's start); a line: 0 --1-- 1 --3-- 2
    pos = np.array([0.0, 1.0, 4.0])
    dist = np.abs(pos[:, None] - pos[None, :])
    ev = _Events([(0, 0), (1, 0), (4, 0)], dist, dist[0], [True], [0.0], [[]], [True], 0.2)
    x = _buffer_extra(ev, 0)
    assert np.all(x >= 0.0)
    # e = x = the arm's start (0): the point events travel d(p,0) + d(0,F) = 5, the legs
    # through one buffer at least d(p,F) + d(0,0) = 3 or d(p,0) + d(0,F) = 5: nothing more
    assert x[0, 0] == pytest.approx(0.0)
    # e = p, x = F (the arm works beside p, then beside F): the events travel 0 + 0, the
    # legs d(p,F) + d(p,F) = 6
    assert x[2, 1] == pytest.approx(6.0)
