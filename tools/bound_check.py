"""The lower bound against the true optimum on many random tiny scenes: the check behind
``planning.bound._dp_tracked`` (its figures are in ``docs/benchmarks/bound.md``).

    PYTHONPATH=$PWD python tools/bound_check.py [--objects 3] [--seeds 0 100]

Each seed draws a scene of random classes, start and goal cells (and, sometimes, a start
or a goal stack) on a 3 x 3 grid for three objects, 3 x 4 for four; each is solved
exactly by the test suite's exhaustive search (``tests.planning.helpers.optimal_costs``,
so run it from the checkout) in both metrics and under DS, SS and NS. It prints any
scene whose bound exceeds its optimum (there must be none) and how many scenes the
buffer-tracking DP bounds tighter than the plain one. With ``--states N`` it also checks
the shipped bound (``lower_bound``, the load bound included) from the start and from N
other reachable states of each scene (any arm position and stack) against their exact
cost-to-go. Four objects take about 15 s a scene.
"""

from __future__ import annotations

import argparse
import random

from planning.bound import _dp, _dp_tracked, _events, lower_bound
from planning.problem import compile_problem
from planning.scene import Scene, check_scene
from planning.state import initial_state, remaining
from tests.planning.helpers import obj, optimal_costs, tiny_scene

CLASSES = ["spoon", "fork", "apple", "pear", "paper-cup", "bowl", "basket", "box"]


def random_scene(seed: int, mode: str, k: int) -> Scene:
    """``k`` objects of random classes, start and goal cells on a small grid; maybe a
    start stack (the first on the second) and, from three objects, a goal stack (the
    last on one of the others); a draw the catalogue's rules refuse is drawn again."""
    rng = random.Random(seed)
    grid = (3, 3) if k <= 3 else (3, 4)
    while True:
        cells = [(x, y) for x in range(grid[0]) for y in range(grid[1])]
        start, goal = rng.sample(cells, k), rng.sample(cells, k)
        classes = [rng.choice(CLASSES) for _ in range(k)]
        names = [f"{c}-{j}" for j, c in enumerate(classes)]
        starts: list = list(start)
        goals: list = list(goal)
        if rng.random() < 0.4:
            starts[0] = names[1]
        if k >= 3 and rng.random() < 0.4:
            goals[k - 1] = names[rng.randrange(k - 1)]
        objs = [obj(names[j], classes[j], starts[j], goals[j]) for j in range(k)]
        scene = tiny_scene(objs, grid=grid, mode=mode, name=f"random-{k}-{seed}")
        if not check_scene(scene):
            return scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, default=3, choices=(2, 3, 4))
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 100), metavar=("FROM", "TO"))
    ap.add_argument(
        "--states",
        type=int,
        default=0,
        help="also check the shipped bound from this many other reachable states a scene",
    )
    args = ap.parse_args()
    scenes = tighter = above = states = by_load = 0
    for seed in range(*args.seeds):
        for mode in ("stationary", "mobile"):
            scene = random_scene(seed, mode, args.objects)
            for stacking in ("ds", "ss", "ns"):
                p = compile_problem(scene, stacking)
                s = initial_state(p)
                rem = remaining(p, s)
                if not rem:
                    continue
                table = optimal_costs(p)
                opt = table[s.key][1]
                if opt == float("inf"):
                    continue
                ev = _events(p, s, rem)
                plain = p.c_pp * len(rem) + p.nu * _dp(ev)
                tracked = p.c_pp * len(rem) + p.nu * _dp_tracked(ev)
                scenes += 1
                tighter += tracked > plain + 1e-9
                if tracked > opt + 1e-9:
                    above += 1
                    print(f"ABOVE THE OPTIMUM: seed {seed} {mode} {stacking}: {tracked} > {opt}")
                others = list(table.values())
                random.Random(seed).shuffle(others)
                for st, cost in [(s, opt), *others[: args.states]]:
                    left = remaining(p, st)
                    if not left or cost == float("inf"):
                        continue
                    b = lower_bound(p, start=st)
                    dp_only = p.c_pp * len(left) + p.nu * _dp_tracked(_events(p, st, left))
                    states += 1
                    by_load += b.value > max(dp_only, b.heuristic) + 1e-9
                    if b.value > cost + 1e-9:
                        above += 1
                        print(f"ABOVE THE OPTIMUM: seed {seed} {mode} {stacking} {st.key}: {b}")
    print(
        f"{scenes} scenes of {args.objects} objects (seeds {args.seeds[0]}..{args.seeds[1] - 1}): "
        f"{above} bounded above the optimum, {tighter} tighter with the buffer tracking; "
        f"the shipped bound at {states} states: {by_load} tighter with the load bound"
    )


if __name__ == "__main__":
    main()
