"""The validator reports wasted actions (no-ops, mergeable moves) as warnings."""

import json

from dbrp_console.cli import main
from planning.plan import Action, Plan, plan_to_dict
from planning.validate import replay
from tests.planning.helpers import obj, tiny_scene


def scene():
    return tiny_scene(
        [
            obj("apple", "apple", (0, 0), (2, 3)),
            obj("pear", "pear", (2, 0), (0, 1)),
            obj("bowl", "bowl", (1, 2), (1, 3)),
        ]
    )


GOOD = [
    Action("move", "apple", to=(2, 3)),
    Action("move", "pear", to=(0, 1)),
    Action("move", "bowl", to=(1, 3)),
]


def test_a_good_plan_has_no_warnings():
    assert replay(scene(), GOOD, check_waste=True).warnings == []


def test_a_no_op_is_a_warning_with_its_index():
    acts = GOOD[:1] + [Action("move", "apple", to=(2, 3))] + GOOD[1:]
    rep = replay(scene(), acts, check_waste=True)
    assert [w.step for w in rep.warnings] == [1]
    assert "no-op" in rep.warnings[0].message and "'apple'" in rep.warnings[0].message


def test_two_moves_with_nothing_depending_in_between_are_mergeable():
    acts = [Action("move", "apple", to=(1, 0))] + GOOD[1:] + GOOD[:1]
    rep = replay(scene(), acts, check_waste=True)
    assert [w.step for w in rep.warnings] == [0]
    assert "moves again at action 4" in rep.warnings[0].message


def test_a_buffer_that_something_depends_on_is_not_wasted():
    """apple -> (1,0), pear into apple's old cell, apple to its goal: the pear needed
    the apple gone from (0,0), so the first apple move is not mergeable."""
    s = tiny_scene(
        [
            obj("apple", "apple", (0, 0), (2, 0)),
            obj("pear", "pear", (2, 0), (0, 0)),
        ]
    )
    acts = [
        Action("move", "apple", to=(1, 0)),
        Action("move", "pear", to=(0, 0)),
        Action("move", "apple", to=(2, 0)),
    ]
    assert replay(s, acts, check_waste=True).warnings == []


def test_a_move_of_its_base_in_between_keeps_it():
    """The spoon rides in the bowl between its two actions: not a mergeable pair."""
    s = tiny_scene(
        [
            obj("spoon", "spoon", (0, 0), (2, 3)),
            obj("bowl", "bowl", (0, 1), (2, 2)),
        ]
    )
    acts = [
        Action("stack", "spoon", on="bowl"),
        Action("move", "bowl", to=(2, 2)),
        Action("move", "spoon", to=(2, 3)),
    ]
    assert replay(s, acts, check_waste=True).warnings == []


def test_dbrp_validate_prints_the_warning_and_exits_0(tmp_path, capsys):
    sc = scene()
    scene_file = tmp_path / "s.scene.json"
    from planning.scene_io import save_scene

    save_scene(sc, scene_file)
    acts = GOOD[:1] + [Action("move", "apple", to=(2, 3))] + GOOD[1:]
    pl = Plan(scene=sc.name, mode=sc.mode, actions=acts, cost=0.0, planner="strap+ds")
    plan_file = tmp_path / "p.plan.json"
    plan_file.write_text(json.dumps(plan_to_dict(pl, sc)))
    assert main(["validate", str(scene_file), str(plan_file)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("valid:") and "warning: action 2: no-op" in out


def test_prune_removes_every_wasted_action_and_keeps_the_plan_valid():
    from planning.prune import prune_wasted

    s = scene()
    # a merge (apple's first move) and a no-op (bowl put back), then the good plan's moves
    acts = (
        [Action("move", "apple", to=(1, 0)), Action("move", "bowl", to=(1, 2))]
        + GOOD[1:]
        + GOOD[:1]
    )
    before = replay(s, acts, check_waste=True)
    assert len(before.warnings) == 2
    pruned, removed = prune_wasted(s, acts)
    after = replay(s, pruned, check_waste=True)
    assert removed == 2 and after.warnings == [] and after.cost < before.cost
    assert sorted(pruned, key=lambda a: a.object) == sorted(GOOD, key=lambda a: a.object)
    # a plan with nothing wasted comes back as it was
    assert prune_wasted(s, GOOD) == (GOOD, 0)
    # and the cap on rounds is honoured
    assert prune_wasted(s, acts, max_rounds=1)[1] == 1


def test_planning_returns_plans_without_wasted_actions():
    import planning

    s = scene()
    res = planning.plan(s, seed=0, budget=200, time_limit=60.0)
    assert res.plan is not None and "pruned" in res.plan.stats
    assert replay(s, res.plan.actions, check_waste=True).warnings == []
