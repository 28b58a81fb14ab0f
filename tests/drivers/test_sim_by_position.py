"""The stand-in grips by position and checks the goal by class, position and stacking
(not by id), so a perception error has its physical consequence."""

from __future__ import annotations

from dataclasses import replace

import pytest

from drivers.base import StepStatus
from drivers.sim import SimDriver
from drivers.steps import plan_to_steps
from planning.plan import Action
from planning.scene import Placement, Scene, SceneObject


def _scene(fork_goals=((20, 70), (70, 20))) -> Scene:
    objs = [
        SceneObject("fork-1", "fork", (3, 17), Placement(at=(20, 20)), Placement(at=fork_goals[0])),
        SceneObject("fork-2", "fork", (3, 17), Placement(at=(40, 20)), Placement(at=fork_goals[1])),
        SceneObject("pot-1", "pot", (21, 21), Placement(at=(70, 70)), Placement(at=(70, 70))),
        SceneObject("apple-1", "apple", (7, 7), Placement(on="pot-1"), Placement(on="pot-1")),
    ]
    return Scene("by-position", (100, 100), tuple(objs))


@pytest.fixture(scope="module")
def drv():
    with SimDriver(_scene()) as d:
        yield d


def test_goal_check_ignores_a_swap_of_identical_objects(drv):
    drv.layout("goal")
    assert drv.check_goal().ok
    swapped = _scene(fork_goals=((70, 20), (20, 70)))  # the perceived ids of the forks swapped
    rep = drv.check_goal(swapped)
    assert rep.ok, rep.message
    assert "the stand-in's fork-2" in " ".join(c.message for c in rep.objects)
    off = _scene(fork_goals=((20, 73), (70, 20)))
    bad = drv.check_goal(off)
    assert not bad.ok and [c.id for c in bad.objects if not c.ok] == ["fork-1"]
    # the apple must stand on the pot: a goal with it on the table fails
    flat = replace(
        _scene(),
        objects=tuple(
            replace(o, goal=Placement(at=(20, 45))) if o.id == "apple-1" else o
            for o in _scene().objects
        ),
    )
    assert not drv.check_goal(flat).ok
    missing = replace(_scene(), objects=_scene().objects[1:])
    rep = drv.check_goal(missing)
    assert not rep.ok and "the goal does not have" in rep.message


def test_grips_what_is_at_the_pick_point(drv):
    drv.layout("start")
    scene = _scene()
    step = plan_to_steps(scene, [Action("move", "fork-2", to=(40, 60))])[0]
    # the step names fork-2 but points at fork-1 (a perception swap): fork-1 moves
    wrong = replace(step, pick=scene.cell_to_m((20, 20)))
    rep = drv.execute(wrong)
    assert rep.status is StepStatus.DONE, rep.message
    assert "picked fork-1 (the step names fork-2)" in rep.message
    arr = drv.read_arrangement()
    assert abs(arr.positions["fork-1"][1] - 0.60) < 0.015
    assert abs(arr.positions["fork-2"][1] - 0.20) < 0.005


def test_grips_the_pot_not_the_apple_in_it_and_the_apple_when_asked(drv):
    drv.layout("start")
    scene = _scene()
    pot = plan_to_steps(scene, [Action("move", "pot-1", to=(30, 60))])[0]
    rep = drv.execute(pot)
    assert rep.status is StepStatus.DONE and "picked pot-1," in rep.message, rep.message
    assert drv.read_arrangement().on["apple-1"] == "pot-1"
    drv.layout("start")
    apple = plan_to_steps(scene, [Action("move", "apple-1", to=(30, 60))])[0]
    rep = drv.execute(apple)
    assert rep.status is StepStatus.DONE and "picked apple-1," in rep.message, rep.message
    assert drv.read_arrangement().on["apple-1"] is None


def test_a_grasp_of_nothing_fails_the_step_clearly(drv):
    drv.layout("start")
    step = plan_to_steps(_scene(), [Action("move", "fork-1", to=(40, 60))])[0]
    rep = drv.execute(replace(step, object="ghost-1", pick=(0.5, 0.4)))
    assert rep.status is StepStatus.FAILED
    assert "grip for ghost-1: nothing to grasp at (0.500, 0.400" in rep.message
    assert "nearest is" in rep.message and drv.holding is None
