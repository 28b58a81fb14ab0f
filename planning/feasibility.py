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
"""

from __future__ import annotations

from planning.problem import Problem


def infeasibility_reason(p: Problem) -> str | None:
    """A proof sketch naming the object, when the scene provably has no plan."""
    return _quadrant_certificate(p)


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
                f"provably infeasible: {p.scene.ids[i]!r} must go from the {where(a)} quadrant to the "
                f"{where(b)} one, but four {s}-cell squares that cannot stack on a {H}x{W} table "
                f"never leave their quadrants (see planning/feasibility.py)"
            )
    return None
