"""Scene files: both formats, and one clear message per fault."""

import copy
import json
from pathlib import Path

import pytest

from planning import SceneError, load_scene
from planning.catalogue import CatalogueError, default_catalogue, load_catalogue
from planning.scene_io import scene_from_dict, scene_to_dict, scene_to_paper

BASE = {
    "format": "dbrp-scene/1",
    "name": "t",
    "table": {"size": [1.0, 1.0], "resolution": 0.01},
    "objects": [
        {
            "id": "mug-1",
            "class": "mug",
            "size": [0.13, 0.13],
            "start": {"at": [0.20, 0.35]},
            "goal": {"on": "box-1"},
        },
        {
            "id": "box-1",
            "class": "box",
            "size": [0.23, 0.23],
            "start": {"at": [0.70, 0.40]},
            "goal": {"at": [0.30, 0.70]},
        },
    ],
}


def with_objects(*objs):
    d = json.loads(json.dumps(BASE))
    d["objects"] = list(objs)
    return d


def test_design_example_loads_and_round_trips():
    s = scene_from_dict(BASE)
    assert s.grid == (100, 100) and s.home == (49, 49) and s.mode == "stationary"
    assert s.obj("mug-1").size == (13, 13) and s.obj("mug-1").goal.on == "box-1"
    again = scene_from_dict(scene_to_dict(s))
    assert again.objects == s.objects and again.grid == s.grid and again.home == s.home
    paper = scene_from_dict(scene_to_paper(s))
    assert [o.start for o in paper.objects][1].at == (70, 40)


def test_size_defaults_to_the_catalogue():
    d = with_objects(
        {"id": "a", "class": "apple", "start": {"at": [0.5, 0.5]}, "goal": {"at": [0.2, 0.2]}}
    )
    assert scene_from_dict(d).objects[0].size == (7, 7)


def test_paper_files_and_selectors():
    s = load_scene("tests/data/paper_phi0.5_g100.100_n5.jsonl#3")
    assert s.grid == (100, 100) and len(s.objects) == 5 and s.mode == "stationary"
    m = load_scene("tests/data/paper_phi0.2_g101.201_n4.jsonl#0")
    assert m.mode == "mobile" and m.home == (0, 100)
    assert (
        load_scene("tests/data/paper_phi0.2_g101.201_n4.jsonl#0", mode="stationary").mode
        == "stationary"
    )
    with pytest.raises(SceneError, match="pick one"):
        load_scene("tests/data/paper_phi0.5_g100.100_n5.jsonl")
    with pytest.raises(SceneError, match="no scene 99"):
        load_scene("tests/data/paper_phi0.5_g100.100_n5.jsonl#99")


def obj(oid, cls, start, goal, size=(0.1, 0.1)):
    return {"id": oid, "class": cls, "size": list(size), "start": start, "goal": goal}


@pytest.mark.parametrize(
    "objects, message",
    [
        (
            [obj("x", "teapot", {"at": [0.5, 0.5]}, {"at": [0.5, 0.5]})],
            "object 'x': unknown class 'teapot'",
        ),
        (
            [obj("x", "mug", {"at": [0.02, 0.5]}, {"at": [0.5, 0.5]})],
            "object 'x': footprint off the table in start",
        ),
        (
            [
                obj("x", "mug", {"at": [0.5, 0.5]}, {"at": [0.5, 0.5]}),
                obj("y", "mug", {"at": [0.55, 0.5]}, {"at": [0.2, 0.2]}),
            ],
            "objects 'x' and 'y': overlapping footprints in start",
        ),
        (
            [
                obj("x", "box", {"on": "y"}, {"at": [0.5, 0.5]}),
                obj("y", "mug", {"at": [0.2, 0.2]}, {"at": [0.8, 0.8]}),
            ],
            "object 'x': unstable stack in start: a box may not stand on a mug",
        ),
        (
            [
                obj("x", "spoon", {"on": "z"}, {"at": [0.5, 0.5]}),
                obj("y", "apple", {"on": "z"}, {"at": [0.8, 0.2]}),
                obj("z", "box", {"at": [0.2, 0.2]}, {"at": [0.8, 0.8]}),
            ],
            "object 'z': two objects on one base in start",
        ),
        (
            [
                obj("x", "bowl", {"on": "y"}, {"at": [0.5, 0.5]}),
                obj("y", "bowl", {"on": "x"}, {"at": [0.2, 0.2]}),
            ],
            "stacking cycle in start",
        ),
        (
            [obj("x", "mug", {"at": [0.5, 0.5]}, {"on": "ghost"})],
            "object 'x': goal is on unknown object 'ghost'",
        ),
        (
            [
                obj("x", "mug", {"at": [0.5, 0.5]}, {"at": [0.5, 0.5]}),
                obj("x", "mug", {"at": [0.2, 0.2]}, {"at": [0.2, 0.2]}),
            ],
            "object 'x': duplicate id",
        ),
        ([obj("x", "mug", {"at": [0.5, 0.5]}, {})], 'object \'x\'.goal: expected "at" or "on"'),
    ],
)
def test_each_fault_has_a_clear_message(objects, message):
    with pytest.raises(SceneError) as exc:
        scene_from_dict(with_objects(*objects), source="bad.scene.json")
    assert message in str(exc.value)
    assert str(exc.value).startswith("bad.scene.json")


def test_every_fault_is_listed_not_only_the_first():
    objs = [
        obj("x", "teapot", {"at": [0.5, 0.5]}, {"at": [0.5, 0.5]}),
        obj("y", "pan", {"at": [0.2, 0.2]}, {"at": [0.2, 0.2]}),
    ]
    with pytest.raises(SceneError) as exc:
        scene_from_dict(with_objects(*objs))
    assert len(exc.value.problems) == 2


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "broken.scene.json"
    bad.write_text("{ not json")
    with pytest.raises(SceneError, match="broken.scene.json: not valid JSON"):
        load_scene(bad)
    with pytest.raises(SceneError, match="no such file"):
        load_scene(tmp_path / "missing.json")


def test_catalogue_rules_and_override(tmp_path):
    cat = default_catalogue()
    assert cat.can_stack("spoon", "bowl") and cat.can_stack("spoon", "box")
    assert cat.can_stack("apple", "pot") and not cat.can_stack("apple", "mug")
    assert cat.can_stack("mug", "basket") and not cat.can_stack("box", "pot")
    assert [cat.by_label(i).name for i in range(12)] == [
        "fork",
        "spoon",
        "knife",
        "apple",
        "pear",
        "banana",
        "paper-cup",
        "mug",
        "bowl",
        "basket",
        "box",
        "pot",
    ]
    with open(cat.source) as fh:
        data = json.load(fh)
    data["groups"]["high-mass"]["may_stand_on"] = ["primary-base", "secondary-base"]
    f = tmp_path / "cat.json"
    f.write_text(json.dumps(data))
    assert load_catalogue(f).can_stack("apple", "mug")
    data["classes"][0]["group"] = "nowhere"
    f.write_text(json.dumps(data))
    with pytest.raises(CatalogueError, match="unknown group 'nowhere'"):
        load_catalogue(f)
    data["classes"][0]["group"] = "low-mass"
    for key, value, message in (
        ("footprint", "big", r"classes\[0\] \(fork\): field 'footprint': bad value 'big'"),
        ("height", None, r"classes\[0\] \(fork\): field 'height': bad value None"),
        ("label", 3, r"classes\[0\] \(fork\): label 3 is 'apple'"),
    ):
        bad = json.loads(json.dumps(data))
        bad["classes"][0][key] = value
        if key == "label":  # apple comes later: the duplicate is found at apple, naming fork
            message = r"classes\[3\] \(apple\): label 3 is 'fork'"
        f.write_text(json.dumps(bad))
        with pytest.raises(CatalogueError, match=message):
            load_catalogue(f)


def _spoon_and_basket(
    footprints: str | None, basket_goal: tuple[float, float] = (0.82, 0.64)
) -> dict:
    """A 4 cm spoon at x = 0.68 m; the basket's goal at x = 0.82 m (25 cells) starts on the
    cell just past the spoon's 4 cells: there their bodies would overlap by 5 mm."""
    table: dict = {"size": [1.2, 1.0], "resolution": 0.01}
    if footprints is not None:
        table["footprints"] = footprints
    return {
        "format": "dbrp-scene/1",
        "name": "spoon-basket",
        "table": table,
        "objects": [
            {
                "id": "spoon-1",
                "class": "spoon",
                "size": [0.04, 0.15],
                "start": {"at": [0.68, 0.63]},
                "goal": {"at": [0.68, 0.63]},
            },
            {
                "id": "basket-1",
                "class": "basket",
                "size": [0.25, 0.25],
                "start": {"at": [0.30, 0.30]},
                "goal": {"at": list(basket_goal)},
            },
        ],
    }


def test_an_even_body_counts_one_cell_wider_and_cell_scenes_keep_their_cells():
    from planning.plan import Action
    from planning.problem import compile_problem
    from planning.validate import PlanError, validate

    # the basket's goal beside the spoon: a fault only where the sizes are bodies
    with pytest.raises(SceneError, match="'spoon-1' and 'basket-1': overlapping footprints"):
        scene_from_dict(_spoon_and_basket(None))
    cells = scene_from_dict(_spoon_and_basket("cells"))
    assert not cells.bodies
    # with the goal elsewhere, a plan that sets the basket down there on its way
    bodies = scene_from_dict(_spoon_and_basket(None, (0.30, 0.62)))
    assert bodies.bodies
    assert compile_problem(bodies, "ds").sizes[0].tolist() == [5, 15]
    assert compile_problem(cells, "ds").sizes[0].tolist() == [4, 15]
    there = [Action("move", "basket-1", to=(82, 64))]
    assert validate(cells, there) > 0
    detour = there + [Action("move", "basket-1", to=(30, 62))]
    with pytest.raises(PlanError, match="overlap 'spoon-1'"):
        validate(bodies, detour)
    # the field round-trips, written only for cell footprints
    assert "footprints" not in scene_to_dict(bodies)["table"]
    assert scene_from_dict(scene_to_dict(cells)) == cells


def test_an_unknown_footprints_value_is_named():
    with pytest.raises(SceneError, match="table.footprints: expected one of bodies, cells"):
        scene_from_dict(_spoon_and_basket("metres"))


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d["objects"][1].update(size=[35]), "objects[1]: size: expected [h, w] in cells"),
        (lambda d: d["objects"][0].update(label="bowl"), "objects[0]: label: expected a whole"),
        (lambda d: d["objects"][0].update(label=float("inf")), "label: expected a whole number"),
        (lambda d: d["objects"][2].update(initial_pos=None), "objects[2]: initial_pos: expected"),
        (lambda d: d["objects"][0].update(target_base_id="x"), "target_base_id: expected a whole"),
        (lambda d: d.update(grid_size="100"), "grid_size: expected [H, W] in cells, got '100'"),
    ],
)
def test_a_bad_paper_field_is_named(change, message):
    with open(Path(__file__).parents[1] / "data" / "paper_phi0.5_g100.100_n4.jsonl") as fh:
        data = json.loads(fh.readline())
    change(data)
    with pytest.raises(SceneError) as exc:
        scene_from_dict(data, source="bad.json")
    assert message in str(exc.value) and str(exc.value).startswith("bad.json")


def test_a_negative_size_and_a_huge_grid_are_named():
    bad = with_objects(obj("x", "mug", {"at": [0.5, 0.5]}, {"at": [0.2, 0.2]}))
    bad["objects"][0]["size"] = [-0.1, 0.1]
    with pytest.raises(SceneError, match=r"object 'x'.size: must be positive \(metres\)"):
        scene_from_dict(bad, source="bad.json")
    fine = copy.deepcopy(with_objects(obj("x", "mug", {"at": [0.5, 0.5]}, {"at": [0.2, 0.2]})))
    fine["table"]["resolution"] = 0.0001
    with pytest.raises(SceneError, match="table.resolution: 0.0001 m makes a grid of"):
        scene_from_dict(fine, source="fine.json")


def test_a_home_far_off_the_table_is_named():
    far = copy.deepcopy(with_objects(obj("x", "mug", {"at": [0.5, 0.5]}, {"at": [0.2, 0.2]})))
    far["robot"] = {"home": [5.0, 5.0]}
    with pytest.raises(SceneError, match=r"robot.home: \(5, 5\) m lies more than half a table"):
        scene_from_dict(far, source="far.json")
    near = copy.deepcopy(far)
    near["robot"]["home"] = [1.2, -0.1]  # beside the table, as a mobile base stands
    assert scene_from_dict(near, source="near.json").home is not None
