"""The shipped weights on freshly rendered pairs (the stand-in's generator, a fixed seed
never used in training): every object, class, match and stacking relation right, and
the perceived scene is one the planner accepts."""

from __future__ import annotations

import pytest

from drivers.vision_data import DataSpec, generate
from planning.scene import check_scene
from vision.data import Dataset
from vision.evaluate import Counts, score_pair
from vision.pipeline import Perceiver
from vision.preprocess import read_image

SEED = 424242  # not a training seed (training data: seed 1)


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    out = tmp_path_factory.mktemp("render")
    generate(out, DataSpec(seed=SEED, objects=(4, 8)), 2, workers=1)
    return Dataset(out)


def test_shipped_weights_get_two_rendered_pairs_right(pairs) -> None:
    per = Perceiver.load(threads=2)
    c = Counts()
    for k in range(len(pairs)):
        rec = pairs.pair(k)
        ps = per.perceive(
            read_image(rec.initial.image),
            read_image(rec.target.image),
            rec.initial.camera,
            rec.target.camera,
        )
        assert score_pair(ps, rec, per.p.classes, c), c.failures
        assert sorted(o.cls for o in ps.objects) == sorted(o.cls for o in rec.initial.objects)
        scene = ps.to_scene(tuple(rec.scene["table"]["size"]))
        assert check_scene(scene) == []
    assert c.fn == 0 and c.fp == 0 and c.rel_right == c.rel_pairs and c.matched_right == c.instances
