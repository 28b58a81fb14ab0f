"""How much the planner's plans vary with its seed, beside the lower bound: per scene,
``strap+ds`` at a fixed expansion budget under seeds 0..K-1 (repeatable, independent of
the machine's load), and the mean bound / cost of seed 0 against the best seed.

    PYTHONPATH=$PWD python tools/seed_spread.py FILE.jsonl [--count 12] [--budget 1000] [--seeds 6]

A wide spread says the plans, not only the bound, leave room (docs/benchmarks/bound.md).
"""

from __future__ import annotations

import argparse

from planning import load_scene, plan
from planning.bound import lower_bound
from planning.problem import compile_problem
from planning.scene_io import iter_scene_files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--count", type=int, default=12)
    ap.add_argument("--budget", type=int, default=1000)
    ap.add_argument("--seeds", type=int, default=6)
    args = ap.parse_args()
    ids = [spec.rsplit("#", 1)[1] for spec in iter_scene_files([args.file])][: args.count]
    first, best = [], []
    for sid in ids:
        scene = load_scene(f"{args.file}#{sid}")
        bound = lower_bound(compile_problem(scene, "ds")).value
        costs = []
        for seed in range(args.seeds):
            res = plan(scene, "strap+ds", budget=args.budget, seed=seed, time_limit=600)
            costs.append(res.plan.cost if res.plan is not None else None)
        found = [c for c in costs if c is not None]
        shown = " ".join("-" if c is None else f"{c:.3f}" for c in costs)
        if not found or costs[0] is None:
            print(f"#{sid}: bound {bound:.3f}, costs {shown}")
            continue
        first.append(bound / costs[0])
        best.append(bound / min(found))
        print(
            f"#{sid}: bound {bound:.3f}, costs {shown}; bound/cost seed 0 {first[-1]:.3f}, "
            f"best {best[-1]:.3f}"
        )
    if first:
        print(
            f"{args.file}: {len(first)} scenes, mean bound/cost seed 0 "
            f"{sum(first) / len(first):.3f}, best of {args.seeds} seeds "
            f"{sum(best) / len(best):.3f}"
        )


if __name__ == "__main__":
    main()
