"""Per-scene planner figures for before / after comparisons of a planner change (issue 14):
one line per scene, ``strap+ds`` seed 0, one process, scenes in order.

    python -m tools.plan_check --time-limit 10 SCENES...   # first plan s, first cost, cost
    python -m tools.plan_check --budget 2 SCENES...        # cost and a hash of the plan

With ``--budget`` the run is repeatable (no deadline anywhere, the final refinement
included), so two versions of the planner may be diffed line by line: a pure speed-up
must give the same hashes. With ``--time-limit`` the figures depend on the machine's load;
compare versions run one after the other. Run it from the root of the checkout under test.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import sys
import time

from planning.api import plan
from planning.scene_io import iter_scenes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="+", help="scene files, .jsonl files or folders")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--time-limit", type=float, help="wall seconds per scene")
    g.add_argument("--budget", type=int, help="expansions per scene (repeatable)")
    ap.add_argument("--planner", default="strap+ds")
    args = ap.parse_args(argv)
    t0 = time.process_time()
    firsts: list[float] = []
    costs: list[float] = []
    for spec, scene in iter_scenes(args.scenes):
        if args.budget is not None:
            r = plan(scene, args.planner, time_limit=1e9, seed=0, budget=args.budget)
        else:
            r = plan(scene, args.planner, time_limit=args.time_limit, seed=0)
        name = spec.rsplit("/", 1)[-1]
        if r.plan is None:
            print(f"{name} unsolved: {r.message}", flush=True)
            continue
        costs.append(r.plan.cost)
        if args.budget is not None:
            digest = hashlib.md5(repr(r.plan.actions).encode()).hexdigest()[:8]
            print(f"{name} cost {r.plan.cost:.6f} plan {digest}", flush=True)
            continue
        first = r.first_solution_seconds if r.first_solution_seconds is not None else r.seconds
        firsts.append(first)
        print(
            f"{name} first {first:.3f} s, first cost {r.history[0][1]:.3f}, "
            f"cost {r.plan.cost:.3f}, expansions {r.expansions}",
            flush=True,
        )
    summary = f"solved {len(costs)}, mean cost {statistics.mean(costs):.4f}" if costs else "none"
    if firsts:
        summary += f", first plan median {statistics.median(firsts):.2f} s, max {max(firsts):.2f} s"
    print(f"{summary}, CPU {time.process_time() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
