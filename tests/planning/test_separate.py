"""Mending perceived stacks that overlap by a cell or two (planning.separate)."""

from __future__ import annotations

from planning.scene import Scene, check_scene
from planning.separate import MAX_SHIFT, separate
from tests.planning.helpers import obj


def _scene(objects, grid=(40, 40)) -> Scene:
    return Scene(name="seen", grid=grid, objects=tuple(objects))


def test_a_one_cell_overlap_is_moved_apart_and_said():
    # a spoon (3x15 cells) read one cell into the basket (25x25) beside it
    scene = _scene(
        [
            obj("basket-1", "basket", (15, 20), (15, 20), (25, 25)),
            obj("spoon-1", "spoon", (28, 20), (35, 20), (3, 15)),
        ]
    )
    assert any("overlapping" in p for p in check_scene(scene))
    fixed, notes = separate(scene)
    assert check_scene(fixed) == []
    cells = {o.id: o.start.at for o in fixed.objects}
    moved = abs(cells["basket-1"][0] - 15) + abs(cells["spoon-1"][0] - 28)
    assert moved == 1 and cells["basket-1"][1] == 20 and cells["spoon-1"][1] == 20
    assert len(notes) == 1 and "basket-1 and spoon-1 overlapped by 1 cell(s) along x" in notes[0]
    assert {o.id: o.goal for o in fixed.objects} == {o.id: o.goal for o in scene.objects}


def test_a_stack_moves_with_what_stands_on_it_and_the_edge_holds():
    # the bowl stands at the table's edge (x = 7 of a 15-cell bowl): only the pot may move
    scene = _scene(
        [
            obj("bowl-1", "bowl", (7, 20), (7, 20), (15, 15)),
            obj("fork-1", "fork", "bowl-1", "bowl-1", (3, 13)),
            obj("pot-1", "pot", (23, 20), (28, 20), (21, 21)),
        ]
    )
    fixed, notes = separate(scene)
    assert check_scene(fixed) == [] and len(notes) == 1
    cells = {o.id: o.start for o in fixed.objects}
    assert cells["bowl-1"].at == (7, 20) and cells["fork-1"].on == "bowl-1"
    assert cells["pot-1"].at == (25, 20)  # 2 cells, all on the pot's side


def test_a_deep_overlap_is_left_for_the_check_to_report():
    scene = _scene(
        [
            obj("box-1", "box", (12, 15), (12, 15), (23, 23)),
            obj("pot-1", "pot", (28, 15), (30, 30), (21, 21)),  # 6 cells deep,
        ]
    )
    assert 2 * MAX_SHIFT < 6  # deeper than both stacks may move together
    fixed, notes = separate(scene)
    assert fixed == scene and notes == []
    assert any("overlapping" in p for p in check_scene(fixed))
