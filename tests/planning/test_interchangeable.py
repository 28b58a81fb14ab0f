"""Interchangeable objects: the scene field and its faults, the validator accepting any
assignment, the planner choosing one, and the lower bound over all of them (against
exhaustive search on tiny scenes)."""

import json
from dataclasses import replace
from functools import cache

import pytest

from dbrp_console.cli import main
from planning import plan
from planning.bound import lower_bound
from planning.bound_groups import bound_over_assignments
from planning.goal_choice import rank_assignments, relabel_problem
from planning.interchange import (
    assignments,
    count_assignments,
    duplicate_groups,
    reached_assignment,
    relabel,
)
from planning.plan import Action
from planning.problem import compile_problem
from planning.scene import SceneError, check_scene, resolve_positions
from planning.scene_io import load_scene, save_scene, scene_from_dict, scene_to_dict
from planning.state import initial_state
from planning.validate import PlanError, replay
from tests.planning.helpers import obj, optimal_costs, tiny_scene

SCENES = {
    # the apples start in each other's goals: a buffer as written, nothing to do swapped
    "swap": [
        obj("apple-1", "apple", (0, 0), (1, 3)),
        obj("apple-2", "apple", (1, 3), (0, 0)),
    ],
    # apple-1 must cross the table as written; swapped, each moves one cell
    "cross": [
        obj("apple-1", "apple", (0, 0), (1, 2)),
        obj("apple-2", "apple", (1, 3), (0, 1)),
        obj("pear", "pear", (0, 3), (1, 0)),
    ],
    # the fork's goal is on bowl-1, whose slot bowl-2 (already there) may fill
    "stack-on-member": [
        obj("bowl-1", "bowl", (0, 0), (1, 3)),
        obj("bowl-2", "bowl", (1, 3), (0, 0)),
        obj("fork", "fork", (0, 2), "bowl-1"),
    ],
    # interchangeable children: apple-2 already stands in the basket where apple-1 belongs
    "stacked-members": [
        obj("basket", "basket", (0, 0), (0, 0)),
        obj("apple-1", "apple", (1, 2), "basket"),
        obj("apple-2", "apple", "basket", (1, 0)),
    ],
}
GROUPS = {
    "swap": (("apple-1", "apple-2"),),
    "cross": (("apple-1", "apple-2"),),
    "stack-on-member": (("bowl-1", "bowl-2"),),
    "stacked-members": (("apple-1", "apple-2"),),
}


def scene_of(name: str, mode: str = "stationary", grouped: bool = True):
    sc = tiny_scene(SCENES[name], grid=(2, 4), mode=mode, name=name)
    return replace(sc, interchangeable=GROUPS[name]) if grouped else sc


@cache
def optimum(name: str, mode: str) -> tuple[float, float]:
    """(optimum as written, optimum over every assignment) by exhaustive search."""
    sc = scene_of(name, mode)
    fixed = []
    for sigma in assignments(sc):
        p = compile_problem(relabel(sc, sigma), "ds")
        fixed.append(optimal_costs(p)[initial_state(p).key][1])
    return fixed[0], min(fixed)  # the identity comes first


# ------------------------------------------------------------------ the scene field


def test_old_files_are_unchanged_and_the_field_round_trips(tmp_path):
    plain = scene_of("swap", grouped=False)
    assert "interchangeable" not in scene_to_dict(plain)
    sc = scene_of("stack-on-member")
    save_scene(sc, tmp_path / "s.scene.json")
    back = load_scene(tmp_path / "s.scene.json")
    assert back.interchangeable == (("bowl-1", "bowl-2"),) and back == sc


@pytest.mark.parametrize(
    ("groups", "says"),
    [
        ([["apple-1", "apple-9"]], "interchangeable[0]: unknown object 'apple-9'"),
        ([["apple-1", "pear"]], "interchangeable[0]: object 'pear' is a pear"),
        ([["apple-1", "apple-2"], ["apple-2", "apple-1"]], "object 'apple-2' is also in [0]"),
        ([["apple-1"]], "a group needs at least two object ids"),
        ([["apple-1", "apple-1"]], "object 'apple-1' is twice in this group"),
        ([["apple-1", 3]], "interchangeable[0]: expected a list of object ids"),
        ({"apple": 1}, "interchangeable: expected a list of groups"),
    ],
)
def test_bad_groups_name_the_file_the_field_and_the_object(groups, says):
    data = scene_to_dict(scene_of("cross", grouped=False))
    data["interchangeable"] = groups
    with pytest.raises(SceneError) as err:
        scene_from_dict(data, source="tasks/cross.scene.json")
    assert str(err.value).startswith("tasks/cross.scene.json: ") and says in str(err.value)


def test_a_turned_duplicate_is_not_interchangeable():
    sc = tiny_scene(
        [obj("fork-1", "fork", (1, 1), (1, 2), (1, 3)), obj("fork-2", "fork", (1, 5), (1, 7))],
        grid=(4, 9),
    )
    sc = replace(sc, interchangeable=(("fork-1", "fork-2"),))
    assert any("footprint (1, 1) cells, 'fork-1' (1, 3)" in m for m in check_scene(sc))
    assert duplicate_groups(sc) == ()  # the console offers only true look-alikes


def test_relabel_moves_goals_and_stacks_with_the_slots():
    sc = scene_of("stack-on-member")
    swapped = relabel(sc, {"bowl-1": "bowl-2", "bowl-2": "bowl-1", "fork": "fork"})
    goals = {o.id: o.goal for o in swapped.objects}
    assert goals["bowl-2"].at == (1, 3) and goals["bowl-1"].at == (0, 0)
    assert goals["fork"].on == "bowl-2"  # on whichever bowl fills bowl-1's slot
    assert swapped.interchangeable == () and not check_scene(swapped)
    assert count_assignments(sc) == 2


# ------------------------------------------------------------------ the validator


def test_validator_accepts_any_assignment_and_names_the_one_reached():
    sc = scene_of("stack-on-member")
    rep = replay(sc, [Action("stack", "fork", on="bowl-2")])
    assert rep.assignment == {"bowl-1": "bowl-2", "bowl-2": "bowl-1", "fork": "fork"}
    with pytest.raises(PlanError, match=r"'bowl-1' should be at \([0-9.]+, [0-9.]+\) m \(cell"):
        replay(replace(sc, interchangeable=()), [Action("stack", "fork", on="bowl-2")])


def test_validator_refuses_a_stack_on_the_wrong_member():
    """Bowls swapped, but the fork on the bowl that fills bowl-2's slot: no assignment."""
    sc = scene_of("stack-on-member")
    with pytest.raises(PlanError, match="nor is any assignment"):
        replay(sc, [Action("stack", "fork", on="bowl-1")])
    # bowls moved back to their own slots, then the fork on bowl-1: the identity
    back = [
        Action("move", "bowl-1", to=(0, 3)),
        Action("move", "bowl-2", to=(0, 0)),
        Action("move", "bowl-1", to=(1, 3)),
        Action("stack", "fork", on="bowl-1"),
    ]
    assert replay(sc, back).assignment == {o: o for o in sc.ids}


def test_reached_assignment_of_stacked_members():
    sc = scene_of("stacked-members")
    bases = {"basket": None, "apple-1": None, "apple-2": "basket"}
    cells = {"basket": (0, 0), "apple-1": (1, 0)}
    sigma = reached_assignment(sc, bases, cells)
    assert sigma == {"basket": "basket", "apple-1": "apple-2", "apple-2": "apple-1"}
    assert reached_assignment(sc, bases, {"basket": (0, 0), "apple-1": (1, 1)}) is None


def test_dbrp_validate_prints_the_assignment(tmp_path, capsys):
    sc = scene_of("stack-on-member")
    save_scene(sc, tmp_path / "s.scene.json")
    (tmp_path / "p.plan.json").write_text(
        json.dumps(
            {
                "format": "dbrp-plan/1",
                "actions": [{"kind": "stack", "object": "fork", "on": "bowl-2"}],
            }
        )
    )
    assert main(["validate", str(tmp_path / "s.scene.json"), str(tmp_path / "p.plan.json")]) == 0
    out = capsys.readouterr().out
    assert "assignment reached: bowl-2 in bowl-1's place, bowl-1 in bowl-2's place" in out


# ------------------------------------------------------------------ the planner


@pytest.mark.parametrize("name", sorted(SCENES))
def test_planner_with_groups_reaches_the_exhaustive_optimum(name):
    fixed, best = optimum(name, "stationary")
    assert best < fixed - 1e-6  # every one of these scenes gains from interchanging
    res = plan(scene_of(name), budget=40, seed=0, time_limit=60)
    assert res.plan is not None
    rep = replay(scene_of(name), res.plan.actions)
    assert rep.cost == pytest.approx(res.plan.cost)
    assert res.plan.cost <= fixed - 1e-6
    assert res.plan.cost == pytest.approx(best, abs=1e-6)
    assert res.plan.stats["assignment"] == {s: o for s, o in rep.assignment.items() if s != o}


def test_planner_without_groups_is_unchanged():
    sc = scene_of("cross", grouped=False)
    a = plan(sc, budget=50, seed=0, time_limit=60)
    assert "assignment" not in a.plan.stats
    grouped = plan(scene_of("cross"), budget=50, seed=0, time_limit=60)
    with pytest.raises(PlanError):  # the grouped plan swaps the apples: invalid as written
        replay(sc, grouped.plan.actions)


def test_ranking_puts_the_cheap_assignment_first():
    sc = scene_of("cross")
    ranked = rank_assignments(sc)
    assert ranked[0].sigma["apple-1"] == "apple-2"  # apple-2 fills apple-1's slot
    assert ranked[0].greedy <= ranked[-1].greedy


def test_relabel_problem_matches_compiling_the_relabelled_scene():
    sc = scene_of("stack-on-member")
    p = compile_problem(sc, "ds")
    for sigma in assignments(sc):
        a, b = relabel_problem(p, sigma), compile_problem(relabel(sc, sigma), "ds")
        assert (a.goal_below, a.goal_pos, a.final_pos) == (b.goal_below, b.goal_pos, b.final_pos)


# ------------------------------------------------------------------ the lower bound


@pytest.mark.parametrize("mode", ["stationary", "mobile"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_bound_over_assignments_is_below_the_optimum_over_assignments(name, mode):
    fixed, best = optimum(name, mode)
    sc = scene_of(name, mode)
    b = bound_over_assignments(sc)
    assert b.value <= best + 1e-9, (b, best)
    # the fixed-goal bound is no bound here: it exceeds the optimum over assignments
    as_written = lower_bound(compile_problem(sc, "ds"))
    assert b.value <= as_written.value + 1e-9
    if name == "swap":
        assert as_written.value > best + 1e-6


def test_bound_with_few_exact_evaluations_stays_below():
    sc = scene_of("cross")
    b = bound_over_assignments(sc, max_bounded=1)
    assert b.value <= optimum("cross", "stationary")[1] + 1e-9 and b.assignments == 1


def test_count_bound_beyond_enumeration(monkeypatch):
    """Too many assignments: ``c_pp`` per object off its goal under every assignment."""
    import planning.goal_choice as gc

    monkeypatch.setattr(gc, "MAX_ENUMERATED", 1)
    sc = scene_of("cross")
    b = bound_over_assignments(sc)
    assert b.method == "count"
    assert b.value == pytest.approx(3 * sc.pick_place_cost)  # none sits on a slot
    assert b.value <= optimum("cross", "stationary")[1]
    res = plan(sc, budget=100, seed=0, time_limit=60)  # identity and Hungarian only
    assert res.plan.stats["assignment"]


def test_goal_positions_of_a_relabelled_stack_follow_their_base():
    sc = scene_of("stack-on-member")
    swapped = relabel(sc, {"bowl-1": "bowl-2", "bowl-2": "bowl-1", "fork": "fork"})
    # bowl-2 fills bowl-1's slot at (1, 3), and the fork ends on it there
    assert resolve_positions(swapped, "goal")["fork"] == (1, 3)


def test_already_there_under_another_assignment_is_an_empty_plan():
    res = plan(scene_of("swap"), budget=20, seed=0, time_limit=60)
    assert res.plan.actions == [] and "apple-1 in apple-2's place" in res.message


def test_benchmark_table_counts_cheaper_same_and_dearer():
    """The report's arithmetic (tools/interchangeable_bench.py), on made-up rows."""
    from tools.interchangeable_bench import Row, Setting, table

    rows = [
        Row("a", 6, 2, 10.0, {2: 9.0}, (1.0, {2: 2.0}), (8.0, 7.0)),
        Row("b", 6, 2, 10.0, {2: 10.0}, (1.0, {2: 2.0}), (8.0, 8.0)),
        Row("c", 6, 2, 10.0, {2: 10.5}, (1.0, {2: 2.0}), (8.0, 8.0)),
    ]
    lines, dearer = table("t", Setting("t", 50, True, True), rows)
    assert "| 10.000 | **9.833** | -1.7% | -10.0% | 1 / 1 / 1 | 1.0 / 2.0 |" in lines[0]
    assert "| 8.000 | **7.667** | -4.2% |" in lines[1]
    assert dearer == ["t: c 10.000 -> 10.500"]
