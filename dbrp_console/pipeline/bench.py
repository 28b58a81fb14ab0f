"""``dbrp bench pipeline``'s campaign: tasks ``0..N-1`` of one run, in worker processes,
one row per task appended to ``OUT/tasks.jsonl`` as each finishes, resumable.

Task ``k`` depends on ``(seed, k)`` and the run's options alone (not on the worker
count); a rerun into the same folder skips the tasks whose rows are there, and refuses
a folder written with other options or other weights (``OUT/run.json``).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dbrp_console.pipeline.artifacts import load_rows, write_task
from dbrp_console.pipeline.runner import RunOptions, TaskTrace, run_task
from planning.scene_io import write_json_atomic

RUN_FORMAT = "dbrp-pipeline-run/1"
ROWS_FILE = "tasks.jsonl"
RUN_FILE = "run.json"
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


class PipelineError(ValueError):
    """A run cannot start (bad options, a folder written by another run); the message
    names the file or option."""


def make_eyes(perception: str, weights: str | None):
    """The perception a run uses: the trained networks, or the labelled oracle."""
    if perception == "oracle":
        from dbrp_console.pipeline.oracle import OracleEyes

        return OracleEyes()
    if perception != "vision":
        raise PipelineError(f"--perception must be vision or oracle, got {perception!r}")
    from dbrp_console.pipeline.eyes import VisionEyes

    return VisionEyes.load(weights, threads=1)


def weights_identity(perception: str, weights: str | None) -> dict:
    """Which weights a run used (file and sha256 from its sidecar), for the header."""
    if perception != "vision":
        return {"perception": perception}
    from vision.weights import DEFAULT_WEIGHTS, sidecar_path

    path = Path(weights) if weights else DEFAULT_WEIGHTS
    try:
        side = json.loads(sidecar_path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise PipelineError(
            f"{sidecar_path(path)}: cannot read the weights sidecar ({exc})"
        ) from None
    return {"perception": "vision", "weights": str(path), "sha256": side.get("sha256")}


def open_run(out: Path, opts: RunOptions, tasks: int, identity: dict) -> None:
    """Write ``OUT/run.json``, or check that the one there describes this run."""
    if out.exists() and not out.is_dir():
        raise PipelineError(f"{out}: exists and is not a folder")
    head = {"format": RUN_FORMAT, "options": opts.to_dict(), "tasks": tasks, **identity}
    meta = out / RUN_FILE
    if meta.exists():
        try:
            old = json.loads(meta.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise PipelineError(f"{meta}: cannot read ({exc})") from None
        was, now = old.get("options"), head["options"]
        if isinstance(was, dict):  # an option added since that folder was written
            was = {**RunOptions().to_dict(), **was}
        if isinstance(was, dict) and was != now:  # name the options that differ
            diff = [
                f"{k} {was.get(k)!r} there, {now.get(k)!r} here"
                for k in sorted(set(was) | set(now))
                if was.get(k) != now.get(k)
            ]
            raise PipelineError(
                f"{meta}: this folder's run has other options ({'; '.join(diff)}): use "
                "another folder, or the same options to resume"
            )
        if not isinstance(was, dict):
            raise PipelineError(f"{meta}: field 'options' is {was!r}, not an object")
        for key in ("format", "sha256", "perception"):
            if old.get(key) != head.get(key):
                raise PipelineError(
                    f"{meta}: field {key!r} is {old.get(key)!r}, this run's is {head.get(key)!r} "
                    "(use another folder, or the same options to resume)"
                )
        head["tasks"] = max(int(old.get("tasks", 0)), tasks)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(meta, head)


# ---------------------------------------------------------------------- workers
_worker: dict = {}


def _init(opts: RunOptions, weights: str | None, out: str, record: bool, eyes=None) -> None:
    from drivers.render import KitchenRenderer

    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
    _worker.update(
        opts=opts,
        out=Path(out),
        record=record,
        renderer=KitchenRenderer(),
        eyes=eyes if eyes is not None else make_eyes(opts.perception, weights),
    )


def _do(index: int) -> dict:
    """One task, its files written; an unexpected error is the task's row, not the end
    of the campaign."""
    w = _worker
    trace = TaskTrace()
    t0 = time.perf_counter()
    try:
        row = run_task(index, w["opts"], w["eyes"], w["renderer"], trace)
        write_task(w["out"], row, trace, w["record"])
    except Exception as exc:  # noqa: BLE001 (the row says what broke; the campaign goes on)
        last = traceback.extract_tb(exc.__traceback__)[-1]
        row = {
            "index": index,
            "name": f"task-{index:04d}",
            "solved": False,
            "error": f"{type(exc).__name__}: {exc} ({Path(last.filename).name}:{last.lineno})",
            "cause": {"stage": "harness", "kind": "error", "message": str(exc)},
        }
    finally:
        if trace.staged is not None:
            trace.staged.close()
    row["wall_seconds"] = round(time.perf_counter() - t0, 3)
    return row


@dataclass
class CampaignStats:
    ran: int
    skipped: int
    solved: int
    seconds: float


def run_pipeline(
    out: str | Path,
    opts: RunOptions,
    tasks: int,
    workers: int = 1,
    weights: str | None = None,
    record: bool = True,
    on_row: Callable[[dict, int, int], None] | None = None,
    eyes=None,
) -> CampaignStats:
    """Run tasks ``0..tasks-1`` (those not already in ``OUT/tasks.jsonl``) with
    ``workers`` processes (0 or 1: in this process, where ``eyes`` may be given)."""
    out = Path(out)
    if tasks < 1:
        raise PipelineError(f"--tasks must be at least 1, got {tasks}")
    if workers < 0:
        raise PipelineError(f"--workers must not be negative, got {workers}")
    if opts.auto_replan < 0:
        raise PipelineError(f"--auto-replan must not be negative, got {opts.auto_replan}")
    if opts.auto_replan and not opts.verify_steps:
        raise PipelineError("--auto-replan needs --verify-steps (it replans after a look)")
    if eyes is None:
        make_eyes(opts.perception, weights)  # a bad weights file fails here, not per task
        identity = weights_identity(opts.perception, weights)
    else:
        identity = {"perception": opts.perception, "eyes": eyes.source}
    open_run(out, opts, tasks, identity)
    rows_path = out / ROWS_FILE
    done = {r["index"] for r in load_rows(rows_path) if "index" in r}
    todo = [k for k in range(tasks) if k not in done]
    t0 = time.perf_counter()
    solved = n = 0
    with rows_path.open("a") as fh:

        def take(row: dict) -> None:
            nonlocal solved, n
            fh.write(json.dumps(row, sort_keys=True) + "\n")
            fh.flush()
            n += 1
            solved += bool(row.get("solved"))
            if on_row:
                on_row(row, n, len(todo))

        if workers <= 1 or len(todo) <= 1:
            _init(opts, weights, str(out), record, eyes)
            try:
                for k in todo:
                    take(_do(k))
            finally:
                _worker.pop("renderer").close()
                _worker.clear()
        else:
            ctx = mp.get_context("spawn")
            with ctx.Pool(workers, _init, (opts, weights, str(out), record)) as pool:
                for row in pool.imap_unordered(_do, todo):
                    take(row)
    return CampaignStats(n, len(done), solved, time.perf_counter() - t0)
