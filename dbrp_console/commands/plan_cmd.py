"""``dbrp plan SCENE``: plan a scene, print the plan, write ``dbrp-plan/1``."""

from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from dbrp_console.commands.common import InputError, add_catalogue_arg, fail, load_inputs
from planning import DEFAULT_PLANNER, PLANNERS, PlannerError, plan, save_plan
from planning.interchange import describe
from planning.plan import plan_to_dict
from planning.validate import replay

if TYPE_CHECKING:
    from rich.progress import Progress

EXIT_NO_PLAN = 3


def register(sub) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a rearrangement scene",
        description="Plan a scene (dbrp-scene/1 or the paper's format; FILE.jsonl#K picks "
        "one scene of a .jsonl file). Exit 3 when no plan is found in time.",
    )
    p.add_argument("scene", help="scene file")
    p.add_argument("-p", "--planner", default=DEFAULT_PLANNER, choices=PLANNERS)
    p.add_argument("-t", "--time-limit", type=float, default=10.0, metavar="SECONDS")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--budget",
        type=int,
        default=None,
        metavar="N",
        help="expansion (A*) or iteration (MCTS) budget; with --seed the run is repeatable",
    )
    p.add_argument(
        "--buffers", type=int, default=4, help="N_buf, buffers sampled per object (default 4)"
    )
    p.add_argument(
        "--mode", choices=("stationary", "mobile"), help="override the scene's robot mode"
    )
    p.add_argument("--no-refine", action="store_true", help="skip plan refinement")
    p.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan file here")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    add_catalogue_arg(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    try:
        cat, scene, _ = load_inputs(args)
    except InputError as exc:
        return fail(str(exc))
    if args.output and _same_file(args.output, args.scene):
        return fail(f"-o {args.output}: that is the scene file; the plan goes in a file of its own")
    if args.output and Path(args.output).is_dir():
        return fail(f"-o {args.output}: a folder; give the plan file's path")

    show = not args.quiet and not args.json and sys.stderr.isatty()
    bar = _planning_bar() if show else None
    task = bar.add_task("plan", total=args.time_limit, exp=0, best="-") if bar else None

    def progress(pr) -> None:
        if bar is None or task is None:
            return
        inc = f"{pr.incumbent_cost:.4f}" if pr.incumbent_cost is not None else "-"
        bar.update(task, completed=min(pr.elapsed, args.time_limit), exp=pr.expansions, best=inc)

    try:
        with bar or contextlib.nullcontext():
            result = plan(
                scene,
                args.planner,
                time_limit=args.time_limit,
                seed=args.seed,
                budget=args.budget,
                buffers=args.buffers,
                refine=not args.no_refine,
                catalogue=cat,
                on_progress=progress,
            )
    except PlannerError as exc:
        return fail(str(exc))
    if not result.solved:
        print(f"dbrp: no plan with {args.planner}: {scene.name}: {result.message}", file=sys.stderr)
        return EXIT_NO_PLAN
    pl = result.plan
    if args.output:
        try:
            save_plan(pl, scene, args.output)
        except OSError as exc:
            return fail(f"cannot write {args.output}: {exc.strerror}")
    if args.json:
        print(json.dumps(plan_to_dict(pl, scene), indent=1))
        return 0
    rep = replay(scene, pl.actions, catalogue=cat)
    print(
        f"{scene.name}: {len(pl.actions)} actions, cost {pl.cost:.4f} "
        f"({scene.mode}, {args.planner}, "
        f"{result.seconds:.2f} s, {result.expansions} expansions)"
    )
    running = 0.0
    for k, (a, c) in enumerate(zip(pl.actions, rep.action_costs), start=1):
        running += c
        print(f"  {k:3d}. {a.describe(scene):44s} {c:8.4f}  {running:9.4f}")
    print(f"       {'return home':44s} {pl.cost - running:8.4f}  {pl.cost:9.4f}")
    if rep.assignment is not None:  # interchangeable groups: the goals it chose
        print(f"assignment: {describe(rep.assignment)}")
    if args.output:
        print(f"plan written to {args.output}")
    return 0


def _planning_bar() -> Progress:
    """Time used against the limit, expansions and the incumbent's cost, on stderr
    (``rich.progress``; shown only on a terminal, and imported only then: a piped
    ``dbrp plan`` prints its plan sooner)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("  planning"),
        BarColumn(bar_width=24),
        TimeElapsedColumn(),
        TextColumn("expansions {task.fields[exp]:>7}  best {task.fields[best]}"),
        console=Console(stderr=True),
    )


def _same_file(a: str, b: str) -> bool:
    """Whether two paths name one file (a scene selector ``FILE#K`` names FILE)."""
    pa, pb = Path(a), Path(b.split("#", 1)[0])
    try:
        return pa.exists() and pb.exists() and pa.samefile(pb)
    except OSError:
        return False
