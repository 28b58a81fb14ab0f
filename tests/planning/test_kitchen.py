"""Random kitchen scenes (planning.kitchen): valid by the catalogue's rules, seeded,
with the variety perception needs (duplicates, stacks in both arrangements, turned
objects, neighbours right beside each other)."""

from __future__ import annotations

import pytest

from planning.catalogue import default_catalogue
from planning.kitchen import KitchenConfig, cells_of, draw_kitchen_scene
from planning.scene import check_scene, footprint_bounds, resolve_positions


def test_scenes_are_valid_and_seeded():
    cat = default_catalogue()
    for seed in range(60):
        s = draw_kitchen_scene(seed)
        assert check_scene(s, cat) == []
        assert 4 <= len(s.objects) <= 12
        assert s == draw_kitchen_scene(seed)
    assert draw_kitchen_scene(1) != draw_kitchen_scene(2)


def test_variety_over_seeds():
    cat = default_catalogue()
    dup = stacked_start = stacked_goal = turned = beside = deep = 0
    for seed in range(80):
        s = draw_kitchen_scene(seed)
        classes = [o.cls for o in s.objects]
        dup += len(set(classes)) < len(classes)
        stacked_start += any(o.start.on for o in s.objects)
        stacked_goal += any(o.goal.on for o in s.objects)
        turned += any(
            tuple(o.size) != cells_of(cat, o.cls, 0.01) for o in s.objects
        )  # a 90-degree turn swaps the size
        by = {o.id: o for o in s.objects}
        deep += any(o.start.on and by[o.start.on].start.on for o in s.objects)
        cells = resolve_positions(s, "start")
        roots = [o for o in s.objects if o.start.on is None]
        for i, a in enumerate(roots):
            for b in roots[i + 1 :]:
                ba = footprint_bounds(cells[a.id], a.size)
                bb = footprint_bounds(cells[b.id], b.size)
                sx = max(bb[0] - ba[1], ba[0] - bb[1]) - 1
                sy = max(bb[2] - ba[3], ba[2] - bb[3]) - 1
                beside += max(sx, sy) == 1
    assert dup > 40 and stacked_start > 50 and stacked_goal > 50
    assert turned > 40 and beside > 20 and deep > 3


def test_object_range_and_bad_config():
    for seed in range(10):
        assert len(draw_kitchen_scene(seed, KitchenConfig(objects=(5, 5))).objects) == 5
    with pytest.raises(ValueError, match="LO <= HI"):
        KitchenConfig(objects=(6, 3))
