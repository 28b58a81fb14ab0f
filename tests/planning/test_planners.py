"""Every planner returns plans that the independent validator accepts."""

import pytest

from planning import PLANNERS, PlannerError, load_scene, plan, stacking_of
from planning.api import from_actions
from planning.problem import compile_problem
from planning.refine import refine
from planning.simulate import simulate
from planning.validate import validate
from tests.planning.helpers import obj, optimal_costs, tiny_scene

PAPER = "tests/data/paper_phi0.5_g100.100_n5.jsonl"
MOBILE = "tests/data/paper_phi0.2_g101.201_n4.jsonl"


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("spec", [f"{PAPER}#0", f"{PAPER}#7", f"{MOBILE}#3"])
def test_plans_validate(planner, spec):
    scene = load_scene(spec)
    r = plan(scene, planner, time_limit=30, seed=1, budget=40)
    assert r.solved, r.message
    cost = validate(scene, r.plan, stacking=stacking_of(planner))
    assert abs(cost - r.plan.cost) < 1e-9
    if planner.startswith("strap"):
        assert r.history and r.history[-1][1] == pytest.approx(r.plan.cost)


@pytest.mark.parametrize("planner", ["strap+ds", "mcts+ds", "strap"])
def test_seed_and_budget_make_runs_repeatable(planner):
    scene = load_scene(f"{PAPER}#2")
    a = plan(scene, planner, time_limit=60, seed=7, budget=30)
    b = plan(scene, planner, time_limit=60, seed=7, budget=30)
    assert a.plan.actions == b.plan.actions and a.plan.cost == b.plan.cost


def test_strap_ds_comes_within_5_percent_of_the_optimum_of_a_tiny_scene():
    objs = [
        obj("spoon", "spoon", (0, 0), (2, 3)),
        obj("bowl", "bowl", (0, 1), (2, 2)),
        obj("box", "box", (1, 3), (0, 3)),
    ]
    scene = tiny_scene(objs)
    best = optimal_costs(compile_problem(scene, "ds"))
    p = compile_problem(scene, "ds")
    from planning.state import initial_state

    hstar = best[initial_state(p).key][1]
    r = plan(scene, "strap+ds", time_limit=60, seed=0, budget=3000, buffers=12)
    assert hstar - 1e-9 <= r.plan.cost <= hstar * 1.05  # never below the true optimum


def test_refinement_never_costlier_or_invalid():
    scene = load_scene(f"{PAPER}#4")
    for planner in ("mcts", "mcts+ds"):
        raw = plan(scene, planner, time_limit=30, seed=3, budget=500, refine=False)
        p = compile_problem(scene, stacking_of(planner))
        acts = from_actions(p, raw.plan.actions)
        refined = refine(p, acts)
        t = simulate(p, refined)
        assert t is not None and t.total <= raw.plan.cost + 1e-12


def test_unsolvable_scene_reports_no_plan(monkeypatch):
    # two boxes must swap on a table with no room for a buffer, and nothing stacks on a box
    objs = [
        obj("box-a", "box", (1, 1), (1, 4), size=(3, 3)),
        obj("box-b", "box", (1, 4), (1, 1), size=(3, 3)),
    ]
    scene = tiny_scene(objs, grid=(3, 6))
    r = plan(scene, "strap+ds", time_limit=1.0, seed=0)
    # the corridor certificate (planning/feasibility.py) proves it before any search
    assert not r.solved and r.plan is None and r.message.startswith("provably infeasible")
    # without the proof the search itself runs dry and says so
    monkeypatch.setattr("planning.api.infeasibility_reason", lambda p: None)
    r = plan(scene, "strap+ds", time_limit=1.0, seed=0, budget=50)
    assert not r.solved and r.plan is None and "no plan" in r.message


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 0.0, -1.0])
def test_bad_time_limits_are_refused(bad):
    scene = tiny_scene([obj("apple", "apple", (1, 1), (2, 2))])
    with pytest.raises(PlannerError, match="time limit"):
        plan(scene, "strap+ds", time_limit=bad)


def test_already_solved_scene_is_an_empty_plan():
    scene = tiny_scene([obj("apple", "apple", (1, 1), (1, 1))])
    r = plan(scene, "strap+ds", time_limit=1.0)
    assert r.solved and r.plan.actions == [] and r.plan.cost == 0.0


def test_mobile_mode_uses_the_ring_metric():
    scene = load_scene(f"{MOBILE}#0")
    assert scene.mode == "mobile"
    r = plan(scene, "strap+ds", time_limit=30, seed=0, budget=20)
    true_cost = validate(scene, r.plan)
    euclid_cost = validate(scene.with_mode("stationary"), r.plan)
    assert true_cost == pytest.approx(r.plan.cost)
    assert euclid_cost != pytest.approx(true_cost)
