"""Probe: would the bound gain from tracking more than one buffered object at a time?

Usage: ``python tools/track_probe.py FILE.jsonl [--count 12] [--slots 1,2,9] [--budget 2000]``

:func:`planning.bound._dp_tracked` prices the buffer of one never-carried object at a
time (the *tracked* one). This probe runs the same relaxation with up to K objects tracked
at once, as a plain dictionary DP (slow, small scenes only): an object whose first of two
own actions comes while fewer than K are tracked is tracked. Two tracked objects never
price the same gap of the walk: when one's last action comes right after another's first,
the gap between them would be priced twice, so the DP takes the lesser of two accounts
(the closing one priced and the other no longer tracked, or the closing one unpriced).
With K = 1 it gives :func:`_dp_tracked`'s value without the rides of objects that may be
carried, which the probe predates (checked on every scene it runs: it says so when not).
"Best of all" is the mean over scenes of the largest of the shipped bound and the probe's
at each slot count (more objects tracked can lose a pricing that one slot keeps).

With ``--carried-as-parked``, an object that may ride on another (dynamic stacking) but
starts and ends on the table is priced as a never-carried one: as if its buffer were one
point. That is **not a bound** (a ride gives it two buffer points, its base's, as in
scene #4 of the stationary phi 0.2 set); it says at most how much a valid pricing of
those objects could add. It is a measurement, not part of the product's bound
(``docs/benchmarks/bound.md``, "Probes that found no slack").
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

from planning import load_scene, plan
from planning.bound import _buffer_extra, _dp_tracked, _Events, _events, _Step, _steps
from planning.heuristic import Heuristic
from planning.problem import Problem, compile_problem
from planning.scene_io import iter_scene_files
from planning.state import initial_state, remaining

Tau = tuple[tuple[int, int], ...]  # tracked objects and their ``e`` (-1: not yet seen)


def dp_slots(ev: _Events, slots: int, carried_as_parked: bool = False) -> float:
    """The tracked relaxation's optimum (travel units) with up to ``slots`` tracked; with
    ``carried_as_parked`` an object that may be carried but starts and ends on the table
    is priced as if it were never carried (not a bound: see the module's docstring)."""
    k = len(ev.table_goal)
    steps = [_steps(ev, i) for i in range(k)]
    eligible = [
        nc or (carried_as_parked and ev.extra[i] > 0) for i, nc in enumerate(ev.never_carried)
    ]
    extra = {t: _buffer_extra(ev, t) for t in range(k) if eligible[t]}
    third = {t: _Step(0, 1, 1 + t, 1 + t, 2 * ev.cpp, False) for t in range(k) if eligible[t]}
    final = tuple(max(st.to for st in steps[i]) for i in range(k))
    start: tuple[tuple[int, ...], int, Tau] = (tuple([0] * k), 0, ())
    dp = {start: 0.0}
    layers: dict[int, set] = {0: {start}}
    best = math.inf
    for layer in range(sum(final) + 1):
        for state in layers.get(layer, ()):
            phases, x, tau = state
            value = dp[state]
            if phases == final:
                best = min(best, value + float(ev.home[x]))
                continue
            for i in range(k):
                options = [(st, st.frm == 0 and st.to == 1 and eligible[i]) for st in steps[i]]
                if eligible[i]:
                    options.append((third[i], False))
                for st, opens in options:
                    if phases[i] != st.frm:
                        continue
                    if st.ends and any(phases[a] < 1 for a in ev.pred[i]):
                        continue
                    v = value + float(ev.dist[x, st.entry]) + st.inner
                    nxt = list(phases)
                    nxt[i] = st.to
                    for add, kept in _successors(tau, i, st, eligible[i], x, extra):
                        if opens and len(tau) < slots:
                            kept = [*kept, (i, -1)]
                        key = (tuple(nxt), st.exit, tuple(sorted(kept)))
                        if v + add < dp.get(key, math.inf):
                            dp[key] = v + add
                            layers.setdefault(layer + st.to - st.frm, set()).add(key)
    return best


def _successors(tau: Tau, i: int, st: _Step, eligible: bool, x: int, extra: dict):
    """What a step of object ``i`` (entered from point ``x``) adds and which tracked
    objects it leaves: ``i``'s own closing prices its buffer, and every other tracked
    object still waiting for its ``e`` gets this step's entry. When both happen, the gap
    before this step would be priced twice, so there are two accounts (the DP takes the
    lesser): ``i`` priced and those others no longer tracked, or ``i`` unpriced."""
    closes = eligible and st.frm == 1
    mine = [e for t, e in tau if t == i and closes]
    others = [(t, e) for t, e in tau if not (t == i and closes)]
    waiting = [t for t, e in others if e == -1]
    passed = [(t, st.entry if e == -1 else e) for t, e in others]
    if not mine or mine[0] == -1:
        return [(0.0, passed)]
    priced = float(extra[i][x, mine[0]])
    if not waiting:
        return [(priced, passed)]
    return [(priced, [(t, e) for t, e in others if e != -1]), (0.0, passed)]


def bound_slots(p: Problem, slots: int, carried_as_parked: bool = False) -> tuple[float, float]:
    """This probe's bound with ``slots`` tracked, and ``_dp_tracked``'s without rides
    (same units)."""
    s = initial_state(p)
    h = Heuristic(p)(s)
    rem = remaining(p, s)
    ev = _events(p, s, rem)

    def value(travel: float) -> float:
        return max(h, p.c_pp * len(rem) + p.nu * travel)

    # the shipped DP also prices the rides of objects that may be carried; this probe
    # (older) does not, so it is compared with the shipped DP without them
    return value(dp_slots(ev, slots, carried_as_parked)), value(
        _dp_tracked(replace(ev, rides=None))
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--count", type=int, default=12)
    ap.add_argument("--slots", default="1,2,9")
    ap.add_argument("--budget", type=int, default=2000)
    ap.add_argument("--carried-as-parked", action="store_true")
    args = ap.parse_args()
    slots = [int(v) for v in args.slots.split(",")]
    ids = [spec.rsplit("#", 1)[1] for spec in iter_scene_files([args.file])][: args.count]
    sums = dict.fromkeys(slots, 0.0)
    best = 0.0
    shipped = 0.0
    n = 0
    for sid in ids:
        scene = load_scene(f"{args.file}#{sid}")
        res = plan(scene, "strap+ds", budget=args.budget, seed=0, time_limit=600)
        if not res.solved or res.plan is None:
            continue
        p = compile_problem(scene)
        cost = res.plan.cost
        cells = []
        top = 0.0
        for k in slots:
            got, tracked = bound_slots(p, k, args.carried_as_parked)
            top = max(top, got)
            if k == 1 and not args.carried_as_parked and abs(got - tracked) > 1e-9:
                print(f"#{sid}: one slot gives {got:.4f}, _dp_tracked {tracked:.4f}")
            sums[k] += got / cost
            cells.append(f"{k} slot(s) {got / cost:.3f}")
        shipped += tracked / cost
        best += max(tracked, top) / cost
        n += 1
        print(
            f"#{sid}: cost {cost:.3f}, shipped bound / cost {tracked / cost:.3f}; "
            + ", ".join(cells)
        )
    means = ", ".join(f"{k} slot(s) {v / n:.4f}" for k, v in sums.items())
    print(
        f"{args.file}: {n} scenes, mean bound / cost: shipped {shipped / n:.4f}; {means}; "
        f"best of all {best / n:.4f}"
    )


if __name__ == "__main__":
    main()
