"""Benchmark runner: every planner on every scene, one core per run, resumable.

Runs go to a process pool (``maxtasksperchild``, workers pinned single-threaded) or to a
Ray cluster; the parent writes one row per run to ``runs.csv`` (flushed per row) and the
run's anytime history to ``history.jsonl``. A rerun skips runs already in ``runs.csv``.
Every returned plan is replayed by :func:`planning.validate.validate` before its row is
written; an invalid plan is a recorded failure with the reason.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import multiprocessing
import os
import re
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from planning.api import PLANNERS, plan, stacking_of
from planning.paper_results import encode_action
from planning.scene import Scene, SceneError
from planning.scene_io import iter_scene_files, load_scene
from planning.validate import PlanError, validate

RUNS_FILE = "runs.csv"
HISTORY_FILE = "history.jsonl"
THREAD_VARS = (
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)
RUN_COLUMNS = (
    "scene",
    "scene_name",
    "scene_id",
    "phi",
    "mode",
    "grid",
    "n",
    "planner",
    "seed",
    "time_limit",
    "budget",
    "buffers",
    "status",
    "solved",
    "cost",
    "cost_paper",
    "cost_reported",
    "actions",
    "seconds",
    "first_solution_seconds",
    "final_cost_seconds",
    "expansions",
    "reason",
    "plan",
)
_PHI_RE = re.compile(r"phi_?([0-9]*\.?[0-9]+)")

PlannerFn = Callable[..., object]
RowCallback = Callable[[dict, int, int], None]  # (row, runs finished, runs in the campaign)


class BenchError(ValueError):
    """Bad benchmark input; the message names the file, column or option."""


def nominal_phi(spec: str, scene: Scene) -> float:
    """The setting's density: ``phi_X`` in the scene's path when present (the authors'
    folders, or generated sets named so), else the scene's own density to 2 decimals."""
    m = _PHI_RE.search(spec.replace("\\", "/"))
    if m:
        return float(m.group(1))
    phi = scene.metadata.get("phi")
    if phi is None:
        phi = sum(o.size[0] * o.size[1] for o in scene.objects) / (scene.grid[0] * scene.grid[1])
    return round(float(phi), 2)


def fmt_num(v: float | None, digits: int = 9) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    return f"{v:.{digits}g}"


@dataclass(frozen=True)
class SceneInfo:
    """Where a scene belongs in the tables."""

    spec: str
    name: str
    scene_id: int | None
    phi: float
    mode: str
    grid: tuple[int, int]
    n: int


def scene_info(spec: str, scene: Scene) -> SceneInfo:
    sid = scene.metadata.get("scene_id")
    return SceneInfo(
        spec=spec,
        name=scene.name,
        scene_id=int(sid) if sid is not None else None,
        phi=nominal_phi(spec, scene),
        mode=scene.mode,
        grid=(scene.grid[0], scene.grid[1]),
        n=len(scene.objects),
    )


@dataclass(frozen=True)
class RunSpec:
    """One run: a planner on a scene with a seed and a time limit."""

    scene: str
    planner: str
    seed: int
    time_limit: float
    budget: int | None = None
    buffers: int = 4
    mode: str | None = None  # override of the scene file's robot mode
    refine: bool = True

    def key(self, mode: str) -> tuple:
        return run_key(self.scene, self.planner, self.seed, self.time_limit, self.budget, mode)


def run_key(scene: str, planner: str, seed, time_limit, budget, mode: str) -> tuple:
    """What makes two runs the same run (for resuming)."""
    b = "" if budget in (None, "") else str(int(budget))
    return (str(scene), str(planner), int(seed), fmt_num(float(time_limit), 6), b, str(mode))


def row_key(row: dict) -> tuple:
    return run_key(
        row["scene"], row["planner"], row["seed"], row["time_limit"], row["budget"], row["mode"]
    )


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


# ----------------------------------------------------------------------------- files


def read_runs(path: str | os.PathLike) -> list[dict]:
    """Rows of a ``runs.csv``; a torn last line (crash mid-write) is skipped."""
    p = Path(path)
    if not p.exists():
        return []
    try:
        with p.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [
                c
                for c in ("scene", "planner", "seed", "time_limit", "mode", "solved")
                if c not in (reader.fieldnames or [])
            ]
            if missing:
                raise BenchError(f"{p}: not a runs.csv (missing columns: {', '.join(missing)})")
            rows = []
            for row in reader:
                if None in row.values() or row.get("plan") is None:
                    continue  # torn row
                rows.append(row)
            return rows
    except OSError as exc:
        raise BenchError(f"{p}: cannot read file: {exc.strerror}") from None


class RunLog:
    """Appends rows to ``runs.csv`` and histories to ``history.jsonl``, flushed per run."""

    def __init__(self, out_dir: str | os.PathLike) -> None:
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.runs_path = self.dir / RUNS_FILE
        self.history_path = self.dir / HISTORY_FILE
        fresh = not self.runs_path.exists() or self.runs_path.stat().st_size == 0
        _end_with_newline(self.runs_path)
        _end_with_newline(self.history_path)
        self._runs = self.runs_path.open("a", newline="")
        self._writer = csv.DictWriter(self._runs, fieldnames=RUN_COLUMNS, extrasaction="ignore")
        if fresh:
            self._writer.writeheader()
            self._runs.flush()
        self._hist = self.history_path.open("a")

    def write(self, outcome: RunOutcome) -> None:
        self._writer.writerow(outcome.row)
        self._runs.flush()
        r = outcome.row
        rec = {
            "scene": r["scene"],
            "planner": r["planner"],
            "seed": int(r["seed"]),
            "time_limit": float(r["time_limit"]),
            "budget": r["budget"] or None,
            "mode": r["mode"],
            "phi": float(r["phi"]),
            "grid": r["grid"],
            "n": int(r["n"]),
            "solved": r["solved"] == "1",
            "history": [[round(t, 6), c] for t, c in outcome.history],
        }
        self._hist.write(json.dumps(rec) + "\n")
        self._hist.flush()

    def close(self) -> None:
        self._runs.close()
        self._hist.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _end_with_newline(p: Path) -> None:
    if p.exists() and p.stat().st_size > 0:
        with p.open("rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                fh.write(b"\n")


def read_histories(path: str | os.PathLike) -> list[dict]:
    p = Path(path)
    if not p.exists():
        return []
    out = []
    for line in p.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # torn line
    return out


# ----------------------------------------------------------------------------- planning the campaign


@dataclass
class Campaign:
    specs: list[RunSpec]  # still to run
    done: int  # already in runs.csv
    infos: dict[str, SceneInfo]


def plan_campaign(
    scene_paths: Iterable[str],
    planners: list[str],
    seeds: list[int],
    time_limit: float,
    budget: int | None = None,
    buffers: int = 4,
    mode: str | None = None,
    refine: bool = True,
    existing: Iterable[dict] = (),
) -> Campaign:
    """Every (scene, planner, seed) run not already in ``existing``; scenes are loaded here
    so that a bad file stops the campaign before it starts, with its name."""
    specs_all = list(iter_scene_files(list(scene_paths)))
    if not specs_all:
        raise BenchError(f"no scene files under {', '.join(map(str, scene_paths))}")
    infos: dict[str, SceneInfo] = {}
    for spec in specs_all:
        infos[spec] = scene_info(spec, load_scene(spec, mode=mode))
    done_keys = {row_key(r) for r in existing}
    todo, done = [], 0
    for spec in specs_all:
        for planner in planners:
            for seed in seeds:
                rs = RunSpec(spec, planner, seed, time_limit, budget, buffers, mode, refine)
                if rs.key(infos[spec].mode) in done_keys:
                    done += 1
                else:
                    todo.append(rs)
    return Campaign(todo, done, infos)


def parse_planners(text: str, known: Iterable[str] | None = None) -> list[str]:
    """``"strap+ds,strap"`` -> list; unknown names are an error naming them."""
    if known is None:
        known = PLANNERS
    names = [p.strip().lower() for p in text.split(",") if p.strip()]
    if not names:
        raise BenchError("--planners: give at least one planner")
    bad = [p for p in names if p not in known]
    if bad:
        raise BenchError(
            f"--planners: unknown planner(s) {', '.join(bad)} (known: {', '.join(known)})"
        )
    return list(dict.fromkeys(names))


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
) -> BenchSummary:
    """Run (or resume) a campaign into ``out_dir``. ``on_row(row, done, total)`` hears of each
    finished run (the console draws its progress bar from it; the library draws nothing)."""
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
    return BenchSummary(str(out), len(camp.specs), camp.done, solved, failed)


def spec_dict(spec: RunSpec) -> dict:
    return asdict(spec)
