"""How much interchangeable duplicates lower the cost: the same scenes planned with their
goals as written and with every look-alike group interchangeable (same planner, seed and
expansion budget), on generated scenes with duplicates and on kitchen scenes. Writes
``docs/benchmarks/interchangeable.md`` (docs/architecture.md, "Interchangeable objects").

    python -m tools.interchangeable_bench [--count 30] [--kitchen 20] [--out FILE]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace

from planning import plan
from planning.bound_groups import bound_over_assignments
from planning.generate import GenerateConfig, generate_scene
from planning.interchange import count_assignments, duplicate_groups
from planning.kitchen import KitchenConfig, draw_kitchen_scene
from planning.scene import Scene


@dataclass(frozen=True)
class Setting:
    name: str
    budget: int
    refine: bool
    bound: bool  # also the lower bounds (cheap up to ~6 objects that must move)
    ks: tuple[int, ...] = (2,)  # assignments planned (planning.plan's ``assignments``)


@dataclass
class Row:
    scene: str
    n: int
    assignments: int
    fixed: float
    free: dict[int, float]  # by assignments planned
    seconds: tuple[float, dict[int, float]]
    bounds: tuple[float, float] | None  # (as written, over assignments)


def generated(n: int, count: int, seed: int) -> Iterator[Scene]:
    """The first ``count`` generated scenes (paper protocol, phi 0.2, 100 x 100) that hold
    a duplicate class."""
    cfg = GenerateConfig(phi=0.2, n=n)
    k = found = 0
    while found < count:
        sc = generate_scene(cfg, seed, k)
        k += 1
        if duplicate_groups(sc):
            found += 1
            yield sc


def kitchens(count: int, seed: int) -> Iterator[Scene]:
    """Kitchen scenes of 5 to 8 objects with a look-alike group (a duplicate turned the
    other way is no look-alike)."""
    cfg = KitchenConfig(objects=(5, 8))
    k = found = 0
    while found < count:
        sc = draw_kitchen_scene(seed * 100_000 + k, cfg)
        k += 1
        if duplicate_groups(sc):
            found += 1
            yield sc


def _plan(scene: Scene, s: Setting, k: int) -> tuple[float, float]:
    t = time.perf_counter()
    r = plan(scene, "strap+ds", time_limit=3600, seed=0, budget=s.budget, refine=s.refine,
             assignments=k)  # fmt: skip
    if r.plan is None:
        raise SystemExit(f"{scene.name}: no plan ({r.message})")
    return r.plan.cost, time.perf_counter() - t


def run(scene: Scene, s: Setting) -> Row:
    free = replace(scene, interchangeable=duplicate_groups(scene))
    fixed, t0 = _plan(scene, s, 1)
    got = {k: _plan(free, s, k) for k in s.ks}
    bounds = None
    if s.bound:
        bounds = (bound_over_assignments(scene).value, bound_over_assignments(free).value)
    return Row(scene.name, len(scene.objects), count_assignments(free), fixed,
               {k: c for k, (c, _) in got.items()}, (t0, {k: t for k, (_, t) in got.items()}),
               bounds)  # fmt: skip


def table(title: str, s: Setting, rows: list[Row]) -> tuple[list[str], list[str]]:
    """The table's lines for one set of scenes, and the scenes that came out dearer."""
    n = len(rows)
    out, dearer = [], []
    for k in s.ks:
        fixed = sum(r.fixed for r in rows) / n
        free = sum(r.free[k] for r in rows) / n
        rel = sum((r.free[k] - r.fixed) / r.fixed for r in rows) / n
        better = sum(r.free[k] < r.fixed - 1e-6 for r in rows)
        worse = [r for r in rows if r.free[k] > r.fixed + 1e-6]
        best_gain = min((r.free[k] - r.fixed) / r.fixed for r in rows)
        t0 = sum(r.seconds[0] for r in rows) / n
        t1 = sum(r.seconds[1][k] for r in rows) / n
        kk = "" if s.ks == (2,) else f" ({k} planned)"
        out.append(
            f"| {title}{kk} | {n} | {s.budget}{'' if s.refine else ', unrefined'} | "
            f"{sum(r.assignments for r in rows) / n:.1f} | {fixed:.3f} | **{free:.3f}** | "
            f"{rel:+.1%} | {best_gain:+.1%} | {better} / {n - better - len(worse)} / "
            f"{len(worse)} | {t0:.1f} / {t1:.1f} |"
        )
        if k == 2:
            dearer += [f"{title}: {r.scene} {r.fixed:.3f} -> {r.free[k]:.3f}" for r in worse]
    if all(r.bounds is not None for r in rows):
        b0 = sum(r.bounds[0] for r in rows if r.bounds) / n
        b1 = sum(r.bounds[1] for r in rows if r.bounds) / n
        out.append(
            f"| {title}: lower bound | {n} | | | {b0:.3f} | **{b1:.3f}** | "
            f"{(b1 - b0) / b0:+.1%} | | | |"
        )
    return out, dearer


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=30, help="generated scenes per n")
    ap.add_argument("--count10", type=int, default=15, help="generated scenes at n = 10")
    ap.add_argument("--kitchen", type=int, default=20, help="kitchen scenes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="docs/benchmarks/interchangeable.md")
    args = ap.parse_args(argv)
    sets = [
        ("generated n = 6, phi 0.2", Setting("g6", 50, True, True, (1, 2, 3)),
         list(generated(6, args.count, args.seed))),
        ("generated n = 10, phi 0.2", Setting("g10", 30, False, False),
         list(generated(10, args.count10, args.seed))),
        ("kitchen, 5-8 objects", Setting("k", 50, True, True),
         list(kitchens(args.kitchen, args.seed))),
    ]  # fmt: skip
    lines = [
        "| scenes | count | budget | assignments (mean) | mean cost as written | "
        "mean cost interchangeable | mean change | best change | cheaper / same / dearer | "
        "seconds a plan (written / interch.) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    started = time.perf_counter()
    dearer: list[str] = []
    for title, setting, scenes in sets:
        rows = []
        for sc in scenes:
            rows.append(run(sc, setting))
            r = rows[-1]
            print(f"{setting.name} {r.scene}: {r.fixed:.3f} -> {r.free}", file=sys.stderr)
        if not rows:  # a count of 0 leaves the set out
            continue
        got, worse = table(title, setting, rows)
        lines += got
        dearer += worse
    took = time.perf_counter() - started
    cmd = "PYTHONPATH=$PWD nice -n 19 python -m tools.interchangeable_bench " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    listed = "".join(f"- {d}\n" for d in dearer) or "- none\n"
    text = (
        HEADER.format(cmd=cmd.strip(), minutes=took / 60)
        + "\n".join(lines)
        + "\n"
        + NOTES
        + "\nDearer with two assignments planned (as written -> interchangeable):\n\n"
        + listed
    )
    with open(args.out, "w") as fh:
        fh.write(text)
    print(f"wrote {args.out} ({took:.0f} s)", file=sys.stderr)
    return 0


HEADER = """# Interchangeable duplicates: what they save

A scene may mark identical objects as interchangeable (`"interchangeable"` in
`dbrp-scene/1`, docs/architecture.md "Interchangeable objects"); the planner then also
chooses which of them fills which goal. Each scene below is planned twice with
`strap+ds`, seed 0 and the same expansion budget: with its goals as written, and with
every look-alike group (same class, same footprint) interchangeable, which ranks the
assignments and plans the best two (the default), each on half the budget; on n = 6
also the best one alone on the whole budget and the best three on a third each. Costs
in the true metric; "change" is (interchangeable - as written) / as written per scene,
averaged. The lower
bound rows give `planning.bound` for the goals as written and the least over the
assignments (the interchangeable problem's bound).

Command ({minutes:.1f} min on the shared 2-core machine):

```
{cmd}
```

Generated scenes: the paper's protocol (`planning.generate`, phi 0.2, 100 x 100,
stationary, seed 0), the first scenes with a duplicate class. Kitchen scenes:
`planning.kitchen` (5-8 objects, stacks in start and goal, quarter turns; seeds
0, 1, ...), those with a look-alike group (a duplicate turned the other way is not one).

"""

NOTES = """
Why a scene can come out dearer: the ranking is by the greedy completion's cost, and the
full search may do better on an assignment the greedy ranks low (kitchen-0: the identity
ranks last of 8, greedy 9.20 against 8.27 for the first, yet the search finds 8.19 for
it), and the budget is split between the assignments planned. One assignment on the
whole budget is cheaper per plan but gains less (-3.8 % against -4.2 % on n = 6); three
gain nothing over two. A one-off check ranking by the lower bound of each assignment
instead of the greedy cost (first 15 scenes of n = 6, one assignment planned) changed
the summed cost from 97.95 to 97.89: no better, so the greedy ranking stays.
Always planning the identity as the second assignment (when the ranking leaves it out)
was also tried once (same scenes, budget and seed): mean 6.414 instead of 6.406 on n = 6
(dearer scenes 1 instead of 2) and 5.810 instead of 5.800 on the kitchen scenes (0
instead of 1); a little safer, a little dearer on average, so not the default.
"""


if __name__ == "__main__":
    raise SystemExit(main())
