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
    return Dataset(synth.write_dataset(tmp_path_factory.mktemp("synth"), 1, seed=5)).pair(0)


def test_the_truth_itself_is_exact_and_has_no_cause(synth_pair) -> None:
    c = Counts()
    assert score_pair(_truth_reading(synth_pair), synth_pair, list(default_catalogue().names), c)
    assert c.causes == {} and c.failed_by == {}


def test_a_reading_off_by_two_centimetres_is_tallied_as_a_position_cause(synth_pair) -> None:
    ps = _truth_reading(synth_pair)
    k = next(i for i, o in enumerate(ps.objects) if o.target.on is None)
    o = ps.objects[k]
    x, y = o.target.xy
    ps.objects[k] = replace(o, target=replace(o.target, xy=(x + 0.02, y)))
    c = Counts()
    assert not score_pair(ps, synth_pair, list(default_catalogue().names), c)
    assert c.failed_by == {"position": 1}
    assert c.causes == {("position", o.cls): 1}
    result = summarise(c, 1, list(default_catalogue().names))
    lines = cause_table(result["details"]["failure_causes"], 1)
    assert any(line.startswith("| position:") and f"{o.cls} 1" in line for line in lines)
