"""The evaluation's look-alike rule: which two instances of a class count as identical
(either match right) and which must be told apart; and the tally of why a pair was not
perceived exactly."""

from __future__ import annotations

from dataclasses import replace

import pytest

from planning.catalogue import default_catalogue
from tests.vision import synth
from vision.data import Dataset
from vision.evaluate import Counts, look_alike, score_pair, summarise
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene
from vision.report import cause_table


def _rgb(h: str) -> tuple[int, int, int]:
    return (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16))


@pytest.mark.parametrize(
    "a, b",
    [
        ("#212121", "#1f1f1f"),
        ("#a9a9b2", "#a0a0a8"),
        ("#dcdcdc", "#e5e5e5"),
        ("#7f49a9", "#7c49aa"),
    ],
)
def test_colours_a_few_levels_apart_look_alike(a: str, b: str) -> None:
    assert look_alike(_rgb(a), _rgb(b))


@pytest.mark.parametrize(
    "a, b",
    [
        ("#d0d0d8", "#a5a5b3"),  # two greys a fifth apart in lightness
        ("#f8f8f8", "#c8a878"),  # white and beige
        ("#f1f1f1", "#f0f0e0"),  # a faint yellow tint
        ("#d8b73a", "#d0b233"),  # two yellows
        ("#202020", "#5a3a22"),  # black and brown
    ],
)
def test_colours_the_camera_resolves_do_not(a: str, b: str) -> None:
    assert not look_alike(_rgb(a), _rgb(b))


# ---------------------------------------------------------------- failure causes


def _truth_reading(rec) -> PerceivedScene:
    """The perceived scene that is exactly the labels (ids are the true instances)."""

    def view(o) -> ObjectView:
        box = o.box_visible or o.box_full
        return ObjectView(
            box, o.box_full, o.top_px, o.table_xy, o.table_xy, o.on, 1.0, 1.0, o.top_z
        )

    target = rec.target.by_instance()
    return PerceivedScene(
        [
            PerceivedObject(
                o.instance, o.cls, {o.cls: 1.0}, o.size, view(o), view(target[o.instance]), 1.0
            )
            for o in rec.initial.objects
        ]
    )


@pytest.fixture(scope="module")
def synth_pair(tmp_path_factory):
    """Seed 1 of the tiny generator: two boxes, and stacks in the target."""
    rec = Dataset(synth.write_dataset(tmp_path_factory.mktemp("synth"), 1, seed=1)).pair(0)
    assert sorted(o.instance for o in rec.initial.objects if o.cls == "box") == ["box-1", "box-2"]
    assert any(o.on for o in rec.target.objects)
    return rec


CLASSES = list(default_catalogue().names)


def _tally(ps: PerceivedScene, rec) -> Counts:
    c = Counts()
    score_pair(ps, rec, CLASSES, c)
    return c


def test_the_truth_itself_is_exact_and_has_no_cause(synth_pair) -> None:
    c = Counts()
    assert score_pair(_truth_reading(synth_pair), synth_pair, CLASSES, c)
    assert c.causes == {} and c.failed_by == {} and c.scenes_right == 1


def test_a_reading_off_by_two_centimetres_is_tallied_as_a_position_cause(synth_pair) -> None:
    ps = _truth_reading(synth_pair)
    k = next(i for i, o in enumerate(ps.objects) if o.target.on is None)
    o = ps.objects[k]
    x, y = o.target.xy
    ps.objects[k] = replace(o, target=replace(o.target, xy=(x + 0.02, y)))
    c = _tally(ps, synth_pair)
    assert c.failed_by == {"position": 1} and c.causes == {("position", o.cls): 1}
    result = summarise(c, 1, CLASSES)
    lines = cause_table(result["details"]["failure_causes"], 1)
    assert lines[0].startswith("## Why pairs were not perceived exactly (all 1;")
    row = next(line for line in lines if line.startswith("| position:"))
    assert row.split("|")[2:4] == [" 1 ", f" {o.cls} 1 "]


def test_an_object_not_found_is_a_miss_only_not_also_a_match_or_a_relation(synth_pair) -> None:
    ps = _truth_reading(synth_pair)
    base = next(o.target.on for o in ps.objects if o.target.on is not None)
    cls = next(o.cls for o in ps.objects if o.id == base)
    ps.objects = [o for o in ps.objects if o.id != base]
    c = _tally(ps, synth_pair)
    assert c.failed_by == {"missed": 1}
    assert c.causes == {("missed", cls): 2}  # once in each image


def test_two_boxes_swapped_between_the_images_are_a_match_cause(synth_pair) -> None:
    ps = _truth_reading(synth_pair)
    i, j = (k for k, o in enumerate(ps.objects) if o.cls == "box")
    a, b = ps.objects[i], ps.objects[j]
    ps.objects[i], ps.objects[j] = replace(a, target=b.target), replace(b, target=a.target)
    # what stands on a box in the target image stands on the object read there
    swap = {a.id: b.id, b.id: a.id}
    ps.objects = [
        replace(o, target=replace(o.target, on=swap.get(o.target.on, o.target.on)))
        for o in ps.objects
    ]
    c = _tally(ps, synth_pair)
    assert c.failed_by == {"match": 1} and c.causes == {("match", "box"): 2}


def test_a_wrong_class_is_a_class_cause_in_each_image(synth_pair) -> None:
    ps = _truth_reading(synth_pair)
    o = ps.objects[0]
    other = "pot" if o.cls != "pot" else "box"
    ps.objects[0] = replace(o, cls=other)
    c = _tally(ps, synth_pair)
    assert c.failed_by == {"class": 1} and c.causes == {("class", o.cls): 2}
