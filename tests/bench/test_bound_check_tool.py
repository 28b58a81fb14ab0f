"""``tools.bound_check``: its random scenes are valid tiny scenes, and on them the
buffer-tracking bound is at most the exhaustive optimum under every stacking mode, and
above the plain relaxation on some."""

import pytest

from planning.bound import _dp, _dp_tracked, _events, lower_bound
from planning.problem import compile_problem
from planning.scene import check_scene
from planning.state import initial_state, remaining
from tests.planning.helpers import optimal_costs
from tools.bound_check import random_scene


@pytest.mark.parametrize(("k", "seeds"), [(2, (0, 1)), (3, (1, 2))])
def test_random_scenes_are_valid_and_bounded_below_their_optimum(k, seeds):
    tighter = 0
    for seed in seeds:
        scene = random_scene(seed, "stationary", k)
        assert len(scene.objects) == k and not check_scene(scene)
        assert random_scene(seed, "stationary", k) == scene  # seeded
        for stacking in ("ds", "ss", "ns"):
            p = compile_problem(scene, stacking)
            s = initial_state(p)
            opt = optimal_costs(p)[s.key][1]
            if opt == float("inf"):
                continue
            assert lower_bound(p).value <= opt + 1e-9
            ev = _events(p, s, remaining(p, s))
            tighter += _dp_tracked(ev) > _dp(ev) + 1e-9
    assert tighter >= 1  # the buffer tracking is exercised, not only the heuristic's max


def test_three_object_scenes_include_start_and_goal_stacks():
    scenes = [random_scene(seed, "stationary", 3) for seed in range(30)]
    assert any(o.start.on is not None for sc in scenes for o in sc.objects)
    assert any(o.goal.on is not None for sc in scenes for o in sc.objects)


def test_the_every_state_check_runs_and_finds_nothing_above_the_optimum(monkeypatch, capsys):
    """``--states N``: the shipped bound from sampled reachable states, against their exact
    cost-to-go; on two-object scenes it reports no bound above the optimum."""
    import sys

    from tools import bound_check

    monkeypatch.setattr(
        sys, "argv", ["bound_check", "--objects", "2", "--seeds", "0", "3", "--states", "8"]
    )
    bound_check.main()
    out = capsys.readouterr().out
    assert "0 bounded above the optimum" in out
    assert "ABOVE" not in out
    states = int(out.split("the shipped bound at ")[1].split(" states")[0])
    assert states > 10
