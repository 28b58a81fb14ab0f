"""The benchmark report's data: our runs typed (``Run``), grouped by setting (``Report``)
with the authors' rows beside them, and the numbers the tables compare (ESC, solved
counts, win / tie / loss). See docs/architecture.md, "Benchmarks".
"""

from __future__ import annotations

import math
import os
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning.bench.bounds import BoundKey, SceneBound, ensure_bounds
from planning.bench.metrics import compare, esc
from planning.bench.runs_io import HISTORY_FILE, RUNS_FILE, BenchError, read_histories, read_runs
from planning.paper_results import OURS_TO_ALG, PaperRun, load_paper_runs, parse_grid

Setting = tuple[float, str, tuple[int, int]]  # (phi, mode, grid)


@dataclass(frozen=True)
class Run:
    """One of our runs, typed."""

    scene: str
    scene_id: int | None
    setting: Setting
    n: int
    planner: str
    seed: int
    time_limit: float
    solved: bool
    status: str
    cost: float | None
    cost_paper: float | None
    actions: int | None
    seconds: float | None
    first_s: float | None
    final_s: float | None

    @property
    def paper_key(self) -> tuple:
        return (*self.setting, self.n, self.scene_id)


@dataclass
class Report:
    runs: list[Run]
    paper: list[PaperRun] = field(default_factory=list)  # restricted to our scenes and planners
    histories: list[dict] = field(default_factory=list)
    bounds: dict[BoundKey, SceneBound] = field(default_factory=dict)  # (scene, mode) -> bound

    def bound_of(self, r: Run) -> SceneBound | None:
        """The lower bound of ``r``'s scene (``None``: not computed or not computable)."""
        b = self.bounds.get((r.scene, r.setting[1]))
        return b if b is not None and b.bound is not None else None

    @property
    def settings(self) -> list[Setting]:
        return sorted({r.setting for r in self.runs})

    def planners(self, setting: Setting | None = None) -> list[str]:
        order = ["strap+ds", "strap+ss", "strap", "mcts+ds", "mcts+ss", "mcts"]
        have = {r.planner for r in self.runs if setting is None or r.setting == setting}
        return [p for p in order if p in have] + sorted(have - set(order))

    def ns(self, setting: Setting) -> list[int]:
        return sorted({r.n for r in self.runs if r.setting == setting})


def _f(v: str | None) -> float | None:
    if v is None or str(v).strip() == "":
        return None
    x = float(v)
    return x if math.isfinite(x) else None


def _i(v: str | None) -> int | None:
    f = _f(v)
    return None if f is None else int(f)


def typed_run(row: dict, where: str) -> Run:
    """One ``runs.csv`` row as a :class:`Run`; :class:`BenchError` naming the column."""

    def col(name: str, conv, required: bool = True):
        if name not in row or row[name] is None:
            if required:
                raise BenchError(f"{where}: missing column {name!r}")
            return None
        try:
            return conv(row[name])
        except (TypeError, ValueError):
            raise BenchError(f"{where}: column {name!r}: bad value {row[name]!r}") from None

    return Run(
        scene=col("scene", str),
        scene_id=col("scene_id", _i, False),
        setting=(col("phi", float), col("mode", str), col("grid", parse_grid)),
        n=col("n", int),
        planner=col("planner", str),
        seed=col("seed", int),
        time_limit=col("time_limit", float),
        solved=col("solved", str) == "1",
        status=col("status", str, False) or "",
        cost=col("cost", _f, False),
        cost_paper=col("cost_paper", _f, False),
        actions=col("actions", _i, False),
        seconds=col("seconds", _f, False),
        first_s=col("first_solution_seconds", _f, False),
        final_s=col("final_cost_seconds", _f, False),
    )


def load_report(
    run_dirs: Sequence[str | os.PathLike],
    paper_results: str | os.PathLike | None = None,
    bounds: bool = True,
) -> Report:
    """Our runs from each folder's ``runs.csv`` (the last row of a repeated run wins) plus the
    authors' rows for the same scenes and planners, and (``bounds``) each scene's lower
    bound from the folder's cache, computed and cached where missing
    (:func:`planning.bench.bounds.ensure_bounds`)."""
    by_key: dict[tuple, Run] = {}
    histories: list[dict] = []
    scene_bounds: dict[BoundKey, SceneBound] = {}
    for d in run_dirs:
        p = Path(d)
        path = p / RUNS_FILE if p.is_dir() else p
        if not path.exists():
            raise BenchError(f"{path}: no such file (give the folder `dbrp bench --out` wrote)")
        bound_keys: list[BoundKey] = []
        for k, row in enumerate(read_runs(path), start=2):
            r = typed_run(row, f"{path}: line {k}")
            by_key[(r.scene, r.planner, r.seed, r.time_limit, r.setting[1])] = r
            bound_keys.append((r.scene, r.setting[1]))
        histories += read_histories(path.parent / HISTORY_FILE)
        if bounds:
            scene_bounds.update(ensure_bounds(path.parent, bound_keys))
    runs = list(by_key.values())
    if not runs:
        raise BenchError(f"no runs in {', '.join(map(str, run_dirs))}")
    paper: list[PaperRun] = []
    if paper_results is not None:
        keys = {r.paper_key for r in runs if r.scene_id is not None}
        algs = {OURS_TO_ALG[p] for p in {r.planner for r in runs} if p in OURS_TO_ALG}
        paper = [
            pr
            for pr in load_paper_runs(paper_results)
            if pr.alg in algs and (pr.phi, pr.mode, pr.grid, pr.n, pr.scene_id) in keys
        ]
    return Report(runs, paper, histories, scene_bounds)


def esc_table(costs: dict[int, list[float]], totals: dict[int, int]) -> dict[int, float | None]:
    return {n: esc(costs.get(n, []), totals[n]) for n in totals}


def our_esc(
    rep: Report, setting: Setting, planner: str, paper_metric: bool
) -> dict[int, float | None]:
    costs: dict[int, list[float]] = defaultdict(list)
    totals: dict[int, int] = defaultdict(int)
    for r in rep.runs:
        if r.setting == setting and r.planner == planner:
            totals[r.n] += 1
            c = r.cost_paper if paper_metric else r.cost
            if r.solved and c is not None:
                costs[r.n].append(c)
    return esc_table(costs, totals)


def their_esc(rep: Report, setting: Setting, planner: str) -> dict[int, float | None]:
    alg = OURS_TO_ALG.get(planner)
    costs: dict[int, list[float]] = defaultdict(list)
    totals: dict[int, int] = defaultdict(int)
    for pr in rep.paper:
        if pr.alg == alg and pr.setting == setting:
            totals[pr.n] += 1
            if pr.solved and pr.cost is not None:
                costs[pr.n].append(pr.cost)
    return esc_table(costs, totals)


def solved_counts(rep: Report, setting: Setting, planner: str) -> dict[int, tuple[int, int]]:
    out: dict[int, list[int]] = defaultdict(lambda: [0, 0])
    for r in rep.runs:
        if r.setting == setting and r.planner == planner:
            out[r.n][1] += 1
            out[r.n][0] += r.solved
    return {n: (a, b) for n, (a, b) in out.items()}


def their_solved(rep: Report, setting: Setting, planner: str) -> dict[int, tuple[int, int]]:
    alg = OURS_TO_ALG.get(planner)
    out: dict[int, list[int]] = defaultdict(lambda: [0, 0])
    for pr in rep.paper:
        if pr.alg == alg and pr.setting == setting:
            out[pr.n][1] += 1
            out[pr.n][0] += pr.solved
    return {n: (a, b) for n, (a, b) in out.items()}


def win_tie_loss(rep: Report, setting: Setting, planner: str) -> dict[str, int]:
    """Per scene (and seed): our cost_paper against the authors' matching planner."""
    alg = OURS_TO_ALG.get(planner)
    theirs = {
        (pr.phi, pr.mode, pr.grid, pr.n, pr.scene_id): (pr.cost if pr.solved else None)
        for pr in rep.paper
        if pr.alg == alg and pr.setting == setting
    }
    out = {"win": 0, "tie": 0, "loss": 0, "both-unsolved": 0}
    for r in rep.runs:
        if r.setting == setting and r.planner == planner and r.paper_key in theirs:
            out[compare(r.cost_paper if r.solved else None, theirs[r.paper_key])] += 1
    return out


def mean_of(vals: Iterable[float | None]) -> float | None:
    v = [x for x in vals if x is not None]
    return float(np.mean(v)) if v else None
