"""``dbrp bench``: run planners over scene sets, report, and replay the authors' plans.

dbrp bench --scenes PATH... --planners strap+ds,strap --time-limit 5 --out DIR [--report DIR]
dbrp bench report --runs DIR... --out docs/benchmarks/NAME [--paper-results CSV]
dbrp bench paper-check --results CSV --scenes DIR [--out docs/benchmarks/paper_replay.md]
dbrp bench pipeline --tasks 40 --objects 10 --seed S --out DIR ...  (see bench_pipeline_cmd)
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from planning.atomic import write_text_atomic

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench",
        help="benchmark planners over scene sets; report; replay the authors' plans",
        description="ACTION is `run` (the default), `report`, `paper-check`, `pipeline` "
        "(the full pipeline on the stand-in) or `pipeline-report`.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__,
    )
    p.add_argument(
        "action",
        nargs="?",
        default="run",
        choices=("run", "report", "paper-check", "pipeline", "pipeline-report"),
    )
    r = p.add_argument_group("run")
    r.add_argument(
        "--scenes",
        nargs="+",
        metavar="PATH",
        help="scene files, .jsonl files or folders (paper-check: the authors' scenes folder)",
    )
    r.add_argument("--planners", default="strap+ds", help="comma-separated (default strap+ds)")
    r.add_argument("--time-limit", type=float, help="seconds per run")
    r.add_argument("--budget", type=int, default=None, help="expansion / iteration budget per run")
    r.add_argument("--buffers", type=int, default=4, help="N_buf (default 4)")
    r.add_argument("--no-refine", action="store_true", help="skip plan refinement")
    r.add_argument(
        "--workers", type=int, default=1, help="parallel runs, one core each (0: inline)"
    )
    r.add_argument("--seed", type=int, nargs="+", default=[0], help="one or more seeds (default 0)")
    r.add_argument(
        "--mode",
        choices=("stationary", "mobile"),
        default=None,
        help="override the scenes' robot mode",
    )
    r.add_argument("--engine", choices=("local", "ray"), default="local")
    r.add_argument("--address", default=None, help="Ray cluster address (with --engine ray)")
    r.add_argument("--max-tasks-per-child", type=int, default=10)
    r.add_argument(
        "--report", metavar="DIR", default=None, help="also write the report into DIR at the end"
    )
    r.add_argument(
        "--out",
        metavar="DIR",
        help="run: where runs.csv goes; report: the report folder; paper-check: the Markdown file",
    )
    g = p.add_argument_group("report")
    g.add_argument("--runs", nargs="+", metavar="DIR", help="folders written by dbrp bench")
    g.add_argument("--paper-results", metavar="CSV", default=None, help="the authors' results.csv")
    g.add_argument("--title", default=None)
    g.add_argument("--no-figures", action="store_true")
    g.add_argument(
        "--no-bounds",
        action="store_true",
        help="run and report: no per-scene lower bounds (else computed once per scene and "
        "cached in the run folder's bounds.jsonl)",
    )
    c = p.add_argument_group("paper-check")
    c.add_argument("--results", metavar="CSV", help="the authors' results.csv")
    c.add_argument("--tol", type=float, default=1e-6)
    from dbrp_console.commands import bench_pipeline_cmd

    bench_pipeline_cmd.add_arguments(p)
    p.set_defaults(handler=handler, bench_parser=p)


def _err(msg: str) -> int:
    print(f"dbrp bench: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _command_line() -> str:
    return "dbrp " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else ""


def handler(args: argparse.Namespace) -> int:
    from planning.bench.runner import BenchError
    from planning.paper_results import PaperResultsError
    from planning.scene import SceneError

    if (stray := stray_options(args)) is not None:
        return _err(stray)
    out = getattr(args, "out", None)
    if args.action != "paper-check" and out and Path(out).exists() and not Path(out).is_dir():
        return _err(f"--out {out}: a file; give a folder (new, or one this command wrote)")
    if args.action in ("pipeline", "pipeline-report"):
        from dbrp_console.commands import bench_pipeline_cmd

        return bench_pipeline_cmd.handler(args, _command_line())
    try:
        if args.action == "report":
            return _report(args)
        if args.action == "paper-check":
            return _paper_check(args)
        return _run(args)
    except (BenchError, PaperResultsError, SceneError) as exc:
        return _err(str(exc))
    except OSError as exc:
        return _err(f"{exc.filename or ''}: {exc.strerror}")


# the options each action reads (the rest of the shared parser's would be ignored)
_REPORT = {"paper_results", "title", "no_figures", "no_bounds"}
USED_BY = {
    "run": {
        "scenes", "planners", "time_limit", "budget", "buffers", "no_refine", "workers",
        "seed", "mode", "engine", "address", "max_tasks_per_child", "report", "out", *_REPORT,
    },
    "report": {"runs", "out", *_REPORT},
    "paper-check": {"results", "scenes", "out", "tol"},
    "pipeline": {
        "tasks", "objects", "planner", "weights", "jitter", "verify_steps", "auto_replan",
        "settle", "perception", "sim_hz", "solver_iterations", "no_record", "seed", "time_limit",
        "budget", "workers", "out", "report",
    },
    "pipeline-report": {"runs", "out", "notes"},
}  # fmt: skip


def stray_options(args: argparse.Namespace) -> str | None:
    """A message naming the options given that ``args.action`` does not read, or None."""
    given = [
        a
        for a in args.bench_parser._actions
        if a.option_strings
        and a.dest in vars(args)
        and a.dest not in USED_BY[args.action]
        and getattr(args, a.dest) != a.default
    ]
    if not given:
        return None
    names = ", ".join(a.option_strings[-1] for a in given)
    return f"{names}: not an option of dbrp bench {args.action} (see dbrp bench --help)"


def _run(args: argparse.Namespace) -> int:
    from dbrp_console.commands.bench_progress import BenchProgress
    from planning.bench.report import write_report
    from planning.bench.runner import parse_planners, run_bench

    if not args.scenes:
        return _err("--scenes: give scene files or folders")
    if args.time_limit is None:
        return _err("--time-limit: give the seconds per run")
    if not args.out:
        return _err("--out: give the folder for runs.csv")
    if args.engine == "local" and args.workers < 0:
        return _err("--workers must not be negative")
    if args.buffers < 1:
        return _err(f"--buffers must be at least 1, got {args.buffers}")
    if args.budget is not None and args.budget < 1:
        return _err(f"--budget must be a positive count, got {args.budget}")
    planners = parse_planners(args.planners)
    t0 = time.monotonic()
    with BenchProgress() as progress:
        s = run_bench(
            args.scenes,
            planners,
            args.out,
            args.time_limit,
            seeds=args.seed,
            budget=args.budget,
            buffers=args.buffers,
            mode=args.mode,
            refine=not args.no_refine,
            workers=args.workers,
            engine=args.engine,
            address=args.address,
            max_tasks_per_child=args.max_tasks_per_child,
            on_row=progress,
            bounds=not args.no_bounds,
        )
    before = f", {s.skipped_failed} of them invalid or failed" if s.skipped_failed else ""
    print(
        f"{s.ran} runs in {time.monotonic() - t0:.1f} s ({s.skipped} already done{before}), "
        f"{s.solved} solved, "
        f"{s.failed} invalid or failed; rows in {Path(args.out) / 'runs.csv'}"
    )
    if args.report:
        path = write_report(
            [args.out],
            args.report,
            args.paper_results,
            args.title,
            not args.no_figures,
            _command_line(),
            bounds=not args.no_bounds,
        )
        print(f"report: {path}")
    return EXIT_FAILED if s.failed or s.skipped_failed else EXIT_OK


def _report(args: argparse.Namespace) -> int:
    from planning.bench.report import write_report

    if not args.runs:
        return _err("report: --runs: give the folders dbrp bench wrote")
    if not args.out:
        return _err("report: --out: give the report folder (e.g. docs/benchmarks/NAME)")
    path = write_report(
        args.runs,
        args.out,
        args.paper_results,
        args.title,
        not args.no_figures,
        _command_line(),
        bounds=not args.no_bounds,
    )
    print(f"report: {path}")
    return EXIT_OK


def _paper_check(args: argparse.Namespace) -> int:
    from planning.bench.paper_check import replay_results, summary_markdown

    if not args.results:
        return _err("paper-check: --results: give the authors' results.csv")
    if not args.scenes or len(args.scenes) != 1:
        return _err("paper-check: --scenes: give the authors' scenes folder (one)")
    if not Path(args.scenes[0]).is_dir():
        return _err(f"paper-check: --scenes {args.scenes[0]}: not a folder")
    if not args.tol >= 0:
        return _err(f"paper-check: --tol must be 0 or more, got {args.tol}")
    out = Path(args.out or "docs/benchmarks/paper_replay.md")
    t0 = time.monotonic()
    s = replay_results(args.results, args.scenes[0], tol=args.tol)
    secs = time.monotonic() - t0
    md = summary_markdown(s, _command_line())
    write_text_atomic(out, md)
    print(
        f"checked {s.checked} solved plans in {secs:.1f} s: {s.valid} valid, "
        f"{s.matching} match their "
        f"stored cost within {args.tol:g} (worst error {s.worst_error:.3g}); summary in {out}"
    )
    for check in s.failures[:3]:  # the reasons on the terminal too, not only in the summary
        r = check.run
        what = f"{r.alg}, phi {r.phi:g}, n {r.n}, scene {r.scene_id} (results line {r.line})"
        print(f"  not matching: {what}: {check.reason or 'another cost'}")
    if len(s.failures) > 3:
        print(f"  ... and {len(s.failures) - 3} more (all of them in {out})")
    return EXIT_OK if s.matching == s.checked else EXIT_FAILED
