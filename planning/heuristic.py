r"""Stacking-aware admissible heuristic, for both travel metrics.

Notation: ``R`` is the set of objects not at their goal in state ``s``; ``p_i``
the cell of object ``i`` (a stacked object shares its root's cell); ``F_i`` the
cell where ``i`` ends (its goal cell, or its goal base's final root cell);
``a`` the arm's cell, ``H`` home, ``nu = 1/min(H, W)``, ``d`` the travel metric
(Euclidean or the perimeter ring: both satisfy the triangle inequality).

.. math::

    h(s) = c_{pp}\,|R| + \max\big(E(s) + \nu L_{own}(s),\; \nu L_{ring}(s),\; \nu d(a, H)\big)

with ``L_own = first + sum_i own_i + last``, ``E`` the extra pick-and-place cost of
objects whose cheaper branch is "carried", and ``L_ring`` only in mobile mode.

**Proof of admissibility.** Take any valid plan from ``s``. Its cost is
``sum_a (c_pp + nu*(empty_a + leg_a)) + nu*ret`` where ``leg_a`` is the
pick-to-place travel of action ``a`` and ``empty_a`` the travel to its pick.

1. *Pick-and-place term.* An object ``i`` in ``R`` must change its base or its
   cell. Only an action that picks ``i`` changes its base; an object that must
   reach a table goal must be put on the table by its own action; an object whose
   goal is "on k" must be stacked by its own action. So every ``i`` in ``R`` is
   picked at least once: at least ``|R|`` actions, ``c_pp |R|``.
2. *Own legs.* Each action picks exactly one object, so ``sum_a leg_a =
   sum_i own(i)`` where ``own(i)`` sums the legs of the actions that pick ``i``.
   We bound ``own(i) >= own_i`` for ``i`` in ``R`` and use ``own(j) >= 0`` else.

   - *Never carried.* If nothing ever moves ``i`` except its own actions, its
     cells form a chain from ``p_i`` to ``F_i`` whose links are its own legs, so
     ``own(i) >= d(p_i, F_i)`` (triangle inequality). Under static stacking and
     no stacking nothing is ever carried (a base that carries may not move), so
     there ``own_i = d(p_i, F_i)``.
   - *Carried (dynamic stacking only).* For ``i`` to be carried it must stand on
     a base. If ``i`` is on the table now it must first be stacked by its own
     action: at that moment ``i`` (at some ``q``) and the base's root (at ``b``)
     both stand on the table with disjoint footprints, so their centres are at
     least ``sep_i`` apart (the smallest centre distance between ``i``'s footprint
     and any other object's that does not overlap it); in the Euclidean metric
     that leg is ``>= sep_i``. If ``i``'s goal is a table cell, its last action
     puts it there from a stack whose root stays on the table next to it: another
     ``>= sep_i``. Carrying also costs ``i`` at least one more own action (the
     stacking one, besides the final one): ``c_pp``, which we charge here.
     On the perimeter ring two disjoint footprints may project to one point, so
     there ``sep`` counts as 0. Objects with a goal "on k" get 0 in this branch.
   - ``own_i`` is the smaller of the branches that are possible for ``i``.
3. *Empty legs.* The first action picks some object at its current cell, so its
   empty leg is ``>= min_j d(a, p_j)``. The plan's last action leaves the object
   it moves at its final cell, some ``F_j``, so the return is ``>= min_j d(F_j, H)``.
4. *Ring cover (mobile).* The arm visits ``p_i`` for every ``i`` in ``R`` (the
   first change to ``i`` picks ``i`` or a base under it, both at ``p_i``) and
   ``F_i`` for every table goal in ``R``, then ends at ``H``. A walk on a circle
   from ``a`` to ``H`` through a point set covers an arc containing all of them,
   so it is at least the ring length minus the largest gap between consecutive
   points of ``V = {a, H} u {p_i} u {F_i}``. Any walk from ``a`` to ``H`` is also
   at least ``d(a, H)``. Each of the three terms in the max is a lower bound on
   the cost beyond ``c_pp |R|`` (the first one by 2 and 3, which charge the extra
   action of a carried object only together with its travel), so their max is too.
   At a goal state ``h = nu*d(a, H)``, the exact remaining cost.

Hence ``h(s) <= h*(s)``. The test suite checks it against exhaustive Dijkstra
on tiny scenes in both metrics and all stacking modes.

The authors' heuristic ``min(d(p_i, g_i), min_j d(p_i, p_j) + c_pp)`` uses the
bases' *current* cells (a base may first move next to ``i``) and Euclidean
distance in mobile mode, so it can overestimate; this one cannot.
"""

from __future__ import annotations

import numpy as np

from planning.cost import RingMetric
from planning.problem import Problem
from planning.state import State


class Heuristic:
    """Callable ``h(state)`` with the per-problem constants precomputed."""

    def __init__(self, p: Problem) -> None:
        self.p = p
        self.ring = isinstance(p.metric, RingMetric)
        self.ds = p.stacking == "ds"
        self.stackable = np.asarray(
            p.can_stack.any(axis=1) if self.ds else np.zeros(p.n, dtype=bool)
        )
        sep = np.zeros(p.n) if self.ring else p.separation.astype(float)
        self.sep = [float(v) for v in sep]
        self.final = p.final_pos
        self.table_goal = [gb == -1 for gb in p.goal_below]
        self.ret_min = min(p.d(f, p.home) for f in p.final_pos)
        self.P = getattr(p.metric, "P", 0)

    def __call__(self, s: State) -> float:
        p = self.p
        d = p.d
        nu, cpp = p.nu, p.c_pp
        n_rem = 0
        own_total = 0.0
        extra = 0.0
        ring_pts: list[tuple[int, int]] = []
        for i in range(p.n):
            gb = p.goal_below[i]
            bi = s.below[i]
            pi = s.pos[i]
            if bi == gb and (gb != -1 or pi == p.goal_pos[i]):
                continue
            n_rem += 1
            direct = d(pi, self.final[i])
            if self.ring:
                ring_pts.append(pi)
                if self.table_goal[i]:
                    ring_pts.append(self.final[i])
            if not self.stackable[i]:
                own_total += direct
                continue
            if self.table_goal[i]:
                if bi == -1:
                    carried_travel = 2.0 * self.sep[i]
                    # compare in cost units: the carried branch adds one pick-and-place
                    if nu * carried_travel + cpp < nu * direct:
                        extra += cpp
                        own_total += carried_travel
                    else:
                        own_total += direct
                else:
                    # stacked now, table goal: whatever happens, one own leg takes it
                    # off a root that stays on the table beside it (>= sep)
                    own_total += self.sep[i]
            # goal "on k" under dynamic stacking: 0 travel in the carried branch
        if n_rem == 0:
            return nu * d(s.arm, p.home)
        first = min(d(s.arm, q) for q in s.pos)
        bound = extra + nu * (first + own_total + self.ret_min)
        bound = max(bound, nu * d(s.arm, p.home))
        if self.ring:
            bound = max(bound, nu * self._ring_cover(s.arm, ring_pts))
        return cpp * n_rem + bound

    def _ring_cover(self, arm: tuple[int, int], pts: list[tuple[int, int]]) -> float:
        metric: RingMetric = self.p.metric  # type: ignore[assignment]
        idx = sorted(
            {metric.index(arm), metric.index(self.p.home), *(metric.index(q) for q in pts)}
        )
        if len(idx) < 2:
            return 0.0
        gaps = [b - a for a, b in zip(idx, idx[1:])]
        gaps.append(self.P - idx[-1] + idx[0])
        return self.P - max(gaps)
