"""``dbrp bench pipeline``: the full pipeline measured on the stand-in (issue 12).

dbrp bench pipeline --tasks 40 --objects 10 --seed S [--planner strap+ds] [--time-limit 5]
    [--budget N] [--weights FILE] [--jitter none|camera|light|both] [--workers W]
    [--verify-steps] [--auto-replan K] [--settle] [--perception vision|oracle] --out DIR
    [--report DIR]
dbrp bench pipeline-report --runs DIR... --out docs/benchmarks/pipeline

Each task: draw a start and goal, lay both out on the stand-in and photograph them,
perceive (no human correction), plan from the perceived scene, run the plan on the
stand-in robot, read the table back and compare it with the true goal. One row per task
in DIR/tasks.jsonl (a rerun resumes), the task's images, scenes and Rerun recording in
DIR/tasks/NNNN/.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("pipeline (with --out, --seed, --time-limit, --budget, --workers)")
    g.add_argument("--tasks", type=int, default=40, help="tasks to run (default 40)")
    g.add_argument("--objects", type=int, default=10, help="objects per task (default 10)")
    g.add_argument("--planner", default="strap+ds", help="planner (default strap+ds)")
    g.add_argument("--weights", default=None, metavar="FILE", help="perception weights")
    g.add_argument(
        "--jitter",
        choices=("none", "camera", "light", "both"),
        default="none",
        help="camera / light variation beyond the training range (default none)",
    )
    g.add_argument("--verify-steps", action="store_true", help="closed loop: look after every step")
    g.add_argument(
        "--auto-replan",
        type=int,
        default=0,
        metavar="K",
        help="with --verify-steps: replan from the perceived table up to K times",
    )
    g.add_argument(
        "--settle",
        action="store_true",
        help="after the plan: align each object with the target image by its pixels and "
        "set down again one that lies off (docs/architecture.md, 'Settling')",
    )
    g.add_argument(
        "--perception",
        choices=("vision", "oracle"),
        default="vision",
        help="vision (the trained networks, default) or oracle (the stand-in's truth, "
        "labelled as such: separates planning and execution from perception)",
    )
    g.add_argument(
        "--sim-hz",
        type=int,
        default=240,
        help="the stand-in's physics steps per second (default 240, the stand-in's own)",
    )
    g.add_argument(
        "--solver-iterations",
        type=int,
        default=80,
        help="the stand-in's constraint-solver iterations per step (default 80, its own)",
    )
    g.add_argument("--no-record", action="store_true", help="no Rerun recording per task")
    g.add_argument(
        "--notes", metavar="FILE", default=None, help="pipeline-report: Markdown to append"
    )


def _err(msg: str) -> int:
    print(f"dbrp bench pipeline: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def handler(args: argparse.Namespace, command: str = "") -> int:
    from dbrp_console.pipeline.bench import PipelineError

    try:
        if args.action == "pipeline-report":
            return _report(args, command)
        return _run(args, command)
    except PipelineError as exc:
        return _err(str(exc))
    except OSError as exc:
        return _err(f"{exc.filename or ''}: {exc.strerror or exc}")


def _weights_error(exc: Exception) -> bool:
    try:
        from vision.weights import WeightsError
    except ImportError:
        return False
    return isinstance(exc, WeightsError)


def _run(args: argparse.Namespace, command: str) -> int:
    from dbrp_console.commands.pipeline_progress import PipelineProgress
    from dbrp_console.pipeline.bench import run_pipeline
    from dbrp_console.pipeline.report import write_report
    from dbrp_console.pipeline.runner import RunOptions
    from planning.api import PLANNERS

    if not args.out:
        return _err("--out: give the folder for the task rows (e.g. runs/pipeline-10)")
    if len(args.seed) != 1:
        return _err(f"--seed: give one seed, got {len(args.seed)}")
    if args.planner not in PLANNERS:
        return _err(f"--planner: unknown planner {args.planner!r} ({', '.join(PLANNERS)})")
    if args.objects < 1 or args.objects > 12:
        return _err(f"--objects: 1 to 12 (the kitchen scenes' range), got {args.objects}")
    time_limit = 5.0 if args.time_limit is None else args.time_limit
    if time_limit <= 0:
        return _err(f"--time-limit must be positive, got {time_limit}")
    if args.budget is not None and args.budget < 1:
        return _err(f"--budget must be at least 1, got {args.budget}")
    if not 60 <= args.sim_hz <= 1000:
        return _err(f"--sim-hz: 60 to 1000, got {args.sim_hz}")
    if not 5 <= args.solver_iterations <= 500:
        return _err(f"--solver-iterations: 5 to 500, got {args.solver_iterations}")
    opts = RunOptions(
        objects=args.objects,
        seed=args.seed[0],
        jitter=args.jitter,
        planner=args.planner,
        time_limit=time_limit,
        budget=args.budget,
        verify_steps=args.verify_steps,
        auto_replan=args.auto_replan,
        settle=args.settle,
        perception=args.perception,
        sim_hz=args.sim_hz,
        solver_iterations=args.solver_iterations,
    )
    t0 = time.monotonic()
    try:
        with PipelineProgress() as progress:
            s = run_pipeline(
                args.out,
                opts,
                args.tasks,
                workers=args.workers,
                weights=args.weights,
                record=not args.no_record,
                on_row=progress,
            )
    except Exception as exc:
        if _weights_error(exc):
            return _err(str(exc))
        raise
    print(
        f"{s.ran} tasks in {time.monotonic() - t0:.1f} s ({s.skipped} already done), "
        f"{s.solved} of them solved; rows in {Path(args.out) / 'tasks.jsonl'}"
    )
    if args.report:
        print(f"report: {write_report([args.out], args.report, command)}")
    return EXIT_OK if s.solved == s.ran else EXIT_FAILED


def _report(args: argparse.Namespace, command: str) -> int:
    from dbrp_console.pipeline.report import write_report

    if not args.runs:
        return _err("pipeline-report: --runs: give the folders dbrp bench pipeline wrote")
    if not args.out:
        return _err("pipeline-report: --out: the report folder (docs/benchmarks/pipeline)")
    notes = ""
    if args.notes:
        try:
            notes = Path(args.notes).read_text()
        except OSError as exc:
            return _err(f"--notes {args.notes}: {exc.strerror}")
    try:
        path = write_report(args.runs, args.out, command, notes)
    except ValueError as exc:
        return _err(str(exc))
    print(f"report: {path}")
    return EXIT_OK
