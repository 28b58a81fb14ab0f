"""Mean bound / cost and heuristic / cost of ``strap+ds`` plans on paper-format scenes.

Usage: ``python tools/bound_ratio.py FILE.jsonl [--count 10] [--budget 2000]``. Plans use
an expansion budget and seed 0 (repeatable, independent of the machine's load); the
bound is :func:`planning.bound.lower_bound` in the scene's own (true) metric.
"""

from __future__ import annotations

import argparse
import time

from planning import load_scene, plan
from planning.bound import lower_bound
from planning.problem import compile_problem
from planning.scene_io import iter_scene_files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--budget", type=int, default=2000)
    args = ap.parse_args()
    ids = [spec.rsplit("#", 1)[1] for spec in iter_scene_files([args.file])][: args.count]
    rows = []
    for sid in ids:
        scene = load_scene(f"{args.file}#{sid}")
        res = plan(scene, "strap+ds", budget=args.budget, seed=0, time_limit=600)
        if res.plan is None:
            print(f"#{sid}: no plan ({res.message})")
            continue
        t = time.perf_counter()
        b = lower_bound(compile_problem(scene, "ds"))
        dt = time.perf_counter() - t
        cost = res.plan.cost
        rows.append((b.value / cost, b.heuristic / cost))
        print(
            f"#{sid}: cost {cost:.4f} bound {b.value:.4f} ({b.method}, {dt:.2f} s) "
            f"h {b.heuristic:.4f} bound/cost {b.value / cost:.3f} h/cost {b.heuristic / cost:.3f}"
        )
    if rows:
        mb = sum(r[0] for r in rows) / len(rows)
        mh = sum(r[1] for r in rows) / len(rows)
        print(f"{args.file}: {len(rows)} scenes, mean bound/cost {mb:.3f}, heuristic/cost {mh:.3f}")


if __name__ == "__main__":
    main()
