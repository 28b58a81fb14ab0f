"""The failure classification on constructed perceived-vs-true scenes: count, class,
match, relation and position, in that order."""

from __future__ import annotations

from dataclasses import replace

from dbrp_console.pipeline.classify import Fault, first_cause, perception_faults
from planning.scene import Placement, Scene, SceneObject


def _o(oid, cls, size, start, goal) -> SceneObject:
    def pl(v):
        return Placement(on=v) if isinstance(v, str) else Placement(at=v)

    return SceneObject(oid, cls, size, pl(start), pl(goal))


TRUTH = Scene(
    "truth",
    (100, 100),
    (
        _o("bowl-1", "bowl", (12, 12), (20, 20), (70, 30)),
        _o("apple-1", "apple", (8, 8), "bowl-1", (40, 70)),
        _o("fork-1", "fork", (15, 3), (60, 60), (80, 80)),
        _o("fork-2", "fork", (3, 15), (20, 60), (15, 85)),
        _o("mug-1", "mug", (9, 9), (80, 15), "bowl-1"),
    ),
)


def _with(scene: Scene, oid: str, **changes) -> Scene:
    objs = tuple(replace(o, **changes) if o.id == oid else o for o in scene.objects)
    return replace(scene, objects=objs)


def kinds(perceived: Scene) -> list[str]:
    return [f.kind for f in perception_faults(perceived, TRUTH)]


def test_the_truth_itself_has_no_faults():
    assert perception_faults(TRUTH, TRUTH) == []


def test_ids_do_not_matter_only_classes_positions_and_stacks():
    renamed = {"bowl-1": "bowl-7", "apple-1": "apple-3"}
    objs = []
    for o in TRUTH.objects:
        s, g = o.start, o.goal
        s = Placement(on=renamed.get(s.on, s.on)) if s.on else s
        g = Placement(on=renamed.get(g.on, g.on)) if g.on else g
        objs.append(replace(o, id=renamed.get(o.id, o.id), start=s, goal=g))
    assert perception_faults(replace(TRUTH, objects=tuple(objs)), TRUTH) == []


def test_a_missed_object_is_a_count_fault_naming_it():
    perceived = replace(TRUTH, objects=tuple(o for o in TRUTH.objects if o.id != "mug-1"))
    faults = perception_faults(perceived, TRUTH)
    assert faults[0].kind == "count"
    assert "mug-1" in faults[0].message and "4 objects" in faults[0].message


def test_another_class_at_the_right_place_is_a_class_fault():
    assert kinds(_with(TRUTH, "mug-1", cls="paper-cup")) == ["class"]


def test_identical_objects_swapped_are_no_fault_but_a_turned_one_is_a_match_fault():
    # fork-1 and fork-2 differ in footprint (one is turned): swapping their goals is wrong
    a, b = TRUTH.obj("fork-1"), TRUTH.obj("fork-2")
    swapped = _with(_with(TRUTH, "fork-1", goal=b.goal), "fork-2", goal=a.goal)
    got = perception_faults(swapped, TRUTH)
    assert [f.kind for f in got] == ["match", "match"]
    # the same swap between two forks of one footprint is harmless (goal check by class)
    same = _with(TRUTH, "fork-2", size=(15, 3))
    same_swapped = _with(_with(same, "fork-1", goal=b.goal), "fork-2", goal=a.goal)
    assert perception_faults(same_swapped, same) == []


def test_a_wrong_base_is_a_relation_fault():
    # the mug perceived on the table where the bowl's goal is, instead of on the bowl
    perceived = _with(TRUTH, "mug-1", goal=Placement(at=(70, 30)))
    got = perception_faults(perceived, TRUTH)
    assert [f.kind for f in got] == ["relation"]
    assert "target image" in got[0].message and "truly on bowl-1" in got[0].message


def test_one_cell_off_or_a_turned_footprint_is_a_position_fault():
    assert kinds(_with(TRUTH, "fork-1", start=Placement(at=(61, 60)))) == ["position"]
    got = perception_faults(_with(TRUTH, "bowl-1", goal=Placement(at=(70, 33))), TRUTH)
    assert got[0].kind == "position" and "3.0 cm off" in got[0].message
    assert kinds(_with(TRUTH, "fork-1", size=(3, 15))) == ["position"]


def test_faults_come_in_stage_order_and_the_first_is_the_cause():
    perceived = _with(TRUTH, "fork-1", start=Placement(at=(62, 60)))
    perceived = _with(perceived, "mug-1", cls="paper-cup")
    perceived = replace(perceived, objects=tuple(o for o in perceived.objects if o.id != "apple-1"))
    got = perception_faults(perceived, TRUTH)
    assert [f.kind for f in got][:2] == ["count", "class"]
    assert "position" in [f.kind for f in got]
    plan = Fault("planning", "none found", "x")
    assert first_cause(got, plan, [], None) == got[0]
    assert first_cause([], plan, [Fault("execution", "collision", "y")], None) == plan
    ex = Fault("execution", "collision", "y")
    assert first_cause([], None, [ex], Fault("verify", "mismatch", "z")) == ex


def test_a_start_position_one_cell_off_is_minor_and_not_the_cause_of_a_later_fault():
    got = perception_faults(_with(TRUTH, "fork-1", start=Placement(at=(61, 60))), TRUTH)
    assert got[0].minor
    ex = Fault("execution", "stack fallen", "y")
    assert first_cause(got, None, [ex], None) == ex
    assert first_cause(got, None, [], None) == got[0]  # the only explanation left
    two = perception_faults(_with(TRUTH, "fork-1", start=Placement(at=(62, 60))), TRUTH)
    assert not two[0].minor and first_cause(two, None, [ex], None) == two[0]
    goal = perception_faults(_with(TRUTH, "fork-1", goal=Placement(at=(81, 80))), TRUTH)
    assert not goal[0].minor  # a goal one cell off is placed one cell off
