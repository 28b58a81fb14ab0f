"""The terminal map: keys in footprints, stacked objects at their base, overlaps in red."""

from __future__ import annotations

from dbrp_console.mapview import MapItem, render_map


def test_map_draws_objects_stacks_and_real_overlaps_only():
    a = MapItem("bowl-1", "bowl", 0.15, 0.15, 0.15, 0.15)
    b = MapItem("spoon-1", "spoon", 0.15, 0.15, 0.04, 0.15, on="bowl-1")
    c = MapItem("box-1", "box", 0.75, 0.75, 0.23, 0.23)
    text = render_map([a, b, c], (1.0, 1.0), 20, 10).plain
    lines = text.splitlines()
    assert len(lines) == 12 and all(len(line) == 22 for line in lines)
    assert "A" in text and "C" in text and "B" in text and "!" not in text
    # y runs bottom to top: the box (y = 0.75) is drawn above the bowl (y = 0.15)
    assert min(i for i, ln in enumerate(lines) if "C" in ln) < min(
        i for i, ln in enumerate(lines) if "A" in ln
    )
    # neighbours sharing a coarse terminal cell are not an overlap; a real one is
    near = MapItem("apple-1", "apple", 0.265, 0.15, 0.07, 0.07)
    assert "!" not in render_map([a, near], (1.0, 1.0), 5, 5).plain
    over = MapItem("apple-1", "apple", 0.2, 0.15, 0.07, 0.07)
    assert "!" in render_map([a, over], (1.0, 1.0), 20, 10).plain
    off = MapItem("apple-1", "apple", 0.99, 0.5, 0.07, 0.07)
    assert "!" in render_map([off], (1.0, 1.0), 20, 10).plain
