"""Plan actions to steps: points, grasp and place heights from the catalogue, travel height."""

import pytest

from drivers.steps import CLEARANCE, plan_to_steps
from planning.catalogue import default_catalogue
from planning.plan import Action
from planning.scene import Placement, Scene, SceneObject
from planning.validate import PlanError

CAT = default_catalogue()


def scene() -> Scene:
    def o(i, c, at=None, on=None, goal=None):
        fp = CAT.get(c).footprint
        return SceneObject(
            i,
            c,
            (round(fp[0] * 100), round(fp[1] * 100)),
            Placement(at=at, on=on),
            goal or Placement(at=at, on=on),
        )

    return Scene(
        "steps",
        (100, 100),
        (
            o("box-1", "box", at=(20, 20)),
            o("basket-1", "basket", at=(70, 25)),
            o("bowl-1", "bowl", at=(25, 70)),
            o("fork-1", "fork", on="bowl-1"),
            o("pear-1", "pear", at=(75, 75)),
        ),
    )


def test_heights_follow_the_catalogue_and_the_stack_rides_along():
    sc = scene()
    acts = [
        Action("stack", "bowl-1", on="basket-1"),  # bowl (carrying the fork) into the basket
        Action("move", "basket-1", to=(50, 50)),  # carry the three-high stack
        Action("stack", "pear-1", on="box-1"),  # a pear on the box's lid
        Action("move", "fork-1", to=(85, 85)),
    ]  # take the fork off the bowl's rim
    s = plan_to_steps(sc, acts)
    bowl, basket, pear, fork = CAT.get("bowl"), CAT.get("basket"), CAT.get("pear"), CAT.get("fork")
    # 1: the bowl fits inside the basket: it rests on the basket floor; the fork rides
    assert s[0].carried == ("fork-1",) and s[0].place == (0.70, 0.25)
    assert s[0].place_z == pytest.approx(basket.rest)
    assert s[0].pick_z == pytest.approx(bowl.height / 2) and s[0].pick_base_z == 0
    # 2: carrying the basket carries bowl and fork
    assert (
        s[1].carried == ("bowl-1", "fork-1")
        and s[1].pick == (0.70, 0.25)
        and s[1].place == (0.5, 0.5)
    )
    # 3: the box is not a container: the pear stands on its lid
    assert s[2].place_z == pytest.approx(CAT.get("box").height)
    # travel clears the tallest thing (the basket's walls, or bowl + fork on the rim inside it)
    # plus the grasp offset of the carried pear
    stack_top = max(basket.height, basket.rest + bowl.height + fork.height)
    assert s[2].travel_z == pytest.approx(
        max(stack_top, CAT.get("box").height, pear.height) + CLEARANCE + pear.height / 2
    )
    # 4: the fork is picked from the rim of the bowl inside the basket
    assert s[3].pick == (0.5, 0.5) and s[3].pick_base_z == pytest.approx(basket.rest + bowl.height)
    assert [x.index for x in s] == [0, 1, 2, 3]


def test_a_rule_breaking_plan_is_refused_with_the_action():
    with pytest.raises(PlanError, match="action 1"):
        plan_to_steps(scene(), [Action("stack", "box-1", on="basket-1")])  # primary on primary
