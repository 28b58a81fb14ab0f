r"""A lower bound on the optimal cost of a scene, valid with dynamic stacking.

The bound is the optimum of a *pickup-and-delivery relaxation* solved exactly by
dynamic programming (``method = "dp"``) for up to :data:`MAX_EXACT` objects that
must move, and an assignment relaxation of the same problem through
``scipy.optimize.milp`` (``"assignment"``) up to :data:`MAX_ASSIGNMENT`; beyond
that only ``h(s0)`` (``"heuristic"``). Either way the value
returned is ``max(relaxation, h(s0))`` with ``h`` the admissible heuristic of
:mod:`planning.heuristic`, so it is never looser than that; if the solver fails,
``h(s0)`` alone is returned (``"heuristic"``).

Notation as in :mod:`planning.heuristic`: ``R`` the objects not at their goal at
the start, ``p_i`` the start cell of ``i`` (its root's cell when stacked),
``F_i`` its final cell (goal cell, or the goal base's final root cell), ``a``
the arm's start cell, ``H`` home, ``d`` the travel metric (Euclidean or either
perimeter ring: each satisfies the triangle inequality), ``nu = 1/min(H, W)``.

**The relaxation.** Every object ``i`` in ``R`` takes one of two branches:

- *direct* (D): one *job*, entered at ``p_i``, left at ``F_i``, with the inner
  travel ``d(p_i, F_i)``;
- *other* (O): a point event at ``p_i``, then (table goals only) a later point
  event at ``F_i``; it costs ``c_pp`` more when ``i`` starts on the table and
  has a table goal. For a *never-carried* object (SS or NS, or under DS one on
  the table that can stand on no object of the scene) O always visits ``p_i`` then
  ``F_i`` and costs ``c_pp`` more.

*Precedence*: ``pred(j)`` holds every other ``i`` in ``R`` whose footprint at
``p_i`` overlaps ``j``'s at ``F_j`` (unless ``p_i = F_j`` and ``i`` starts
stacked); the event that ends at ``F_j`` (D's job, or O's second event) may come
only after every ``i`` in ``pred(j)`` has had its first event.

A relaxed tour starts at ``a``, performs every object's events in some order
(O's ``p_i`` before its ``F_i``, precedence kept), pays ``d`` between the exit
point of an event and the entry point of the next, plus the jobs' inner travel,
and returns to ``H``. Its value is ``c_pp |R| + extras + nu * travel``; the
bound is the smallest value over all branch choices and orders. (A swap makes
two objects each other's ``pred``: one of them must take O, i.e. a buffer.)

**Proof of validity (dynamic stacking, hence also SS and NS).** Take any valid
plan. Its cost is ``c_pp m + nu * L`` with ``m`` its number of actions and ``L``
the length of the arm's walk ``a -> pick_1 -> place_1 -> ... -> place_m -> H``,
a sum of ``d`` between consecutive points. Say an action is *own* for the object
it picks. Facts, for every ``i`` in ``R``:

1. ``i`` has at least one own action (``heuristic`` proof, step 1: only an own
   action changes ``i``'s base, and a table-goal object can change its cell
   otherwise only while it stands on a base, which an own action put it on).
2. The *first touch* of ``i``, the first action that changes its cell or base,
   picks ``i`` or an object under it: its pick point is ``p_i``, since nothing
   moved ``i`` before.
3. If ``i`` has a table goal, its last own action ``r_i`` puts it on the table
   (afterwards only own actions could change its base) and nothing moves it
   afterwards (a table object is carried only once it is stacked, by an own
   action): ``r_i`` places at ``F_i``. First touch comes no later than ``r_i``.
4. Classify the plan's ``i``: D if ``i`` has exactly one own action and no other
   action moves it; O otherwise. In D that action picks at ``p_i`` (nothing moved
   ``i`` before) and places at ``F_i`` (nothing moves it after, so where it puts
   ``i`` is where ``i`` ends): its leg is ``d(p_i, F_i)``. In O with a table goal
   and a table start, ``i`` has at least two own actions: with one only, another
   action moved ``i``, so ``i`` stood on a base, which only that one action could
   have done, and ``i`` would end on a base. A never-carried ``i`` (no action
   but its own ever moves it: under SS a base that carries may not move, under
   NS nothing stacks, and under DS an object is carried only standing on
   another) in O has two own actions or more, and its last one places it at
   ``F_i`` (nothing moves it afterwards).
5. *Precedence.* Let ``i`` be in ``pred(j)`` and ``E_j`` the instant ``j`` comes to
   rest at ``F_j`` for good (the place of D's one action, or of ``r_j``): no later
   action moves ``j``. If ``i`` were still untouched at ``E_j``, it would stand at
   ``p_i`` on its start base. Stacks on the table have pairwise disjoint
   footprints at every moment (the start is a valid scene, and every move and every
   stack that grows is checked), and a stack's footprint, centred on its root,
   contains each member's own footprint; so ``i`` and ``j`` would be in one stack,
   at ``p_i = F_j``, so (by the exception) ``i`` starts on the table and is that
   stack's root. Nothing may move ``i`` from then on (``j`` would move with it), so
   ``i`` ends on the table at ``p_i``, where it started: ``i`` was at its goal, not
   in ``R``. Hence ``i``'s first touch comes before ``E_j``.

So the plan induces one relaxed solution: each object's branch as classified, D's
job at its one action, O's events at the first touch's pick and at ``r_i``'s place
(for a stack goal, the first touch's pick only, unless never carried), which keeps
the precedence by fact 5 (a D job's first touch is its own pick). Order the events
by time (at one instant, the point events come before the job whose pick it is, as
the first touch of an object riding on a direct one comes at that one's pick; a job's
instants are the pick and place of one action, so jobs never overlap, and jobs of
different objects are different actions since an action picks one object). The walk
between one event's exit and the next event's entry is a stretch of ``L`` disjoint
from the others and from every job's leg, and by the triangle inequality at least
``d`` between its ends; the same holds for ``a`` to the first entry and the last exit
to ``H``. So ``L >= travel`` of that relaxed solution. The actions: each ``i`` in
``R`` owns at least one and every O object with a table start and a table goal (or
never carried) at least two, and an action is own for one object only, so ``m >= |R| +
extras``. Hence the plan costs at least that solution's value, and so at least the
relaxation's optimum. ``h(s0)`` is a lower bound too, hence the max. The
assignment relaxation drops the order constraints and lets the tour break into
cycles through ``a``/``H`` and the events (every tour is such a cover); of the
precedence it keeps only that two objects in each other's ``pred`` cannot both be
D. So its optimum (and the MILP solver's dual bound, with a time limit) is below
the DP's.

**A buffer's two legs** (up to :data:`MAX_TRACKED` objects that must move): the DP
also prices, one object at a time, the walk of a never-carried object that is put aside
and fetched again, through the one point where it waited (:func:`_dp_tracked`, with its
proof); a never-carried object that takes three or more own actions pays a third
``c_pp``. An object that may be carried but starts and ends on the table is priced the
same way unless its first placement is ridden, which is priced as in
:mod:`planning.bound_buffers` (without the revisit). With those objects in the one slot
the DP can lose a never-carried object's pricing, so the bound takes it with and without
them. It is never below the plain DP, and it is the slowest case: up to about 2 s at 8
objects that must move.

**The load bound** (up to :data:`MAX_TRACKED` objects that must move): every plan is
classified with one set ``O`` of objects outside the direct branch, and its direct
objects then admit an order (a direct object's one action is its first touch and its
final placement, so precedence among them has no cycle). Such a plan is above the DP
restricted to ``O`` (``_dp(ev, O)``) and above :mod:`planning.bound_load`'s bound for
``O`` plus ``O``'s extras, which charges every object for its whole way, however it is
carried (:func:`_dp_load`). The least over ``O`` of the larger of the two is a bound.

**Every buffer at once** (up to :data:`planning.bound_buffers.MAX_BUFFERED` objects
that must move in the plane, :data:`planning.bound_buffers.MAX_BUFFERED_RING` on the
ring): :mod:`planning.bound_buffers` prices the buffer point of every object put aside
that is never carried or starts and ends on the table, where the tracking above prices
one, and the rides of the latter (where each is put on its base, and where its base's
direct job puts it down), taken per branch set with the load bound as the plain DP is
(:func:`_with_load`); the bound is the largest of the three (and ``h(s0)``).

**Interchangeable groups**: :mod:`planning.bound_groups` takes the least bound over
the assignments.

The test suite checks ``bound <= optimum`` against exhaustive search on tiny
scenes in both metrics (stacking that beats every flat plan, start and goal
stacks) and ``bound >= h(s0)``.

Where it is loose: in the DP an O object's own legs are not counted (only the visits
to ``p_i`` and ``F_i``, and the extra action), so a buffer's detour is invisible, except
for the one object tracked at a time (every one, up to 6 objects, in
:mod:`planning.bound_buffers`); the load bound charges every object's way but knows no
order, so the two meet only through the branch set. An object with three own actions or
more, and a ridden one after its ride, travel free between their point events; an
object that starts or ends stacked in O is only visits; objects at their goal that must
make room are free; and the table's free room, which forces the extra buffers of dense
scenes, is not modelled at all.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from planning.bound_buffers import (
    MAX_BUFFERED,
    MAX_BUFFERED_RING,
    Rides,
    buffers_dp,
    parkable,
    ride_data,
)
from planning.bound_load import LoadBound
from planning.cost import EuclideanMetric
from planning.heuristic import Heuristic
from planning.problem import Problem
from planning.scene import footprint_bounds
from planning.state import State, initial_state, remaining

MAX_EXACT = 10  # objects that must move: 3^n states, about 0.1 s at n = 10 (plain DP)
MILP_TIME_LIMIT = 10.0  # seconds for the assignment relaxation beyond MAX_EXACT
# beyond this the MILP (3n+1 nodes, ~9n^2 arcs) is slow (HiGHS took ~50 s at n = 30 on
# this machine, time limit or not) and was below h(s0) on the scenes tried: h(s0) alone
MAX_ASSIGNMENT = 20


@dataclass(frozen=True)
class Bound:
    """A lower bound on the optimal cost, and how it was found."""

    value: float
    method: str  # "dp" | "assignment" | "heuristic" | "goal" | "count"
    heuristic: float  # h(s0), never above ``value`` (with groups: of the best assignment)
    assignments: int = 1  # with interchangeable groups: how many assignments were bounded
    # method "dp": each relaxation's own value (cost units), ``value`` their largest (and
    # h(s0)'s); names as in :data:`PARTS`
    parts: tuple[tuple[str, float], ...] = ()


# the relaxations behind method "dp", in the order they are tried
PARTS = {
    "tracked": "the DP with one buffer tracked",
    "load": "the load bound",
    "buffers": "every buffer at once",
}


@dataclass(frozen=True)
class _Events:
    """The relaxation's data for the objects in ``R``, in travel units."""

    pts: list[tuple[int, int]]  # 0: arm start, 1..k: p_i, k+1..2k: F_i
    dist: np.ndarray  # (2k+1, 2k+1)
    home: np.ndarray  # (2k+1,) distance to home
    table_goal: list[bool]
    extra: list[float]  # extra c_pp of the O branch, already divided by nu
    pred: list[list[int]]  # pred[j]: objects whose first touch must come before j ends at F_j
    never_carried: list[bool]  # only its own actions move it (SS, NS, or it can stand on nothing)
    cpp: float  # c_pp / nu
    # where an object that may ride can be put on a base (planning.bound_buffers); None:
    # no object rides in this relaxation (tests that build events by hand)
    rides: Rides | None = None


def _overlap(a: tuple[int, int], sa, b: tuple[int, int], sb) -> bool:
    """Whether footprints of sizes ``sa`` at ``a`` and ``sb`` at ``b`` share a cell."""
    ax0, ax1, ay0, ay1 = footprint_bounds(a, (int(sa[0]), int(sa[1])))
    bx0, bx1, by0, by1 = footprint_bounds(b, (int(sb[0]), int(sb[1])))
    return not (ax1 < bx0 or bx1 < ax0 or ay1 < by0 or by1 < ay0)


def _events(p: Problem, s: State, rem: list[int]) -> _Events:
    pts = [s.arm] + [s.pos[i] for i in rem] + [p.final_pos[i] for i in rem]
    m = len(pts)
    dist = np.array([[p.d(pts[u], pts[v]) for v in range(m)] for u in range(m)], dtype=float)
    home = np.array([p.d(q, p.home) for q in pts], dtype=float)
    never = [
        p.stacking != "ds" or (s.below[i] == -1 and not bool(p.can_stack[i].any())) for i in rem
    ]
    table_goal = [p.goal_below[i] == -1 for i in rem]
    extra = [(p.c_pp / p.nu if tg and s.below[i] == -1 else 0.0) for i, tg in zip(rem, table_goal)]
    pred = [
        [
            a
            for a, i in enumerate(rem)
            if i != j
            and (s.pos[i] != p.final_pos[j] or s.below[i] == -1)
            and _overlap(s.pos[i], p.sizes[i], p.final_pos[j], p.sizes[j])
        ]
        for j in rem
    ]
    # only the DPs up to MAX_TRACKED objects price rides
    rides = ride_data(p, s, rem) if len(rem) <= MAX_TRACKED else None
    return _Events(pts, dist, home, table_goal, extra, pred, never, p.c_pp / p.nu, rides)


@dataclass(frozen=True)
class _Step:
    """One transition of an object's phase in the DP: from ``frm`` to ``to``, entered at
    point ``entry``, left at ``exit``, with ``inner`` travel (extras included); ``ends``
    when it puts the object at ``F_i`` for good (then the precedence applies)."""

    frm: int
    to: int
    entry: int
    exit: int
    inner: float
    ends: bool


def _steps(ev: _Events, i: int, other: bool | None = None) -> list[_Step]:
    """The branches of object ``i`` (the ``i``-th of ``R``) as phase transitions; the
    last phase is "done". The first step is the direct branch: ``other`` keeps only it
    (False) or only the others (True)."""
    steps = _branches(ev, i)
    if other is None:
        return steps
    return steps[1:] if other else steps[:1]


def _branches(ev: _Events, i: int) -> list[_Step]:
    k = len(ev.table_goal)
    pi, fi = 1 + i, 1 + k + i
    inner = float(ev.dist[pi, fi])
    if ev.never_carried[i]:  # D; or two or more own actions: visit p_i, then F_i
        return [
            _Step(0, 2, pi, fi, inner, True),
            _Step(0, 1, pi, pi, ev.cpp, False),
            _Step(1, 2, fi, fi, 0.0, True),
        ]
    if not ev.table_goal[i]:  # D, or O: only the visit to p_i
        return [_Step(0, 1, pi, fi, inner, True), _Step(0, 1, pi, pi, ev.extra[i], False)]
    return [
        _Step(0, 2, pi, fi, inner, True),  # D
        _Step(0, 1, pi, pi, ev.extra[i], False),  # O: visit p_i ...
        _Step(1, 2, fi, fi, 0.0, True),  # ... then F_i
    ]


def _phases(steps: list[list[_Step]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The DP's states: every object's phase as one mixed-radix code. Returns each
    object's place value, the codes, their digits ``(k, n_states)`` and their phase sums
    (every step raises the sum, so the DP goes layer by layer of it)."""
    radix = [1 + max(st.to for st in sl) for sl in steps]
    place = np.cumprod([1] + radix[:-1])
    codes = np.arange(int(np.prod(radix)))
    digits = np.stack([(codes // place[i]) % radix[i] for i in range(len(steps))])
    return place, codes, digits, digits.sum(axis=0)


def _dp(ev: _Events, others: int | None = None) -> float:
    """Exact optimum of the relaxation (travel units, extras included): DP over the
    objects' phases (mixed radix) and the last point, layer by layer of the phase sum
    (every step raises it). ``others``, a bit mask over ``R``, fixes every object's
    branch: those in it take the other branch, the rest the direct one."""
    k = len(ev.table_goal)
    m = 2 * k + 1
    steps = [_steps(ev, i, None if others is None else bool((others >> i) & 1)) for i in range(k)]
    place, codes, digits, layer = _phases(steps)
    n_states = len(codes)
    dp = np.full((n_states, m), np.inf)
    dp[0, 0] = 0.0
    for lay in range(int(layer.max())):
        states = codes[layer == lay]
        if not len(states):
            continue
        cur = dp[states]  # (S, m)
        for i in range(k):
            d_i = digits[i, states]
            # a step that ends at F_i needs every pred[i] touched already (phase >= 1)
            ready = (digits[ev.pred[i]][:, states] >= 1).all(axis=0)
            for st in steps[i]:
                sel = d_i == st.frm
                if st.ends:
                    sel &= ready
                if not sel.any():
                    continue
                reach = (cur[sel] + ev.dist[:, st.entry]).min(axis=1)
                tgt = states[sel] + (st.to - st.frm) * place[i]
                dp[tgt, st.exit] = np.minimum(dp[tgt, st.exit], reach + st.inner)
    return float((dp[n_states - 1] + ev.home).min())


MAX_TRACKED = 8  # objects that must move for the buffer-tracking DP (memory ~ 3^n n^3)


def _buffer_extra(ev: _Events, t: int) -> np.ndarray:
    """``X[x, e]`` for the ``t``-th object of ``R`` (never carried, two own actions): how
    much more than the point events' travel ``A = d(p, e) + d(x, F)`` its two legs through
    one buffer point force, with ``e`` the entry of the event after its first action and
    ``x`` the exit of the event before its last (:func:`_dp_tracked`)."""
    k = len(ev.table_goal)
    d = ev.dist
    pi, fi = 1 + t, 1 + k + t
    a = d[pi][None, :] + d[:, fi][:, None]  # [x, e]: d(p, e) + d(x, F)
    b = d[pi, fi] + d.T  # d(p, F) + d(e, x)
    c = d[pi][:, None] + d[fi][None, :]  # d(p, x) + d(e, F)
    return np.maximum(0.0, np.maximum(b, c) - a)


def _dp_tracked(ev: _Events) -> float:
    r"""The relaxation of :func:`_dp` with one object's buffer priced at a time.

    A *never-carried* object ``t`` in the O branch with exactly two own actions walks
    ``p -> b`` and, later, ``b -> F`` through one buffer point ``b`` (nothing moves it
    in between). With ``e`` the entry point of the next event after its first action
    and ``x`` the exit point of the event before its last, the plan's walk holds the
    disjoint stretches ``p -> b -> e`` and ``x -> b -> F``; by the triangle inequality,
    pairing their four ends through ``b`` three ways, their length is at least
    ``max(d(p,e) + d(x,F), d(p,F) + d(e,x), d(p,x) + d(e,F))``, where the point events
    count only the first (events at the instant of ``t``'s first pick, such as the first
    touch of an object riding on ``t``, are ordered before ``t``'s, so that ``e`` is the
    entry of a later action). The DP keeps one such object at a time, *tracked*, with its
    ``e``: an O object with two own actions whose first action comes while none is
    tracked is tracked (a rule every plan's induced solution follows, as it depends on
    the order alone); one whose first action comes while another is tracked pays the
    point events only; an O object with three or more own actions pays ``c_pp`` twice
    (``m >= |R| + extras`` counts its third action) and is never tracked. If the last
    action comes right after the first, there is no ``e`` and nothing more is added.
    Every other object's branches are :func:`_steps`'. So the plan's induced solution is
    feasible here with a value at most its cost, and this optimum is a lower bound; it
    is never below :func:`_dp`'s (drop the additions and the third-action extras).

    An object that may be carried but starts and ends on the table (``ev.rides``) is
    tracked in the same way when its first two own actions are not separated by a ride
    (then nothing moves it between them); when they are, its first action is a *ride*
    (:func:`_ride_steps`, one extra): a job to the start cell ``p_u`` of an untouched
    object whose start stack holds one it may stand on, or a point event where a base
    may stand anywhere (an object it may stand on is between its events, or some object
    is outside ``R``). :mod:`planning.bound_buffers` proves that every ride is one of
    these (there, the case of a base moved by an object outside ``R`` costs one more
    extra, not counted here), and then the object has only its event at ``F``.
    """
    k = len(ev.table_goal)
    m = 2 * k + 1
    steps = [_steps(ev, i) for i in range(k)]
    tracked = [i for i in range(k) if ev.never_carried[i] or parkable(ev, i)]
    if not tracked:
        return _dp(ev)
    slot = {t: j for j, t in enumerate(tracked)}
    width = m + 1  # per tracked object: "e not yet seen", then e = each point
    n_tau = 1 + len(tracked) * width

    def unset(t: int) -> int:
        return 1 + slot[t] * width

    extra = {t: _buffer_extra(ev, t) for t in tracked}
    # a tracked object's O open with a third action's extra: (frm, to, entry, exit, inner)
    third = {t: _Step(0, 1, 1 + t, 1 + t, 2 * ev.cpp, False) for t in tracked}
    place, codes, digits, layer = _phases(steps)
    rides = {t: _ride_steps(ev, t, digits) for t in tracked if not ev.never_carried[t]}
    n_states = len(codes)
    dp = np.full((n_states, m, n_tau), np.inf)
    dp[0, 0, 0] = 0.0
    for lay in range(int(layer.max())):
        states = codes[layer == lay]
        if not len(states):
            continue
        cur = dp[states]  # (S, m, T)
        for i in range(k):
            d_i = digits[i, states]
            ready = (digits[ev.pred[i]][:, states] >= 1).all(axis=0)
            options: list[tuple[_Step, bool, np.ndarray | None]] = [
                (st, st.frm == 0 and st.to == 1 and i in slot, None) for st in steps[i]
            ]
            if i in slot:
                options.append((third[i], False, None))
            options.extend((st, False, allowed) for st, allowed in rides.get(i, ()))
            for st, opens_two, allowed in options:
                sel = d_i == st.frm
                if st.ends:
                    sel &= ready
                if allowed is not None:
                    sel &= allowed[states]
                if not sel.any():
                    continue
                src = cur[sel]  # (s, m, T)
                tgt = states[sel] + (st.to - st.frm) * place[i]
                step_in = ev.dist[:, st.entry][None, :, None]
                closes = i in slot and st.frm == 1
                # tau "none": stays none, or this object's first of two actions tracks it
                reach = (src[:, :, 0:1] + step_in).min(axis=1)[:, 0] + st.inner
                to_tau = unset(i) if opens_two else 0
                _relax(dp, tgt, st.exit, to_tau, reach)
                for t in tracked:
                    u = unset(t)
                    block = src[:, :, u : u + width]  # (s, m, width)
                    if not np.isfinite(block).any():  # t not open in any of these states
                        continue
                    if closes and t == i:
                        # the last action right after the first: nothing added
                        r0 = (block[:, :, 0] + ev.dist[:, st.entry][None, :]).min(axis=1)
                        # otherwise the buffer's legs: X[x, e] on top of the travel to F
                        r1 = (
                            block[:, :, 1:] + (ev.dist[:, st.entry][:, None] + extra[t])[None]
                        ).min(axis=(1, 2))
                        _relax(dp, tgt, st.exit, 0, np.minimum(r0, r1) + st.inner)
                        continue
                    # "e not yet seen": this step's entry is e
                    r0 = (block[:, :, 0] + ev.dist[:, st.entry][None, :]).min(axis=1)
                    _relax(dp, tgt, st.exit, u + 1 + st.entry, r0 + st.inner)
                    # e known: unchanged
                    r1 = (block[:, :, 1:] + step_in).min(axis=1)  # (s, m)
                    cols = u + 1 + np.arange(m)
                    prev = dp[tgt, st.exit][:, cols]
                    dp[tgt[:, None], st.exit, cols[None, :]] = np.minimum(prev, r1 + st.inner)
    return float((dp[n_states - 1] + ev.home[:, None]).min())


def _ride_steps(ev: _Events, r: int, digits: np.ndarray) -> list[tuple[_Step, np.ndarray]]:
    """The ``r``-th object's first action when a ride follows it, with the DP states
    where each may come (:mod:`planning.bound_buffers`, without the revisit): a point
    event where a base may stand anywhere (an object it may stand on is loose, phase 1,
    or some object is outside ``R``: that case's extra is not counted here), or a job to
    ``p_u`` onto the start stack of an untouched ``u``."""
    rides = ev.rides
    assert rides is not None
    pr = 1 + r
    others = [u for u in range(len(ev.table_goal)) if u != r]
    free = np.full(digits.shape[1], rides.idle)
    for u in others:
        if rides.can_bear[r, u]:
            free |= digits[u] == 1
    out = [(_Step(0, 1, pr, pr, ev.cpp, False), free)]
    for u in others:
        if rides.bears[r, u]:
            leg = ev.cpp + float(ev.dist[pr, 1 + u])
            out.append((_Step(0, 1, pr, 1 + u, leg, False), digits[u] == 0))
    return out


def _direct_order(ev: _Events, others: int) -> bool:
    """Whether the direct objects (those not in ``others``) can all be done in some
    order: no precedence cycle among them, since a direct object's one action is both
    its first touch and its final placement."""
    k = len(ev.table_goal)
    direct = [i for i in range(k) if not (others >> i) & 1]
    left = set(direct)
    while left:  # peel off the objects whose direct predecessors are all done
        free = [j for j in left if not any(i in left for i in ev.pred[j])]
        if not free:
            return False
        left.difference_update(free)
    return True


def _with_load(ev: _Events, load: LoadBound, dp: Callable[[int | None], float]) -> float:
    """The least, over the sets ``O`` of objects in the other branch (their direct
    objects in some order), of ``max(dp(O), load.travel(O) + extras of O)``, where
    ``dp(O)`` is a relaxation with the branches fixed by ``O`` and ``dp(None)`` the same
    with them free (never above any ``dp(O)``): a plan classified with ``O`` (the module
    proof) is above both (the load bound's proof: :mod:`planning.bound_load`), so every
    plan is above this."""
    k = len(ev.table_goal)
    cands = []
    for others in range(1 << k):
        if not _direct_order(ev, others):
            continue
        extra = sum(
            ev.cpp if ev.never_carried[i] else ev.extra[i] for i in range(k) if (others >> i) & 1
        )
        cands.append((load.travel(others) + extra, others))
    cands.sort()
    floor = dp(None)  # no O does better than the free choice
    best = np.inf
    for value, others in cands:
        if max(value, floor) >= best:
            break
        best = min(best, max(value, dp(others)))
    return float(max(best, floor))


def _dp_load(ev: _Events, load: LoadBound) -> float:
    """:func:`_with_load` of the plain DP."""
    return _with_load(ev, load, lambda others: _dp(ev, others))


def _relax(dp: np.ndarray, tgt: np.ndarray, exit_: int, tau: int, value: np.ndarray) -> None:
    """``dp[tgt, exit_, tau] = min(dp[tgt, exit_, tau], value)`` (``tgt`` distinct)."""
    dp[tgt, exit_, tau] = np.minimum(dp[tgt, exit_, tau], value)


def _assignment(ev: _Events, time_limit: float) -> float | None:
    """Cycle-cover relaxation as a MILP (binary arcs, the branch as a binary per object);
    returns the solver's dual bound (a valid lower bound even when it stops on time), or
    None when the solver gives none."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    k = len(ev.table_goal)
    # nodes: 0 depot (out at arm start, in at home); per object D job, O p-visit, O F-visit
    nodes: list[tuple[int, int, int, int]] = [(0, 0, -1, -1)]  # (in pt, out pt, obj, kind)
    for i in range(k):
        nodes.append((1 + i, 1 + k + i, i, 0))
        nodes.append((1 + i, 1 + i, i, 1))
        if ev.table_goal[i]:
            nodes.append((1 + k + i, 1 + k + i, i, 2))
    nn = len(nodes)
    arcs = [
        (u, v)
        for u in range(nn)
        for v in range(nn)
        # D and O nodes of one object are never both in a cover
        if u != v
        and not (u and v and nodes[u][2] == nodes[v][2] and 0 in (nodes[u][3], nodes[v][3]))
    ]
    na = len(arcs)
    nvar = na + k  # arcs, then y_i = 1 when object i takes branch D
    c = np.zeros(nvar)
    for t, (u, v) in enumerate(arcs):
        out_pt = nodes[u][1]
        c[t] = ev.home[out_pt] if v == 0 else ev.dist[out_pt, nodes[v][0]]
    const = 0.0
    for i in range(k):  # D's inner travel * y + extra * (1 - y)
        c[na + i] = ev.dist[1 + i, 1 + k + i] - ev.extra[i]
        const += ev.extra[i]
    au = np.array([u for u, _ in arcs])
    av = np.array([v for _, v in arcs])
    r_idx = [au, nn + av]  # out-degree of u, in-degree of v
    c_idx = [np.arange(na), np.arange(na)]
    vals = [np.ones(na), np.ones(na)]
    lo = np.zeros(2 * nn)
    lo[0] = lo[nn] = 1.0
    for u, (_, _, obj, kind) in enumerate(nodes[1:], start=1):
        # degree = y for D, 1 - y for the O nodes: degree - sel*y = rhs
        sel = -1.0 if kind == 0 else 1.0
        r_idx.append(np.array([u, nn + u]))
        c_idx.append(np.array([na + obj, na + obj]))
        vals.append(np.array([sel, sel]))
        lo[u] = lo[nn + u] = 0.0 if kind == 0 else 1.0
    rows = coo_matrix(
        (np.concatenate(vals), (np.concatenate(r_idx), np.concatenate(c_idx))),
        shape=(2 * nn, nvar),
    )
    cons = [LinearConstraint(rows.tocsr(), lo, lo)]
    pairs = [(i, j) for j in range(k) for i in ev.pred[j] if i < j and j in ev.pred[i]]
    if pairs:  # a swap: the two cannot both go direct
        pr = np.repeat(np.arange(len(pairs)), 2)
        pc = na + np.array(pairs).ravel()
        cut = coo_matrix((np.ones(len(pc)), (pr, pc)), shape=(len(pairs), nvar))
        cons.append(LinearConstraint(cut.tocsr(), -np.inf, 1.0))
    res = milp(
        c,
        constraints=cons,
        integrality=np.ones(nvar),
        bounds=Bounds(0, 1),
        options={"time_limit": time_limit, "disp": False},
    )
    dual = getattr(res, "mip_dual_bound", None)
    if dual is None or not np.isfinite(dual):
        if res.status == 0 and res.fun is not None:
            dual = res.fun
        else:
            return None
    return float(dual) + const


def lower_bound(
    p: Problem,
    max_exact: int = MAX_EXACT,
    time_limit: float = MILP_TIME_LIMIT,
    start: State | None = None,
) -> Bound:
    """A lower bound on the cost of every valid plan from ``start`` (default: the
    scene's start state, arm at home) under ``p``'s stacking mode and metric."""
    s = start or initial_state(p)
    h = Heuristic(p)(s)
    rem = remaining(p, s)
    if not rem:
        return Bound(h, "goal", h)  # h is exact at a goal state: the return home
    if len(rem) > max(max_exact, MAX_ASSIGNMENT):  # no relaxation runs: h(s0) alone
        return Bound(h, "heuristic", h)
    ev = _events(p, s, rem)
    parts: dict[str, float] = {}
    if len(rem) <= min(max_exact, MAX_TRACKED):
        # with the rides of objects that may be carried, and without: those objects then
        # compete for the one tracked buffer, so neither is always the higher
        parts["tracked"] = max(_dp_tracked(ev), _dp_tracked(replace(ev, rides=None)))
        load = LoadBound(p, s, rem, ev.never_carried)
        parts["load"] = _dp_load(ev, load)
        plane = isinstance(p.metric, EuclideanMetric)
        if len(rem) <= (MAX_BUFFERED if plane else MAX_BUFFERED_RING):
            parts["buffers"] = _with_load(ev, load, lambda o: buffers_dp(ev, plane, o))
        travel, method = max(parts.values()), "dp"
    elif len(rem) <= max_exact:
        travel, method = _dp(ev), "dp"
    else:
        try:
            got = _assignment(ev, time_limit)
        except (ValueError, MemoryError):
            got = None
        if got is None:
            return Bound(h, "heuristic", h)
        travel, method = got, "assignment"
    # the extras were carried in travel units: value = c_pp |R| + nu * (travel + extras)
    value = p.c_pp * len(rem) + p.nu * travel
    if value < h:
        return Bound(h, "heuristic", h)
    costs = tuple((name, p.c_pp * len(rem) + p.nu * t) for name, t in parts.items())
    return Bound(value, method, h, parts=costs)
