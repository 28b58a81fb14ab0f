"""Mending a perceived arrangement whose stacks overlap by a cell or two.

Two objects on a real table never overlap, so table-level stacks whose footprints
overlap by a cell or two in a perceived scene are a reading's error of a few
millimetres (a spoon read 4 mm into the basket beside it), not a fact: the planner
would refuse the scene. :func:`separate` moves such stacks apart by the fewest cells
that end the overlap, along the axis where it is thinnest, and says what it moved.
Deeper overlaps are left for the caller's check to report: they are a wrong reading,
not an inexact one (docs/architecture.md, "Closed loop").
"""

from __future__ import annotations

from dataclasses import replace

from planning.scene import Placement, Scene, SceneError, stack_bounds

MAX_SHIFT = 2  # cells one stack may be moved in all: more is not a reading's slack
ROUNDS = 8  # passes over the overlapping pairs (one move may open another overlap)

Bounds = tuple[int, int, int, int]


def _depth(a: Bounds, b: Bounds) -> tuple[int, int]:
    """How many cells ``a`` and ``b`` overlap along x and along y (0: they do not)."""
    dx = min(a[1], b[1]) - max(a[0], b[0]) + 1
    dy = min(a[3], b[3]) - max(a[2], b[2]) + 1
    return (dx, dy) if dx > 0 and dy > 0 else (0, 0)


def _room(b: Bounds, axis: int, sign: int, grid: tuple[int, int]) -> int:
    """Cells a stack of bounds ``b`` can move along ``axis`` in direction ``sign``
    before it reaches off the table."""
    lo, hi = b[2 * axis], b[2 * axis + 1]
    return grid[axis] - 1 - hi if sign > 0 else lo


def separate(scene: Scene, which: str = "start") -> tuple[Scene, list[str]]:
    """``scene`` with the table-level stacks of arrangement ``which`` that overlap by at
    most :data:`MAX_SHIFT` cells moved apart, and a sentence per move; the scene as it
    is (and no sentence) where nothing overlaps, an overlap is too deep to mend or the
    arrangement has a stacking cycle."""
    moved: dict[str, list[int]] = {}  # root id -> cells moved along x and y
    notes: list[str] = []
    for _ in range(ROUNDS):
        try:
            table = stack_bounds(scene, which)
        except SceneError:  # a stacking cycle: nothing to mend before the check names it
            return scene, notes
        pair = next(
            (
                (a, b)
                for i, a in enumerate(table)
                for b in table[i + 1 :]
                if _depth(a[1], b[1]) != (0, 0)
            ),
            None,
        )
        if pair is None:
            return scene, notes
        (ida, ba), (idb, bb) = pair
        depth = _depth(ba, bb)
        axis = 0 if depth[0] <= depth[1] else 1
        need = depth[axis]
        # ``a`` moves towards lower cells when its centre lies below ``b``'s
        sign_a = -1 if ba[2 * axis] + ba[2 * axis + 1] <= bb[2 * axis] + bb[2 * axis + 1] else 1
        spare_a = MAX_SHIFT - abs(moved.get(ida, [0, 0])[axis])
        spare_b = MAX_SHIFT - abs(moved.get(idb, [0, 0])[axis])
        room_a = min(spare_a, _room(ba, axis, sign_a, scene.grid))
        room_b = min(spare_b, _room(bb, axis, -sign_a, scene.grid))
        if room_a + room_b < need:
            return scene, notes  # too deep to be a reading's slack: the check reports it
        step_a = min(room_a, (need + 1) // 2)
        step_b = need - step_a
        if step_b > room_b:
            step_b, step_a = room_b, need - room_b
        for oid, step, sign in ((ida, step_a, sign_a), (idb, step_b, -sign_a)):
            if step == 0:
                continue
            scene = _shift(scene, which, oid, axis, sign * step)
            moved.setdefault(oid, [0, 0])[axis] += sign * step
        res_mm = scene.resolution * 1000
        notes.append(
            f"{ida} and {idb} overlapped by {need} cell(s) along {'xy'[axis]} in {which}: "
            f"moved apart by {need * res_mm:.0f} mm ({ida} {step_a}, {idb} {step_b} cell(s))"
        )
    return scene, notes


def _shift(scene: Scene, which: str, oid: str, axis: int, cells: int) -> Scene:
    objs = []
    for o in scene.objects:
        p = getattr(o, which)
        if o.id == oid and p.at is not None:
            at = list(p.at)
            at[axis] += cells
            moved = Placement(at=(at[0], at[1]))
            o = replace(o, start=moved) if which == "start" else replace(o, goal=moved)
        objs.append(o)
    return replace(scene, objects=tuple(objs))
