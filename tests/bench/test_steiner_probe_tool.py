"""``tools.steiner_probe``: buffer points placed where the walk is shortest, and the probe
never below the two-point relaxation of ``planning.bound`` that it strengthens."""

from pathlib import Path

import pytest

from planning.bound import _dp, _events
from planning.problem import compile_problem
from planning.scene_io import load_scene
from planning.state import initial_state, remaining
from tools.steiner_probe import _walk_length, probe

DATA = Path(__file__).resolve().parents[1] / "data"


def test_a_buffer_point_lands_where_the_walk_is_shortest():
    # on the way: free
    assert _walk_length([(0, 0), ("b", 0), (4, 0)]) == pytest.approx(4.0)
    # visited twice, between two crossing legs: at the crossing
    walk = [(0, 0), ("b", 0), (2, 2), (2, 0), ("b", 0), (0, 2)]
    assert _walk_length(walk) == pytest.approx(2 * 8**0.5 + 2.0, abs=1e-6)
    # visited twice, legs that do not cross: a detour (more than the two legs alone)
    walk = [(0, 0), ("b", 0), (4, 0), (4, 3), ("b", 0), (0, 3)]
    assert _walk_length(walk) > 4.0 + 3.0 + 4.0 + 1e-3


def test_the_probe_is_at_most_the_optimum_where_the_optimum_moves_each_object_once():
    """Two boxes that trade nothing: the best plan moves each once, and the probe, which
    enumerates that plan's walk among its branches, is no more than its cost (exhaustive
    search on the tiny grid)."""
    from tests.planning.helpers import obj, optimal_costs, tiny_scene

    scene = tiny_scene([obj("box-1", "box", (0, 0), (2, 3)), obj("box-2", "box", (0, 3), (2, 0))])
    p = compile_problem(scene, "ds")
    s = initial_state(p)
    optimum = optimal_costs(p)[s.key][1]
    value, (branch, _) = probe(p, s)
    assert value <= optimum + 1e-9
    relaxed = p.c_pp * 2 + p.nu * _dp(_events(p, s, remaining(p, s)))
    assert relaxed <= value


@pytest.mark.parametrize("k", [2, 3])
def test_the_probe_is_never_below_the_relaxation_it_strengthens(k):
    p = compile_problem(load_scene(f"{DATA / 'paper_phi0.5_g100.100_n4.jsonl'}#{k}"), "ds")
    s = initial_state(p)
    rem = remaining(p, s)
    relaxed = p.c_pp * len(rem) + p.nu * _dp(_events(p, s, rem))
    value, (branch, order) = probe(p, s)
    assert value >= relaxed - 1e-9
    assert len(branch) == len(rem) and order
