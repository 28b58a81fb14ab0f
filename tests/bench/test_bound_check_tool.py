"""``tools.bound_check``: its random scenes are valid tiny scenes, and on one of them the
buffer-tracking bound is at most the exhaustive optimum under every stacking mode."""

import pytest

from planning.bound import lower_bound
from planning.problem import compile_problem
from planning.scene import check_scene
from planning.state import initial_state
from tests.planning.helpers import optimal_costs
from tools.bound_check import random_scene


@pytest.mark.parametrize("k", [2, 3])
def test_random_scenes_are_valid_and_bounded_below_their_optimum(k):
    for seed in range(2):
        scene = random_scene(seed, "stationary", k)
        assert len(scene.objects) == k and not check_scene(scene)
        assert random_scene(seed, "stationary", k) == scene  # seeded
        for stacking in ("ds", "ns"):
            p = compile_problem(scene, stacking)
            opt = optimal_costs(p)[initial_state(p).key][1]
            if opt < float("inf"):
                assert lower_bound(p).value <= opt + 1e-9
