r"""Every buffer of a never-carried object priced at once (small scenes).

A companion of :mod:`planning.bound` (docs/architecture.md, "Lower bound"). Its DP sees
an object put aside as two point events, at its start and at its goal, and prices the
walk through the buffer for one such object at a time (``_dp_tracked``). When a plan
puts several aside, the others' detours are free there. This DP prices them all.

**The relaxation.** As in :mod:`planning.bound` (the same branches, extras and
precedence), except that a *never-carried* object (SS or NS, or under DS one that can
stand on no object) may take the *buffered* branch: two own actions, a job from ``p_i``
to a buffer point ``b_i`` and a later job from ``b_i`` to ``F_i`` (``c_pp`` more); a
never-carried object with three or more own actions keeps the point events with two
extras. The tour pays ``d`` between an event's exit and the next one's entry, and for
each buffered object the least, over ``b``, of the terms that hold ``b_i``
(:func:`weber`, exact): its two jobs' legs ``d(p, b) + d(b, F)``, the stretch
``d(b, n)`` to the entry ``n`` of the event after its first job, and ``d(x, b)`` from
the exit ``x`` of the event before its second. A stretch from one buffer point straight
to another counts zero.

**Validity.** Take any valid plan and classify its objects as :mod:`planning.bound`
does; call *buffered* a never-carried object of the other branch with exactly two own
actions. Nothing moves it between them (it is never carried), so the first puts it at a
point ``b_i`` and the second picks it there: its two actions are jobs ``p_i -> b_i`` and
``b_i -> F_i``. The other events are those of the module proof, ordered by time (events
at one instant as there). Every job is an action of the plan and no action is two jobs
(an action is own for one object); the walk between two consecutive events is a
stretch of the plan's walk disjoint from the others, at least ``d`` between its ends.
Each term of the walk is counted once, in the tour or in one buffer's terms, or
dropped; so the plan's walk is at least this relaxation's value for its own branches,
order and buffer points, and hence at least its optimum. The actions are counted as in
:mod:`planning.bound`. The DP is exact over orders and branches.

The state holds, for every buffered object between its two jobs, the entry of the event
that followed its first job, so it grows with the number of such objects at once:
:data:`MAX_BUFFERED` objects that must move at most.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from planning.bound import _Events

MAX_BUFFERED = 6  # objects that must move: states grow as (2k)^(buffers open at once)

_NONE = -1  # a buffered object's neighbour left out (another buffer point)
_PENDING = -2  # its first job was the last event: the next event's entry is not known yet

# an object's phase: untouched, between two point events, done, between two jobs
_UNTOUCHED, _POINT, _DONE, _BUFFERED = 0, 1, 2, 3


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


def _through(ev: _Events, idx: list[int], plane: bool) -> float:
    """:func:`weber` over the points of ``idx`` that are not ``_NONE``: the walk's terms
    that hold one buffer point."""
    return weber(ev, [q for q in idx if q != _NONE], plane)


def _stretch(
    ev: _Events, plane: bool, i: int, kind: str, last: int, entry: int, open_n: dict
) -> tuple[dict, float]:
    """How the stretch from the last exit to the entry of an event of the ``i``-th object
    counts (and, for its second job, its buffer's terms): the open buffers' next entries
    after it and the travel it adds.

    From a buffer point ``b_j`` to a fixed point the stretch is ``j``'s term ``d(b_j,
    n)``, counted when ``j`` closes; from ``b_j`` straight to ``b_i`` it counts zero."""
    k = len(ev.table_goal)
    m = len(ev.pts)
    pi, fi = 1 + i, 1 + k + i
    n_of = dict(open_n)
    cost = 0.0
    if last < m and entry < m:
        cost = float(ev.dist[last, entry])
    elif last >= m and entry < m:
        n_of[last - m] = entry
    if kind == "open":
        n_of[i] = _PENDING
        return n_of, cost
    if kind != "close":
        return n_of, cost
    n = n_of.pop(i)
    if n == _PENDING:  # its second job right after its first: d(p, b) + d(b, F)
        return n_of, cost + float(ev.dist[pi, fi])
    if last < m:
        return n_of, cost + _through(ev, [pi, fi, n, last], plane)
    n_of[last - m] = _NONE  # from b_j straight to b_i: that stretch counts zero
    return n_of, cost + _through(ev, [pi, fi, n], plane)


def _moves(ev: _Events, i: int, ph: int, ready: bool) -> list[tuple[int, int, float, int, str]]:
    """The ``i``-th object's next events from phase ``ph``: entry, exit (``m + i`` for
    its buffer point), inner travel (extras included), new phase, kind."""
    k = len(ev.table_goal)
    m = len(ev.pts)
    pi, fi = 1 + i, 1 + k + i
    out: list[tuple[int, int, float, int, str]] = []
    if ph == _UNTOUCHED:
        if ready:  # direct: one job, which puts it at F_i for good
            out.append((pi, fi, float(ev.dist[pi, fi]), _DONE, "job"))
        if ev.never_carried[i]:  # buffered (two own actions), or three or more: two extras
            out.append((pi, m + i, ev.cpp, _BUFFERED, "open"))
            out.append((pi, pi, 2 * ev.cpp, _POINT, "point"))
        elif ev.table_goal[i]:
            out.append((pi, pi, ev.extra[i], _POINT, "point"))
        else:  # a stack goal in the other branch: the visit to p_i only
            out.append((pi, pi, ev.extra[i], _DONE, "point"))
    elif ph == _POINT and ready:
        out.append((fi, fi, 0.0, _DONE, "point"))
    elif ph == _BUFFERED and ready:
        out.append((m + i, fi, 0.0, _DONE, "close"))
    return out


def buffers_dp(ev: _Events, plane: bool) -> float:
    """The optimum of the relaxation (travel units, extras included; ``plane``: the
    metric is Euclidean, else a ring): a DP over every object's phase, the last exit (a
    point, or ``m + i`` for the ``i``-th object's buffer point) and the open buffers'
    next entries, by layers of progress (one for a first event, two for a job)."""
    k = len(ev.table_goal)
    layers: list[dict] = [{} for _ in range(2 * k + 1)]
    layers[0][((_UNTOUCHED,) * k, 0, ())] = 0.0
    best = float("inf")
    for lay in range(2 * k + 1):
        for (phase, last, opens), value in layers[lay].items():
            if all(ph == _DONE for ph in phase):
                best = min(best, value + float(ev.home[last]))
                continue
            open_n = dict(opens)
            for i in range(k):
                if phase[i] == _DONE:
                    continue
                ready = all(phase[a] != _UNTOUCHED for a in ev.pred[i])
                for entry, exit_, inner, new, kind in _moves(ev, i, phase[i], ready):
                    gain = 2 if phase[i] == _UNTOUCHED and new == _DONE else 1
                    n_of, cost = _stretch(ev, plane, i, kind, last, entry, open_n)
                    key = (phase[:i] + (new,) + phase[i + 1 :], exit_, tuple(sorted(n_of.items())))
                    total = value + inner + cost
                    got = layers[lay + gain].get(key)
                    if got is None or total < got:
                        layers[lay + gain][key] = total
    return best
