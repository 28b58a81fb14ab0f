r"""Every buffer priced at once, and the rides of objects that may be carried (small scenes).

A companion of :mod:`planning.bound` (docs/architecture.md, "Lower bound"). Its DP sees
an object put aside as two point events, at its start and at its goal, and prices the
walk through the buffer for one never-carried object at a time (``_dp_tracked``). When a
plan puts several aside, the others' detours are free there; and an object that may be
carried travels free between its two events. This DP prices both.

**The relaxation.** As in :mod:`planning.bound` (the same branches, extras and
precedence), except for two kinds of objects of ``R`` in the other branch:

- a *never-carried* object (SS or NS, or under DS one that can stand on no object), and
  a *parkable* one (under DS, one that may be carried but starts and ends on the table),
  may take the *buffered* branch: two own actions, a job from ``p_i`` to a buffer point
  ``b_i`` and a later job from ``b_i`` to ``F_i`` (``c_pp`` more); or keep the point
  events with two extras (*three or more* own actions);
- a parkable object may instead be *ridden* (one extra): its first action is a point
  event at ``p_i`` when a base that may stand anywhere is at hand (a *loose* object it
  may stand on: touched, and in a phase where it may not yet be where it ends; or one
  outside ``R`` it may stand on while some object is loose; or once an object outside
  ``R`` has moved). Otherwise it is a job from ``p_i`` to ``p_u``, onto the start stack
  of an untouched object ``u`` that holds one it may stand on and on which nothing waits
  yet, after which it *waits* for ``u``'s first event; or, where some object is outside
  ``R``, a point event with one more extra, counted once for the whole tour (an object
  outside ``R`` moves). When ``u``'s first event is its direct job, the waiting object is
  *revisited* at ``F_u`` afterwards: a job ``F_u -> F_i`` (its last action), or, when
  another object is loose or outside ``R``, a point event at ``F_u`` and later one at
  ``F_i``. When ``u``'s first event is any other, the waiting object keeps only its
  event at ``F_i``.

The tour pays ``d`` between an event's exit and the next one's entry, and for each
buffered object the least, over ``b``, of the terms that hold ``b_i`` (:func:`weber`,
exact): its two jobs' legs ``d(p, b) + d(b, F)``, the stretch ``d(b, n)`` to the entry
``n`` of the event after its first job, and ``d(x, b)`` from the exit ``x`` of the event
before its second. A stretch from one buffer point straight to another counts zero.

**Validity.** Take any valid plan and classify its objects as :mod:`planning.bound`
does. An object of the other branch that is never carried or parkable has two own
actions or more, and the first is its first touch (it starts on the table). Call it
*ridden* if an action not its own moves it between its first two own actions (only a
parkable one can be), *buffered* if not and it has exactly two, and *three or more*
otherwise. A buffered object is not moved between its two actions, so the first puts
it at a point ``b_i`` and the second, its last, picks it there and puts it at ``F_i``:
jobs ``p_i -> b_i`` and ``b_i -> F_i``.

A ridden object ``r``: its first action puts it on top of some ``w`` at a cell ``b``;
the next action ``C`` that moves it picks, at ``b``, an object ``c`` that is ``w`` or
below it. If the plan holds an action of an object outside ``R``, the extra case applies
(one such action, counted once). Otherwise ``C`` is ``c``'s own action, so ``c`` is in
``R``, and an object outside ``R`` never changes its base. If ``c`` is untouched when
``r`` is put down, its stack has not moved since the start: ``w`` was put there since
(by its own action, so ``w`` is in ``R``, touched, and ``C`` moves it later: loose), or
``w`` is in ``c``'s start stack, ``b = p_c`` and ``c``'s first event is ``C``, later:
the wait. (Then no other object waits on ``c``: one that does stands on ``c``'s stack
until ``c`` moves, so ``w`` would be it or above it.) If ``w`` is not in ``c``'s start
stack, take the lowest object above ``c`` that was put there since: its base never moved,
so its own action put it there, it is in ``R``, touched, and ``C`` moves it later: it is
loose, and ``w`` is it (in ``R`` and loose) or above it and outside ``R`` (an object of
``R`` above it was moved too, so loose: the first case). If ``c`` is touched, it is
loose (``C`` moves it later); ``w`` is ``c``, or above it and touched (an untouched ``w``
would still stand on what it stood on at the start, untouched too), so loose, or outside
``R`` with a loose ``c``. When ``C`` is ``u = c``'s direct job it puts ``r`` at ``F_u``,
and the next action that moves ``r`` picks at ``F_u`` (the stack's cell): ``r``'s own
(its last: the job to ``F_i``; or not: then ``r`` has three own actions, and the point
events with two extras, offered from the start, price it no higher by the triangle
inequality), or one of an object between ``u`` and ``r``, which ``C`` moved, so loose
then, or outside ``R``.

Where a base that may stand anywhere is at hand, the DP offers only the point event: it
is no dearer than the job to ``p_u`` (triangle inequality) or the one more extra (the
flag, once set, only adds options), so the least is kept.

The other events are those of the module proof, ordered by time (events at one instant
as there, and a ridden object's first action after the first touches it makes). Every
job is an action of the plan and no action is two jobs (an action is own for one
object); the walk between two consecutive events is a stretch of the plan's walk
disjoint from the others, at least ``d`` between its ends. Each term of the walk is
counted once, in the tour or in one buffer's terms, or dropped; so the plan's walk is
at least this relaxation's value for its own branches, order and buffer points, and
hence at least its optimum. The actions are counted as in :mod:`planning.bound`, plus a
third own action where counted, plus one action of an object outside ``R`` (its own, so
no object of ``R``'s). The DP is exact over orders and branches.

The state holds, for every buffered object between its two jobs, the entry of the event
that followed its first job, so it grows with the number of such objects at once:
:data:`MAX_BUFFERED` objects that must move at most.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from planning.bound import _Events
    from planning.problem import Problem
    from planning.state import State

MAX_BUFFERED = 6  # objects that must move: states grow as (2k)^(buffers open at once)
# on the ring (the mobile robot) the load bound is higher from 6 objects on (5-6 s a scene
# there for nothing); up to 5 this adds about 0.003 of the cost
MAX_BUFFERED_RING = 5

_NONE = -1  # a buffered object's neighbour left out (another buffer point)
_PENDING = -2  # its first job was the last event: the next event's entry is not known yet
_SHUT = -3  # not between its two jobs

# an object's phase: untouched, between two point events, done, between two jobs, and
# done with a stack goal in the other branch (visited at p_i only, then anywhere)
_UNTOUCHED, _POINT, _DONE, _BUFFERED, _VISITED = 0, 1, 2, 3, 4
_FINISHED = (_DONE, _VISITED)
# ridden: put on the start stack of the u-th object, until that one's first event (wait),
# then, carried by its direct job, to be fetched again at F_u (revisit)
_WAIT, _REVISIT = 16, 32  # + u


# an event: entry, exit, inner travel (extras included), new phase, kind, object outside
# R moved
_Move = tuple[int, int, float, int, str, bool]


def _loose(ph: int) -> bool:
    """Touched, in a phase where it may not yet be where it ends (a visited stack goal
    may already be): a base that may stand anywhere."""
    return ph in (_POINT, _BUFFERED, _VISITED) or ph >= _WAIT


@dataclass(frozen=True)
class Rides:
    """Where the objects of ``R`` that may ride can be put on a base (indices into ``R``;
    :func:`_rides`)."""

    parkable: list[bool]  # starts and ends on the table (may ride when not never carried)
    can_bear: np.ndarray  # (k, k): the ``u``-th object is one the ``i``-th may stand on
    bears: np.ndarray  # (k, k): the start stack of the ``u``-th holds one ``i`` may stand on
    idle: bool  # some object is outside ``R``
    idle_bears: np.ndarray  # (k,): some object outside ``R`` is one ``i`` may stand on


def ride_data(p: Problem, s: State, rem: list[int]) -> Rides:
    """:class:`Rides` of state ``s``."""
    from planning.state import root_of

    in_r = set(rem)
    idle = [w for w in range(p.n) if w not in in_r]
    can = p.can_stack.astype(bool)
    roots = np.array([root_of(s, w) for w in range(p.n)])
    same_stack = roots[rem][:, None] == roots[None, :]  # (k, n): [u, w] w in u's stack
    return Rides(
        parkable=[s.below[i] == -1 and p.goal_below[i] == -1 for i in rem],
        can_bear=can[np.ix_(rem, rem)],
        bears=(can[rem][:, None, :] & same_stack[None, :, :]).any(axis=2),
        idle=bool(idle),
        idle_bears=np.asarray(can[np.ix_(rem, idle)].any(axis=1)),
    )


def _segments_cross(a, b, c, d) -> bool:
    """Whether the closed segments ``ab`` and ``cd`` of the plane share a point."""

    def orient(p, q, r) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def on(p, q, r) -> bool:  # r on segment pq, given collinear
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(
            p[1], q[1]
        )

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return any(
        o == 0 and on(p, q, r)
        for o, p, q, r in ((o1, a, b, c), (o2, a, b, d), (o3, c, d, a), (o4, c, d, b))
    )


def _angle_below_120(opposite: float, s1: float, s2: float) -> bool:
    """Whether the angle between sides ``s1`` and ``s2`` (facing ``opposite``) is below
    120 degrees: ``opposite^2 < s1^2 + s2^2 + s1 s2``."""
    return opposite * opposite < s1 * s1 + s2 * s2 + s1 * s2


def weber(ev: _Events, idx: list[int], plane: bool) -> float:
    """``min_b`` of the sum of ``d(b, q)`` over the points ``idx`` (one to four), exactly.

    On the ring the least is at one of the points (each term is linear between a point
    and its antipode, where it bends down). In the plane it is at one of the points, or,
    for three, at the Fermat-Torricelli point when every angle is below 120 degrees, or,
    for four, where the two segments of a pairing cross (the value is then that
    pairing's length). Each candidate's value is the sum at a real point, so the least
    over the candidates is the minimum itself.
    """
    d = ev.dist
    best = min(float(sum(d[q, r] for r in idx)) for q in idx)
    if not plane or len(idx) < 3:
        return best
    pts = [ev.pts[q] for q in idx]
    if len(idx) == 3:
        a, b, c = float(d[idx[1], idx[2]]), float(d[idx[0], idx[2]]), float(d[idx[0], idx[1]])
        (x0, y0), (x1, y1), (x2, y2) = pts
        area = 0.5 * abs((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0))
        angles_ok = all(
            _angle_below_120(s1, s2, s3) for s1, s2, s3 in ((a, b, c), (b, c, a), (c, a, b))
        )
        if area > 0 and angles_ok:
            best = min(best, ((a * a + b * b + c * c) / 2 + 2 * 3**0.5 * area) ** 0.5)
        return best
    for (u, v), (w, z) in (((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2))):
        if _segments_cross(pts[u], pts[v], pts[w], pts[z]):
            best = min(best, float(d[idx[u], idx[v]] + d[idx[w], idx[z]]))
    return best


def _through(ev: _Events, idx: tuple[int, ...], plane: bool, memo: dict) -> float:
    """:func:`weber` over the points of ``idx`` that are not ``_NONE``: the walk's terms
    that hold one buffer point (``memo``: the values found so far, by ``idx``)."""
    got = memo.get(idx)
    if got is None:
        got = memo[idx] = weber(ev, [q for q in idx if q != _NONE], plane)
    return got


def _with(opens: tuple[int, ...], i: int, value: int) -> tuple[int, ...]:
    return opens[:i] + (value,) + opens[i + 1 :]


def _stretch(
    ev: _Events,
    plane: bool,
    i: int,
    kind: str,
    last: int,
    entry: int,
    opens: tuple[int, ...],
    memo: dict,
) -> tuple[tuple[int, ...], float]:
    """How the stretch from the last exit to the entry of an event of the ``i``-th object
    counts (and, for its second job, its buffer's terms): the open buffers' next entries
    after it (per object, ``_SHUT`` when not open) and the travel it adds.

    From a buffer point ``b_j`` to a fixed point the stretch is ``j``'s term ``d(b_j,
    n)``, counted when ``j`` closes; from ``b_j`` straight to ``b_i`` it counts zero."""
    k = len(ev.table_goal)
    m = len(ev.pts)
    pi, fi = 1 + i, 1 + k + i
    cost = 0.0
    if last < m and entry < m:
        cost = float(ev.dist[last, entry])
    elif last >= m and entry < m:
        opens = _with(opens, last - m, entry)
    if kind == "open":
        return _with(opens, i, _PENDING), cost
    if kind != "close":
        return opens, cost
    n = opens[i]
    opens = _with(opens, i, _SHUT)
    if n == _PENDING:  # its second job right after its first: d(p, b) + d(b, F)
        return opens, cost + float(ev.dist[pi, fi])
    if last < m:
        return opens, cost + _through(ev, (pi, fi, n, last), plane, memo)
    opens = _with(opens, last - m, _NONE)  # from b_j straight to b_i: that counts zero
    return opens, cost + _through(ev, (pi, fi, n), plane, memo)


def _moves(ev: _Events, i: int, phase: tuple[int, ...], flag: bool) -> list[_Move]:
    """The ``i``-th object's next events from the phases ``phase`` (``flag``: an object
    outside ``R`` was moved): entry, exit (``m + i`` for its buffer point), inner travel
    (extras included), its new phase, kind, and whether it moves an object outside ``R``
    (one extra, counted once)."""
    k = len(ev.table_goal)
    m = len(ev.pts)
    pi, fi = 1 + i, 1 + k + i
    ph = phase[i]
    ready = all(phase[a] != _UNTOUCHED for a in ev.pred[i])
    out: list[_Move] = []
    if ph == _UNTOUCHED:
        if ready:  # direct: one job, which puts it at F_i for good
            out.append((pi, fi, float(ev.dist[pi, fi]), _DONE, "job", flag))
        if ev.never_carried[i] or parkable(ev, i):
            # buffered (two own actions, never moved between), or three or more: two extras
            out.append((pi, m + i, ev.cpp, _BUFFERED, "open", flag))
            out.append((pi, pi, 2 * ev.cpp, _POINT, "point", flag))
            if not ev.never_carried[i]:  # its first placement ridden: one extra
                out.extend(_rides(ev, i, phase, flag))
        elif ev.table_goal[i]:
            out.append((pi, pi, ev.extra[i], _POINT, "point", flag))
        else:  # a stack goal in the other branch: the visit to p_i only; then anywhere
            out.append((pi, pi, ev.extra[i], _VISITED, "point", flag))
    elif ph == _POINT and ready:
        out.append((fi, fi, 0.0, _DONE, "point", flag))
    elif ph == _BUFFERED and ready:
        out.append((m + i, fi, 0.0, _DONE, "close", flag))
    elif ph >= _REVISIT:  # fetched where its base put it down, at F_u: its last action
        # (not its last: three own actions, which the two-extra point events price lower)
        fu = 1 + k + ph - _REVISIT
        if ready:
            out.append((fu, fi, float(ev.dist[fu, fi]), _DONE, "job", flag))
        others = any(_loose(q) for u, q in enumerate(phase) if u != i)
        if flag or others or (ev.rides is not None and ev.rides.idle):
            out.append((fu, fu, 0.0, _POINT, "point", flag))  # or ridden on again
    return out


def parkable(ev: _Events, i: int) -> bool:
    """Whether the ``i``-th object starts and ends on the table (with rides priced): when
    it may be carried too, its other branch splits into buffered, three actions, and
    ridden (the module proof)."""
    return ev.rides is not None and ev.rides.parkable[i]


def _rides(ev: _Events, r: int, phase: tuple[int, ...], flag: bool) -> list[_Move]:
    """The ``r``-th object's first action when a ride follows it (one extra): onto a base
    that may stand anywhere (point event), onto the start stack of an untouched object
    ``u`` (a job to ``p_u``; it waits for ``u``'s first event), or onto a base that an
    object outside ``R`` moves (one more extra)."""
    rides = ev.rides
    assert rides is not None
    pr = 1 + r
    loose = [u for u, ph in enumerate(phase) if u != r and _loose(ph)]
    if flag or any(rides.can_bear[r, u] for u in loose) or (loose and rides.idle_bears[r]):
        return [(pr, pr, ev.cpp, _POINT, "ride", flag)]
    out: list[_Move] = [
        (pr, 1 + u, ev.cpp + float(ev.dist[pr, 1 + u]), _WAIT + u, "ride", flag)
        for u, ph in enumerate(phase)
        # the start stack's top is free: nothing waits on it (that would be the top)
        if u != r and ph == _UNTOUCHED and rides.bears[r, u] and _WAIT + u not in phase
    ]
    if rides.idle:
        out.append((pr, pr, 2 * ev.cpp, _POINT, "ride", True))
    return out


def buffers_dp(ev: _Events, plane: bool, others: int | None = None) -> float:
    """The optimum of the relaxation (travel units, extras included; ``plane``: the
    metric is Euclidean, else a ring): a DP over every object's phase, the last exit (a
    point, or ``m + i`` for the ``i``-th object's buffer point), the open buffers' next
    entries and whether an object outside ``R`` was moved, by layers of progress (one
    per event, two for a job from the start). ``others``, a bit mask over ``R``, fixes
    every object's branch: those in it take any but the direct one, the rest that one."""
    k = len(ev.table_goal)
    layers: list[dict] = [{} for _ in range(3 * k + 1)]
    layers[0][((_UNTOUCHED,) * k, 0, (_SHUT,) * k, False)] = 0.0
    best = float("inf")
    memo: dict = {}  # weber by point set
    moves: dict = {}  # _moves by (object, phases, flag)
    for lay in range(3 * k + 1):
        for (phase, last, opens, flag), value in layers[lay].items():
            if all(ph in _FINISHED for ph in phase):
                best = min(best, value + float(ev.home[last]))
                continue
            for i in range(k):
                if phase[i] in _FINISHED:
                    continue
                got_moves = moves.get((i, phase, flag))
                if got_moves is None:
                    got_moves = _moves(ev, i, phase, flag)
                    if others is not None and phase[i] == _UNTOUCHED:
                        direct = not (others >> i) & 1
                        got_moves = [mv for mv in got_moves if (mv[3] == _DONE) == direct]
                    moves[i, phase, flag] = got_moves
                for entry, exit_, inner, new, kind, new_flag in got_moves:
                    gain = 2 if phase[i] == _UNTOUCHED and new == _DONE else 1
                    n_of, cost = _stretch(ev, plane, i, kind, last, entry, opens, memo)
                    ph = list(phase)
                    ph[i] = new
                    if phase[i] == _UNTOUCHED:  # its first event carries who waits on it
                        lift = _REVISIT + i if kind == "job" else _POINT
                        ph = [lift if q == _WAIT + i else q for q in ph]
                    key = (tuple(ph), exit_, n_of, new_flag)
                    total = value + inner + cost
                    got = layers[lay + gain].get(key)
                    if got is None or total < got:
                        layers[lay + gain][key] = total
    return best
