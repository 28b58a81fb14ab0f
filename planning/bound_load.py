r"""The load bound: the arm must carry every object across every line it has to cross.

A companion of :mod:`planning.bound` (docs/architecture.md, "Lower bound"). The DP
there lets an object in the *other* branch be moved for free between its two visits;
this bound charges every object that must move for its whole way, by counting
crossings instead of ordering events.

**One dimension.** Let a walk go from ``a`` to ``H`` on a line, and let ``r`` be a point
that is not an end of any hop. With ``c+`` and ``c-`` the hops that cross ``r`` upward
and downward, ``c+ - c- = g(r)``, ``+1`` when ``a < r < H``, ``-1`` when ``H < r < a``,
``0`` otherwise. An object that must move from ``p < r`` to ``F > r`` moves only while
it is carried, along a hop, so some hop carries it upward across ``r``. One hop carries
one stack; two objects of ``R`` in one stack are one above the other, and the upper one
stands on a base. So a set ``Q`` of objects of which no two can ride together
(:func:`carry_table`) needs ``|Q|`` distinct hops: ``c+ >= A(r)``, the largest such set
among the objects going up across ``r``, and ``c- >= B(r)`` likewise downward. The
crossings ``n = c+ + c-`` are then at least ``2A - g`` and ``2B + g``; and where ``r``
lies between two points the walk surely visits (``a``, ``H``, every start ``p_i``, every
final cell ``F_i``), ``n >= 1``, with ``n = g`` modulo 2, so ``n >= 2`` if ``g = 0``.
The walk's length is the integral of ``n`` over ``r``, at least that of ``req(r)``, the
largest of these.

**Stationary (Euclidean).** By Cauchy-Crofton, a polygonal walk's length is
``(1/2) * integral over theta in [0, pi) of TV_theta``, where ``TV_theta`` is the total
variation of its projection onto the direction ``u = (cos theta, sin theta)``: the
projected walk is a one-dimensional walk of the objects' projected positions, so
``TV_theta >= integral of req``. Between the angles where two points project alike, the
points' order is fixed and the integrand is ``w . u`` for a fixed vector ``w``, so the
integral over ``theta`` is exact in closed form (:class:`_PlaneGeometry`).

**Mobile (ring).** The walk hops the shorter way round a circle of length ``P``. Lifted
to the real line, ``c+ - c- = W + [r in the clockwise arc a -> H]`` for one integer
``W``, and an object's net clockwise crossings at ``r`` are ``k_i + [r in the clockwise
arc p_i -> F_i]`` for an integer ``k_i`` (its winding): ``k_i`` in ``{0, -1}`` dominates
the others, and a *direct* object (one own action, one hop the shorter way) has the
shorter arc's. Where two points ``r1, r2`` are never crossed the walk lies in one arc
between them, so all the visited points do: the uncrossed points lie between two
consecutive visited points, one such run at most. The bound is the least over ``W``,
the windings, and the one run left uncovered.

**Branches.** With the DP's classification (an object of the *direct* branch has one own
action and is moved by no other, so it never rides, and a never-carried object never
rides), the bound for a set ``O`` of non-direct objects lets only those ride:
:class:`LoadBound`. ``planning.bound`` takes, over the sets ``O`` whose direct objects
admit an order (no precedence cycle), the least of ``max(DP restricted to O, this bound
for O)``: every plan has one such ``O`` and is above both.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from planning.cost import RingMetric
from planning.problem import Problem
from planning.state import State

Cell = tuple[int, int]
Cells = Sequence[Cell]


def stack_above(p: Problem, rem: Sequence[int]) -> np.ndarray:
    """``above[a, b]``: the ``a``-th object of ``rem`` may stand, directly or through
    others, on the ``b``-th (the transitive closure of ``can_stack``). Only under
    dynamic stacking does a stack move with two objects of ``rem`` in it."""
    k = len(rem)
    if p.stacking != "ds":
        return np.zeros((k, k), dtype=bool)
    reach = p.can_stack.astype(bool).copy()
    for m in range(len(reach)):
        reach |= reach[:, [m]] & reach[[m], :]
    return reach[np.ix_(rem, rem)]


def carry_table(together: np.ndarray) -> np.ndarray:
    """``best[mask]``: the most objects of ``mask`` (bits over the rows of ``together``,
    a symmetric boolean matrix of pairs that may ride in one stack) of which no two may.
    Since a hop carries one stack, that many hops must carry the objects of ``mask``
    across a point they all must cross."""
    k = len(together)
    nb = [sum(1 << j for j in range(k) if j != i and together[i, j]) for i in range(k)]
    best = np.zeros(1 << k, dtype=np.int64)
    for mask in range(1, 1 << k):
        v = (mask & -mask).bit_length() - 1
        rest = mask & ~(1 << v)
        best[mask] = max(best[rest], 1 + best[rest & ~nb[v]])
    return best


def _masks(flags: np.ndarray) -> np.ndarray:
    """Bit masks over the first axis of a boolean array ``(k, ...)``."""
    bits = (1 << np.arange(flags.shape[0], dtype=np.int64)).reshape((-1,) + (1,) * (flags.ndim - 1))
    return (flags.astype(np.int64) * bits).sum(axis=0)


class LoadBound:
    """The load bound of one state, for any set of non-direct objects (module docstring).

    ``travel(others)`` is in grid cells (the DP's travel units). ``never_carried[i]``
    is the DP's fact about the ``i``-th object of ``rem``.
    """

    def __init__(
        self,
        p: Problem,
        s: State,
        rem: Sequence[int],
        never_carried: Sequence[bool],
    ) -> None:
        self.k = len(rem)
        self._above = stack_above(p, rem) & ~np.asarray(never_carried, dtype=bool)[:, None]
        self._tables: dict[bytes, np.ndarray] = {}
        start = [s.pos[i] for i in rem]
        final = [p.final_pos[i] for i in rem]
        # the final cell too: the last hop that moves an object of R puts it there (its
        # root, which carries it, never moves again), whether its goal is on a base or not
        visited = [s.arm, p.home, *start, *final]
        self._ring: _RingGeometry | None = None
        self._plane: _PlaneGeometry | None = None
        if isinstance(p.metric, RingMetric):
            self._ring = _RingGeometry(p.metric, s.arm, p.home, start, final, visited)
        else:
            self._plane = _PlaneGeometry(s.arm, p.home, start, final, visited)

    def _table(self, others: int) -> np.ndarray:
        rides = ((others >> np.arange(self.k)) & 1).astype(bool)
        up = self._above & rides[:, None]
        together = up | up.T
        key = together.tobytes()
        got = self._tables.get(key)
        if got is None:
            got = self._tables[key] = carry_table(together)
        return got

    def travel(self, others: int) -> float:
        """A lower bound on the walk's length of every plan whose objects outside the
        direct branch are ``others`` (a bit mask over ``rem``)."""
        best = self._table(others)
        if self._ring is not None:
            return self._ring.travel(best, others)
        assert self._plane is not None
        return self._plane.travel(best)


def _load(A: np.ndarray, B: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Crossings the loads force at a point: ``2A - g`` and ``2B + g``."""
    return np.maximum(2 * A - g, 2 * B + g)


def _visits(load: np.ndarray, g: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """With the walk's visits: where a point lies between visited points it is crossed
    at least once, twice if ``g`` is even (the crossings' parity is ``g``'s)."""
    return np.maximum(load, np.where(inside, np.where(g % 2 != 0, 1, 2), 0))


class _RingGeometry:
    """The segments of the ring between the points that matter, and which objects'
    clockwise arcs hold each."""

    def __init__(
        self, metric: RingMetric, arm: Cell, home: Cell, start: Cells, final: Cells, visited: Cells
    ) -> None:
        P = float(metric.P)
        self.P = P
        pa, ph = metric.index(arm), metric.index(home)
        pp = np.array([metric.index(c) for c in start])
        pf = np.array([metric.index(c) for c in final])
        pv = np.unique([metric.index(c) for c in visited])
        xs = np.unique(np.concatenate([pv, pp, pf]))
        ends = np.append(xs[1:], xs[0] + P)
        keep = ends - xs > 1e-9
        xs, self.length = xs[keep], (ends - xs)[keep]
        mid = (xs + self.length / 2) % P
        cw_len = (pf - pp) % P
        self.in_arc = ((mid[None, :] - pp[:, None]) % P) < cw_len[:, None]  # (k, E)
        self.arm_arc = (((mid - pa) % P) < ((ph - pa) % P)).astype(np.int64)
        # which run between consecutive visited points each segment is in
        run = np.searchsorted(pv, xs, side="right") % len(pv)
        self.run_of = np.eye(len(pv))[run]  # (E, runs)
        # a direct object hops the shorter way: clockwise (0), anticlockwise (1), either
        self.short = [
            (0, 1) if abs(c - P / 2) < 1e-9 else ((0,) if c < P / 2 else (1,)) for c in cw_len
        ]

    def travel(self, best: np.ndarray, others: int) -> float:
        k = len(self.short)
        opts = [(0, 1) if (others >> i) & 1 else self.short[i] for i in range(k)]
        ccw = np.array(list(itertools.product(*opts)), dtype=bool).reshape(-1, k)  # (C, k)
        up = _masks(((~ccw)[:, :, None] & self.in_arc[None]).transpose(1, 0, 2))  # (C, E)
        down = _masks((ccw[:, :, None] & ~self.in_arc[None]).transpose(1, 0, 2))
        A, B = best[up], best[down]
        out = np.inf
        for W in range(-(2 * k + 3), 2 * k + 4):  # beyond, |g| alone exceeds W = 0's value
            g = W + self.arm_arc
            load = _load(A, B, g)
            req = _visits(load, g, np.ones_like(g, dtype=bool))
            whole = (req * self.length).sum(axis=1)
            spared = (((req - load) * self.length) @ self.run_of).max(axis=1)
            out = min(out, float((whole - spared).min()))
        return out


class _PlaneGeometry:
    """Per interval of directions with a fixed order of the projected points: the
    segments between consecutive points, the objects going up and down across each,
    and each segment's length integrated over the interval."""

    def __init__(self, arm: Cell, home: Cell, start: Cells, final: Cells, visited: Cells) -> None:
        pts = np.unique(np.array([arm, home, *start, *final], dtype=float), axis=0)
        key = {tuple(q): j for j, q in enumerate(pts.tolist())}
        ia, ih = key[tuple(map(float, arm))], key[tuple(map(float, home))]
        ip = np.array([key[tuple(map(float, c))] for c in start])
        iF = np.array([key[tuple(map(float, c))] for c in final])
        iv = np.unique([key[tuple(map(float, c))] for c in visited])
        angles = [0.0, np.pi]
        for u, v in itertools.combinations(range(len(pts)), 2):
            dx, dy = pts[v] - pts[u]
            angles.append((np.arctan2(dy, dx) + np.pi / 2) % np.pi)  # where they project alike
        cuts = np.unique(angles)
        lo, hi = cuts[:-1], cuts[1:]
        keep = hi - lo > 1e-12
        lo, hi = lo[keep], hi[keep]
        mid = (lo + hi) / 2
        proj = pts @ np.stack([np.cos(mid), np.sin(mid)])  # (points, intervals)
        order = np.argsort(proj, axis=0).T  # (I, points), ascending
        rank = np.argsort(order, axis=1)  # rank of each point per interval
        m = len(pts)
        seg = np.arange(m - 1)  # segment t lies between ranks t and t + 1
        rp, rf = rank[:, ip], rank[:, iF]  # (I, k)
        up = (rp[:, :, None] <= seg) & (seg < rf[:, :, None])  # (I, k, E)
        down = (rf[:, :, None] <= seg) & (seg < rp[:, :, None])
        self.up = _masks(up.transpose(1, 0, 2))  # (I, E)
        self.down = _masks(down.transpose(1, 0, 2))
        ra, rh = rank[:, [ia]], rank[:, [ih]]
        self.g = ((ra <= seg) & (seg < rh)).astype(np.int64) - ((rh <= seg) & (seg < ra))
        rv = rank[:, iv]
        self.inside = (rv.min(axis=1, keepdims=True) <= seg) & (seg < rv.max(axis=1, keepdims=True))
        # integral over [lo, hi] of (q_next - q) . u(theta), u = (cos, sin)
        du = np.stack([np.sin(hi) - np.sin(lo), np.cos(lo) - np.cos(hi)], axis=1)  # (I, 2)
        gaps = pts[order[:, 1:]] - pts[order[:, :-1]]  # (I, E, 2)
        self.weight = 0.5 * np.einsum("ieq,iq->ie", gaps, du)  # Crofton's 1/2 folded in

    def travel(self, best: np.ndarray) -> float:
        req = _visits(_load(best[self.up], best[self.down], self.g), self.g, self.inside)
        return float((req * self.weight).sum())
