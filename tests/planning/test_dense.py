"""The parking search finds first plans in dense scenes the greedy gives up on."""

import numpy as np

from planning import plan
from planning.api import to_actions
from planning.dense import park_search, parking_cells
from planning.expansion import FreeSpace
from planning.greedy import greedy_complete
from planning.problem import compile_problem
from planning.state import initial_state
from planning.validate import replay
from tests.planning.helpers import obj, tiny_scene

# the authors' phi = 0.5, n = 5 scene 29: five 31-cell squares, none may stand on another
DENSE = [
    ("banana-0", "banana", (16, 53), (45, 81)),
    ("banana-1", "banana", (72, 41), (29, 19)),
    ("mug-2", "mug", (56, 77), (77, 61)),
    ("pear-3", "pear", (38, 22), (67, 24)),
    ("banana-4", "banana", (20, 84), (26, 50)),
]


def dense_scene():
    objs = [obj(i, c, s, g, size=(31, 31)) for i, c, s, g in DENSE]
    return tiny_scene(objs, grid=(100, 100), name="dense-n5-29")


def test_greedy_is_stuck_and_parking_search_solves_it():
    scene = dense_scene()
    p = compile_problem(scene, "ds")
    s0 = initial_state(p)
    assert greedy_complete(p, s0, np.random.default_rng(0)) is None
    acts = park_search(p, s0, max_expansions=200)
    assert acts is not None
    # the independent validator accepts it
    assert replay(scene, to_actions(p, acts), stacking="ds").cost > 0


def test_parking_cells_are_free_and_distinct():
    p = compile_problem(dense_scene(), "ds")
    fs = FreeSpace(p, initial_state(p))
    for b in range(p.n):
        cells = parking_cells(p, fs, b)
        assert cells and len(cells) == len(set(cells))
        assert all(fs.mask(b)[c] for c in cells)


def test_planner_solves_the_dense_scene_on_a_small_budget():
    r = plan(dense_scene(), "strap+ds", budget=3, seed=0)
    assert r.solved, r.message


def test_node_cap_is_respected():
    p = compile_problem(dense_scene(), "ds")
    assert park_search(p, initial_state(p), max_expansions=1) is None
