"""The editable draft: every edit validated at once, with reasons naming the object."""

from __future__ import annotations

import pytest

from dbrp_console.draft import Draft, DraftError, DraftObject


def test_scene_round_trips_through_the_draft(demo_scene):
    d = Draft.from_scene(demo_scene)
    assert d.problems() == []
    assert d.to_scene() == demo_scene


def test_a_scene_of_cell_footprints_keeps_its_model_through_the_draft(demo_scene):
    from dataclasses import replace

    assert demo_scene.bodies  # a scene file in metres: bodies
    cells = replace(demo_scene, bodies=False)
    back = Draft.from_scene(cells).to_scene()
    assert not back.bodies and back == cells


def test_unknown_class_is_refused_and_names_object_and_field(demo_scene):
    d = Draft.from_scene(demo_scene)
    with pytest.raises(DraftError, match=r"initial object 'mug-1': class: unknown class 'mugg'"):
        d.set_field("initial", "mug-1", "cls", "mugg")
    assert d.find("initial", "mug-1").cls == "mug"


def test_class_mismatch_between_pair_is_a_problem(demo_scene):
    d = Draft.from_scene(demo_scene)
    d.set_field("initial", "mug-1", "cls", "paper-cup")
    assert any(
        "'mug-1': class paper-cup but its target 'mug-1' is a mug" in p for p in d.problems()
    )
    d.set_field("target", "mug-1", "cls", "paper-cup")
    assert d.problems() == []
    assert d.to_scene().obj("mug-1").cls == "paper-cup"


def test_overlap_is_flagged_then_fixed(demo_scene):
    d = Draft.from_scene(demo_scene)
    d.set_field("initial", "apple-1", "x", "0.16")
    d.set_field("initial", "apple-1", "y", "0.16")
    assert d.problems() == ["objects 'bowl-1' and 'apple-1': overlapping footprints in initial"]
    with pytest.raises(DraftError):
        d.to_scene()
    d.set_field("initial", "apple-1", "x", "0.40")
    assert d.problems() == []


def test_off_table_and_bad_numbers(demo_scene):
    d = Draft.from_scene(demo_scene)
    with pytest.raises(DraftError, match=r"'box-1': x: expected a number in metres, got 'far'"):
        d.set_field("initial", "box-1", "x", "far")
    d.set_field("target", "box-1", "x", "0.95")
    assert any("'box-1': footprint off the table in target" in p for p in d.problems())


def test_stack_relations_add_remove_and_stability(demo_scene):
    d = Draft.from_scene(demo_scene)
    d.set_on("target", "apple-1", "bowl-1")  # high-mass may not stand on a secondary base
    assert any(
        "unstable stack in target: a apple may not stand on a bowl" in p for p in d.problems()
    )
    d.set_on("target", "apple-1", None)
    d.set_on("target", "apple-1", "box-1")
    assert d.problems() == []
    scene = d.to_scene()
    assert scene.obj("apple-1").goal.on == "box-1"
    assert (d.find("target", "apple-1").x, d.find("target", "apple-1").y) == (0.75, 0.25)


def test_unpaired_and_repaired_objects(demo_scene):
    d = Draft.from_scene(demo_scene)
    d.add("target", DraftObject("cup-9", "paper-cup", 0.1, 0.9, 0.07, 0.07, source="operator"))
    assert "target object 'cup-9': unpaired (no initial object)" in d.problems()
    d.pair("mug-1", None)
    assert "initial object 'mug-1': unpaired (no target object)" in d.problems()
    d.pair("mug-1", "mug-1")
    d.delete("target", "cup-9")
    assert d.problems() == []


def test_target_ids_may_differ_from_initial_ids(demo_scene):
    """Detections in the target image get their own ids; the pairing maps them."""
    d = Draft.from_scene(demo_scene)
    for o in d.target:
        o.id = "t-" + o.id
        o.on = "t-" + o.on if o.on else None
    d.pairs = {}
    assert len([p for p in d.problems() if "unpaired" in p]) == 12
    for o in d.initial:
        d.pair(o.id, "t-" + o.id)
    assert d.to_scene() == demo_scene


def test_draft_file_round_trip(demo_scene):
    d = Draft.from_scene(demo_scene, source="stand-in ground truth", confidence=1.0)
    assert Draft.from_dict(d.to_dict()).to_dict() == d.to_dict()
    with pytest.raises(DraftError, match="draft.json: not a valid draft"):
        Draft.from_dict({"name": "x"}, "draft.json")


@pytest.mark.parametrize(
    "field, value", [("x", float("nan")), ("y", float("inf")), ("w", 0.0), ("h", float("-inf"))]
)
def test_add_refuses_non_finite_numbers(demo_scene, field, value):
    d = Draft.from_scene(demo_scene)
    obj = DraftObject("cube-9", "box", 0.5, 0.5, 0.1, 0.1)
    setattr(obj, field, value)
    with pytest.raises(DraftError, match=rf"target object 'cube-9': {field}: must be a finite"):
        d.add("target", obj)
    assert all(o.id != "cube-9" for o in d.target) and d.problems() == []


def test_draft_file_with_nan_names_the_file_object_and_field(demo_scene):
    data = Draft.from_scene(demo_scene).to_dict()
    data["initial"][1]["y"] = float("nan")
    with pytest.raises(
        DraftError, match=r"draft.json: initial object 'spoon-1': y: must be a finite number"
    ):
        Draft.from_dict(data, "s/draft.json")


def _touching(d: Draft, which: str, base: str, mover: str, overlap_m: float) -> None:
    """Put ``mover`` beside ``base`` along x, ``overlap_m`` into it."""
    b, m = d.find(which, base), d.find(which, mover)
    d.set_field(which, mover, "y", str(b.y))
    d.set_field(which, mover, "x", str(round(b.x + (b.w + m.w) / 2 - overlap_m, 4)))


def test_a_reading_a_cell_into_its_neighbour_is_mended_and_said(demo_scene):
    """Perception's draft may put two stacks a centimetre into each other; the mending
    moves them apart (pairs with other target ids included) and names both."""
    d = Draft.from_scene(demo_scene)
    for o in d.target:
        o.id = "t-" + o.id
        o.on = "t-" + o.on if o.on else None
    d.pairs = {o.id: "t-" + o.id for o in d.initial}
    d.set_on("target", "t-spoon-1", "t-bowl-1")
    _touching(d, "target", "t-bowl-1", "t-apple-1", 0.01)
    assert any("overlapping footprints in target" in p for p in d.problems())
    bowl_x = d.find("target", "t-bowl-1").x
    notes = d.separate_overlaps()
    assert len(notes) == 1, notes
    assert notes[0].startswith("t-bowl-1 and t-apple-1 overlapped by 1 cell(s) along x in target")
    assert d.problems() == []
    # the bowl moved, and the spoon standing on it came along
    bowl, spoon = d.find("target", "t-bowl-1"), d.find("target", "t-spoon-1")
    assert bowl.x != bowl_x and (spoon.x, spoon.y) == (bowl.x, bowl.y)


def test_a_draft_with_a_stacking_cycle_is_not_mended_but_named(demo_scene):
    d = Draft.from_scene(demo_scene)
    d.find("initial", "bowl-1").on = "spoon-1"
    d.find("initial", "spoon-1").on = "bowl-1"
    assert d.separate_overlaps() == []  # returns at once instead of following the cycle
    assert any("cycle" in p for p in d.problems())


def test_a_deep_overlap_is_left_for_the_operator(demo_scene):
    d = Draft.from_scene(demo_scene)
    _touching(d, "initial", "bowl-1", "apple-1", 0.05)
    before = d.to_dict()
    assert d.separate_overlaps() == []
    assert d.to_dict() == before
    assert any("overlapping footprints in initial" in p for p in d.problems())
