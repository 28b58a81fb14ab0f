"""Probe: how much a buffer-point ("Steiner") strengthening of the bound would give.

Usage: ``python tools/steiner_probe.py FILE.jsonl --count 12 [--first 0] [--budget 2000]``
(stationary, Euclidean scenes of up to about 5 objects that must move: brute force).

:mod:`planning.bound` lets an object in its *other* branch be visited at its start and
later at its goal as two points; the buffer between is free. In a plan where such an
object is moved twice and never carried, the arm goes ``p -> b`` and later ``b -> F``
through one buffer point ``b``. This probe enumerates every branch choice and event
order of a relaxation like that one (unlike ``planning.bound``, it gives every *other*
object a visit at its goal and one extra pick-and-place, as an object that starts and
ends on the table and is never carried has), inserts a buffer point ``b_i`` after each
*other* object's first visit and before its second, places the buffer points
where the walk is shortest (Weiszfeld iterations: the walk is convex in them) and keeps
the least value.

**It is not a bound** and is not used as one: an object carried on another's move
(dynamic stacking) has two different buffer points, so a plan with a carry can cost less
than the probe (paper stationary phi 0.2 n4 #4: plan 4.319, probe 4.346). It measures
how much of the gap between ``planning.bound`` and the plans the buffer detours explain
(``docs/benchmarks/bound.md``).
"""

from __future__ import annotations

import argparse
import itertools
import math

import numpy as np

from planning import load_scene, plan
from planning.bound import _events, lower_bound
from planning.problem import Problem, compile_problem
from planning.scene_io import iter_scene_files
from planning.state import State, initial_state, remaining

Point = tuple[float, float]


def _walk_length(walk: list, iterations: int = 200) -> float:
    """Length of ``walk`` (points, and ``("b", i)`` buffer variables) with every buffer
    variable at its best place."""
    names = sorted({w[1] for w in walk if isinstance(w[0], str)})
    at = {i: np.zeros(2) for i in names}

    def pt(w) -> np.ndarray:
        return at[w[1]] if isinstance(w[0], str) else np.asarray(w, float)

    def neighbours(i: int) -> list[np.ndarray]:
        return [
            pt(walk[k + dk])
            for k in range(len(walk))
            if walk[k] == ("b", i)
            for dk in (-1, 1)
            if 0 <= k + dk < len(walk)
        ]

    for i in names:  # start at the mean of the fixed neighbours
        fixed = [
            np.asarray(walk[k + dk], float)
            for k in range(len(walk))
            if walk[k] == ("b", i)
            for dk in (-1, 1)
            if 0 <= k + dk < len(walk) and not isinstance(walk[k + dk][0], str)
        ]
        at[i] = np.mean(fixed, axis=0) if fixed else np.zeros(2)
    for _ in range(iterations):
        for i in names:
            num, den = np.zeros(2), 0.0
            for q in neighbours(i):
                dd = max(float(np.linalg.norm(at[i] - q)), 1e-9)
                num, den = num + q / dd, den + 1.0 / dd
            at[i] = num / den
    return float(sum(np.linalg.norm(pt(walk[k]) - pt(walk[k + 1])) for k in range(len(walk) - 1)))


def probe(p: Problem, s: State) -> tuple[float, tuple]:
    """The least probe value (scene metric) and the branch choice and order behind it."""
    rem = remaining(p, s)
    k = len(rem)
    start = [s.pos[i] for i in rem]
    final = [p.final_pos[i] for i in rem]
    pred = _events(p, s, rem).pred
    cpp = p.c_pp / p.nu
    best: list = [math.inf, None]

    def dist(a, b) -> float:
        return math.hypot(a[0] - b[0], a[1] - b[1])

    def dfs(branch: tuple, extra: float, seq: list, phase: tuple, weak: float, last) -> None:
        if weak + extra + dist(last, p.home) >= best[0]:
            return  # the two-point value is below the probe's: prune
        if all(ph == 2 for ph in phase):
            walk: list = [s.arm]
            for kind, i in seq:
                walk += {
                    "D": [start[i], final[i]],
                    "P": [start[i], ("b", i)],
                    "F": [("b", i), final[i]],
                }[kind]
            value = _walk_length(walk + [p.home]) + extra
            if value < best[0]:
                best[0], best[1] = value, (branch, list(seq))
            return
        for i in range(k):
            ready = all(phase[a] >= 1 for a in pred[i])
            nxt = phase[:i] + (2,) + phase[i + 1 :]
            if phase[i] == 0 and branch[i] == 0 and ready:
                d = dist(last, start[i]) + dist(start[i], final[i])
                dfs(branch, extra, seq + [("D", i)], nxt, weak + d, final[i])
            elif phase[i] == 0 and branch[i] == 1:
                one = phase[:i] + (1,) + phase[i + 1 :]
                dfs(branch, extra, seq + [("P", i)], one, weak + dist(last, start[i]), start[i])
            elif phase[i] == 1 and ready:
                dfs(branch, extra, seq + [("F", i)], nxt, weak + dist(last, final[i]), final[i])

    for branch in itertools.product((0, 1), repeat=k):  # 1: the other branch
        dfs(branch, cpp * sum(branch), [], (0,) * k, 0.0, s.arm)
    return p.c_pp * k + p.nu * best[0], best[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--count", type=int, default=12)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--budget", type=int, default=2000)
    args = ap.parse_args()
    ids = [spec.rsplit("#", 1)[1] for spec in iter_scene_files([args.file])]
    for sid in ids[args.first : args.first + args.count]:
        scene = load_scene(f"{args.file}#{sid}")
        res = plan(scene, "strap+ds", budget=args.budget, seed=0, time_limit=600)
        if res.plan is None:
            print(f"#{sid}: no plan ({res.message})")
            continue
        p = compile_problem(scene, "ds")
        value, how = probe(p, initial_state(p))
        cost, b = res.plan.cost, lower_bound(p).value
        print(
            f"#{sid}: plan {cost:.3f} ({len(res.plan.actions)} actions), bound {b:.3f} "
            f"({b / cost:.3f}), probe {value:.3f} ({value / cost:.3f}); {how}",
            flush=True,
        )


if __name__ == "__main__":
    main()
