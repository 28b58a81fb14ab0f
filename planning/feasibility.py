r"""Certificates of infeasibility: scenes no plan can solve, recognised at once.

**The quadrant invariant.** Take four objects with one square footprint of
``s`` cells on an ``H x W`` table with ``max(H, W) < 3s``, none of which may
ever stand on another (no stackable pair of classes, or no stacking at all),
all on the table. Centres range over ``[lo, lo + H - s]`` per axis; split each
axis at ``m = lo + (H - s)//2`` into two halves, each narrower than ``s``.

1. Two footprints are disjoint iff their centres differ by at least ``s`` on
   some axis. Two centres in the same row half differ by less than ``s`` in
   rows, so they differ by at least ``s`` in columns.
2. Three centres in one row half would need a column spread of ``2s``, more
   than the column range ``W - s < 2s``. So each row half holds exactly two of
   the four objects, and (by 1) those two lie in different column halves:
   every valid arrangement has exactly one object per quadrant.
3. A move lifts one object while the other three keep three quadrants; the
   arrangement after it is valid, so by 2 the moved object lands in the fourth
   quadrant, the one it came from.

Every object therefore keeps its quadrant forever; if a goal lies in another
quadrant than the start, the scene has no plan. Five of the paper's forty
phi = 0.5, n = 4 scenes are of this kind (their ``d = 35`` on a 100 x 100 table).

**The corridor invariant.** Take objects that never stand on another (as above)
on an ``H x W`` table, with footprints ``a_i x b_i`` (``a`` across the table's
short axis, of length ``H``; ``b`` along its long axis, of length ``W``), where
every pair has ``a_i + a_j > H`` and the free length along the table is less than
every object: ``W - sum(b) < min(b)``.

1. Two disjoint footprints are apart on some axis. Apart across the table would
   need ``x0_j >= x0_i + a_i`` and ``x0_j + a_j <= H``, so ``a_i + a_j <= H``:
   impossible. So in every valid arrangement the objects' intervals along the
   table are pairwise disjoint: the objects stand in a row, in some order.
2. A move lifts one object ``i``; the others keep their intervals, which leave
   ``W - sum_{j != i} b_j`` free, split into gaps between neighbours. The gap ``i``
   came from holds at least ``b_i``, so all the other gaps together hold at most
   ``W - sum(b) < b_i``. By 1 the placed ``i`` lies inside one gap, hence inside
   its own: the move keeps the order of the row.

So the order along the table never changes; a goal in another order has no
plan. The paper's phi = 0.5, 100 x 200, n = 3 scenes 2, 8 and 9 (three 57-cell
squares; 57 + 57 > 100 and 200 - 171 < 57) are of this kind: every planner of
the authors failed on them, and so did ours.
"""

from __future__ import annotations

from planning.problem import Problem


def infeasibility_reason(p: Problem) -> str | None:
    """A proof sketch naming the object, when the scene provably has no plan."""
    return _quadrant_certificate(p) or _corridor_certificate(p)


def _never_stacked(p: Problem) -> bool:
    """Every object on the table at start and goal, and no object may stand on another."""
    if any(b != -1 for b in p.start_below) or any(b != -1 for b in p.goal_below):
        return False
    return p.stacking == "ns" or not p.can_stack.any()


def _row(cells, axis: int) -> list[int]:
    """Object indices in the order of their centres along ``axis``."""
    return sorted(range(len(cells)), key=lambda i: cells[i][axis])


def _corridor_certificate(p: Problem) -> str | None:
    if p.n < 2 or not _never_stacked(p):
        return None
    H, W = p.grid
    for across in (0, 1):  # the axis of the table's width: x (rows) or y (columns)
        along = 1 - across
        width, length = (H, W) if across == 0 else (W, H)
        a = [int(sz[across]) for sz in p.sizes]
        b = [int(sz[along]) for sz in p.sizes]
        if any(a[i] + a[j] <= width for i in range(p.n) for j in range(i + 1, p.n)):
            continue
        if length - sum(b) >= min(b):
            continue
        start = _row(p.start_pos, along)
        goal = _row(p.goal_pos, along)
        if start != goal:
            ids = p.scene.ids
            k = next(i for i in range(p.n) if start[i] != goal[i])
            return (
                f"provably infeasible: the objects stand in a row along the {length}-cell "
                f"axis and can never pass each other (no two fit side by side across the "
                f"{width} cells, and the free length {length - sum(b)} is shorter than any "
                f"object), but the goal puts {ids[goal[k]]!r} where {ids[start[k]]!r} is "
                f"(see planning/feasibility.py)"
            )
    return None


def _quadrant_certificate(p: Problem) -> str | None:
    if p.n != 4 or any(b != -1 for b in p.start_below) or any(b != -1 for b in p.goal_below):
        return None
    if p.stacking != "ns" and p.can_stack.any():
        return None
    sizes = {(int(a), int(b)) for a, b in p.sizes}
    if len(sizes) != 1:
        return None
    sx, sy = sizes.pop()
    if sx != sy:
        return None
    s = sx
    H, W = p.grid
    if max(H, W) >= 3 * s:
        return None
    lo = s // 2
    mx, my = lo + (H - s) // 2, lo + (W - s) // 2

    def quadrant(c: tuple[int, int] | None) -> tuple[bool, bool]:
        assert c is not None  # no stacking here: every goal is on the table
        return (c[0] > mx, c[1] > my)

    names = ("top", "bottom"), ("left", "right")
    for i in range(p.n):
        a, b = quadrant(p.start_pos[i]), quadrant(p.goal_pos[i])
        if a != b:
            where = lambda q: f"{names[0][q[0]]}-{names[1][q[1]]}"  # noqa: E731
            return (
                f"provably infeasible: {p.scene.ids[i]!r} must go "
                f"from the {where(a)} quadrant to the "
                f"{where(b)} one, but four {s}-cell squares that cannot stack on a {H}x{W} table "
                f"never leave their quadrants (see planning/feasibility.py)"
            )
    return None
