"""Benchmark runner: every planner on every scene, one core per run, resumable.

Runs go to a process pool (``maxtasksperchild``, workers pinned single-threaded) or to a
Ray cluster; the parent writes one row per run to ``runs.csv`` (flushed per row) and the
run's anytime history to ``history.jsonl``. A rerun skips runs already in ``runs.csv``.
Every returned plan is replayed by :func:`planning.validate.validate` before its row is
written; an invalid plan is a recorded failure with the reason.
"""

from __future__ import annotations

import functools
import math
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from planning.api import plan, stacking_of
from planning.bench.bounds import ensure_bounds
from planning.bench.campaign import (  # re-exported: the runner's public names
    Campaign,
    RunSpec,
    SceneInfo,
    fmt_num,
    nominal_phi,
    parse_planners,
    plan_campaign,
    row_key,
    run_key,
    scene_digest,
    scene_info,
)
from planning.bench.runs_io import (  # re-exported: the runner's public names
    HISTORY_FILE,
    RUN_COLUMNS,
    RUNS_FILE,
    BenchError,
    RunLog,
    read_histories,
    read_runs,
)
from planning.paper_results import encode_action
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene
from planning.validate import PlanError, validate

THREAD_VARS = (
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)

__all__ = [
    "BenchError",
    "BenchSummary",
    "Campaign",
    "HISTORY_FILE",
    "RUNS_FILE",
    "RUN_COLUMNS",
    "RunLog",
    "RunOutcome",
    "RunSpec",
    "SceneInfo",
    "THREAD_VARS",
    "execute",
    "fmt_num",
    "nominal_phi",
    "outcome_from_result",
    "parse_planners",
    "plan_campaign",
    "read_histories",
    "read_runs",
    "row_key",
    "run_bench",
    "run_key",
    "run_local",
    "run_ray",
    "scene_info",
    "spec_dict",
]

PlannerFn = Callable[..., object]
RowCallback = Callable[[dict, int, int], None]  # (row, runs finished, runs in the campaign)


@dataclass
class RunOutcome:
    row: dict
    history: list[tuple[float, float]] = field(default_factory=list)


def execute(spec: RunSpec, planner_fn: PlannerFn | None = None) -> RunOutcome:
    """Run one planner on one scene, validate the plan and build its row. Never raises for
    a planner fault: that becomes ``status=error`` with the reason."""
    scene = load_scene(spec.scene, mode=spec.mode)
    info = scene_info(spec.scene, scene)
    row = {
        "scene": spec.scene,
        "scene_name": info.name,
        "scene_id": "" if info.scene_id is None else str(info.scene_id),
        "phi": fmt_num(info.phi, 6),
        "mode": info.mode,
        "grid": f"{info.grid[0]}.{info.grid[1]}",
        "n": str(info.n),
        "planner": spec.planner,
        "seed": str(spec.seed),
        "time_limit": fmt_num(float(spec.time_limit), 6),
        "budget": "" if spec.budget is None else str(spec.budget),
        "buffers": str(spec.buffers),
        "status": "",
        "solved": "0",
        "cost": "",
        "cost_paper": "",
        "cost_reported": "",
        "actions": "",
        "seconds": "",
        "first_solution_seconds": "",
        "final_cost_seconds": "",
        "expansions": "",
        "reason": "",
        "plan": "",
        "refine": "1" if spec.refine else "0",
        "scene_sha": scene_digest(scene),
    }
    t0 = time.perf_counter()
    try:
        fn = planner_fn if planner_fn is not None else plan
        res = fn(
            scene,
            planner=spec.planner,
            time_limit=spec.time_limit,
            seed=spec.seed,
            budget=spec.budget,
            buffers=spec.buffers,
            refine=spec.refine,
            on_progress=None,
        )
    except Exception as exc:  # a planner crash is a recorded failure, not a dead campaign
        row.update(
            status="error",
            seconds=fmt_num(time.perf_counter() - t0, 6),
            reason=f"{type(exc).__name__}: {exc}".replace("\n", " ")[:500],
        )
        last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        if last:
            row["reason"] += f" (at {Path(last[0].filename).name}:{last[0].lineno})"
        return RunOutcome(row)
    return outcome_from_result(row, scene, spec.planner, res)


def outcome_from_result(row: dict, scene: Scene, planner: str, res) -> RunOutcome:
    """Fill a row from a ``PlanResult``; the plan is replayed before it counts as solved."""
    history = [(float(t), float(c)) for t, c in (getattr(res, "history", None) or [])]
    row.update(
        seconds=fmt_num(float(res.seconds), 6),
        expansions=str(int(res.expansions or 0)),
        first_solution_seconds=fmt_num(res.first_solution_seconds, 6),
        final_cost_seconds=fmt_num(res.final_cost_seconds, 6),
    )
    plan = res.plan
    if not res.solved or plan is None:
        row.update(status="unsolved", reason=(res.message or "no plan within the limits")[:500])
        return RunOutcome(row, history)
    try:
        cost = validate(scene, plan, stacking=stacking_of(planner))
        cost_paper = validate(scene, plan, stacking=stacking_of(planner), paper_metric=True)
    except PlanError as exc:
        row.update(
            status="invalid",
            reason=f"invalid plan: {exc}"[:500],
            actions=str(len(plan.actions)),
            cost_reported=fmt_num(plan.cost),
        )
        return RunOutcome(row, history)
    try:
        codes = " ".join(str(encode_action(a, scene)) for a in plan.actions)
    except (KeyError, TypeError, ValueError):
        codes = ""
    reason = ""
    if abs(float(plan.cost) - cost) > 1e-6:
        reason = f"planner reported cost {plan.cost:.9g}, replay gives {cost:.9g}"
    row.update(
        status="ok",
        solved="1",
        cost=fmt_num(cost),
        cost_paper=fmt_num(cost_paper),
        cost_reported=fmt_num(float(plan.cost)),
        actions=str(len(plan.actions)),
        reason=reason,
        plan=codes,
    )
    return RunOutcome(row, history)


# ----------------------------------------------------------------------------- engines


def _init_worker() -> None:
    for var in THREAD_VARS:
        os.environ[var] = "1"
    try:  # pin already-loaded BLAS pools too, when threadpoolctl is around
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass


def _execute_pinned(spec: RunSpec, planner_fn: PlannerFn | None) -> RunOutcome:
    _init_worker()
    return execute(spec, planner_fn)


def run_local(
    specs: list[RunSpec],
    workers: int,
    planner_fn: PlannerFn | None = None,
    max_tasks_per_child: int = 10,
) -> Iterator[RunOutcome]:
    """Outcomes as they finish. ``workers=0`` runs inline (debugging); otherwise a pool of
    fresh single-threaded processes (``spawn``, thread variables set before numpy loads)."""
    if workers <= 0:
        for s in specs:
            yield execute(s, planner_fn)
        return
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    for v in THREAD_VARS:
        os.environ[v] = "1"  # inherited by the spawned workers before they import numpy
    try:
        ctx = multiprocessing.get_context("spawn")
        with ctx.Pool(
            processes=workers, initializer=_init_worker, maxtasksperchild=max_tasks_per_child
        ) as pool:
            job = functools.partial(execute, planner_fn=planner_fn)
            yield from pool.imap_unordered(job, specs, chunksize=1)
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def run_ray(
    specs: list[RunSpec],
    address: str | None,
    planner_fn: PlannerFn | None = None,
    max_in_flight: int = 1000,
) -> Iterator[RunOutcome]:
    """The same runs as Ray tasks (one CPU each) on the cluster at ``address`` (or the Ray
    instance this process already started)."""
    try:
        import ray
    except ImportError:
        raise BenchError(
            "--engine ray needs Ray: pip install 'dbrp[ray]' (or pip install ray)"
        ) from None
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    env = {v: "1" for v in THREAD_VARS}
    task = ray.remote(num_cpus=1, max_calls=10, runtime_env={"env_vars": env})(_execute_pinned)
    queue = list(specs)
    pending: list = []  # Ray object references
    while queue or pending:
        while queue and len(pending) < max_in_flight:
            pending.append(task.remote(queue.pop(0), planner_fn))
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])


# ----------------------------------------------------------------------------- the whole thing


@dataclass
class BenchSummary:
    out_dir: str
    ran: int
    skipped: int
    solved: int
    failed: int  # invalid plans and planner errors
    skipped_failed: int = 0  # of the runs already done, invalid plans and planner errors


def run_bench(
    scene_paths: list[str],
    planners: list[str],
    out_dir: str | os.PathLike,
    time_limit: float,
    seeds: Iterable[int] = (0,),
    budget: int | None = None,
    buffers: int = 4,
    mode: str | None = None,
    refine: bool = True,
    workers: int = 1,
    engine: str = "local",
    address: str | None = None,
    planner_fn: PlannerFn | None = None,
    on_row: RowCallback | None = None,
    max_tasks_per_child: int = 10,
    bounds: bool = True,
) -> BenchSummary:
    """Run (or resume) a campaign into ``out_dir``. ``on_row(row, done, total)`` hears of each
    finished run (the console draws its progress bar from it; the library draws nothing).
    ``bounds``: then the lower bound of every scene in ``runs.csv`` not yet in the folder's
    ``bounds.jsonl`` is computed once and cached there (:mod:`planning.bench.bounds`)."""
    if not math.isfinite(time_limit) or time_limit <= 0:
        raise BenchError(f"--time-limit must be a positive number of seconds, got {time_limit}")
    out = Path(out_dir)
    existing = read_runs(out / RUNS_FILE)
    try:
        camp = plan_campaign(
            scene_paths, planners, list(seeds), time_limit, budget, buffers, mode, refine, existing
        )
    except SceneError as exc:
        raise BenchError(str(exc)) from None
    solved = failed = 0
    with RunLog(out) as log:
        if engine == "ray":
            outcomes = run_ray(camp.specs, address, planner_fn)
        elif engine == "local":
            outcomes = run_local(camp.specs, workers, planner_fn, max_tasks_per_child)
        else:
            raise BenchError(f"--engine: expected local or ray, got {engine!r}")
        for finished, oc in enumerate(outcomes, start=1):
            log.write(oc)
            solved += oc.row["solved"] == "1"
            failed += oc.row["status"] in ("invalid", "error")
            if on_row is not None:
                on_row(oc.row, finished, len(camp.specs))
    if bounds:
        ensure_bounds(out, [(r["scene"], r["mode"]) for r in read_runs(out / RUNS_FILE)])
    return BenchSummary(str(out), len(camp.specs), camp.done, solved, failed, camp.done_failed)


def spec_dict(spec: RunSpec) -> dict:
    return asdict(spec)
