"""Replay every solved plan of the authors' ``results.csv`` through our validator.

Each plan is decoded (:mod:`planning.paper_results`), replayed under the stacking rules of
its algorithm and costed with the compatibility metric (``paper_metric=True``: the
authors' ring numbering in mobile mode, Euclidean when stationary); it must reproduce
the stored cost within ``tol``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from planning.paper_results import PaperRun, decode_plan, iter_paper_runs, scene_spec
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene
from planning.validate import PlanError, validate


@dataclass(frozen=True)
class ReplayCheck:
    """The outcome of one stored plan."""

    run: PaperRun
    valid: bool
    cost: float | None  # our replayed cost, compatibility metric
    error: float | None  # |ours - theirs|
    reason: str = ""
    cost_true: float | None = None  # the same plan in our true metric

    def matches(self, tol: float) -> bool:
        return self.valid and self.error is not None and self.error <= tol


@dataclass
class ReplaySummary:
    results: str
    scenes: str
    tol: float
    checked: int = 0
    valid: int = 0
    matching: int = 0
    worst_error: float = 0.0
    worst: ReplayCheck | None = None
    failures: list[ReplayCheck] = field(default_factory=list)
    by_setting: dict = field(
        default_factory=dict
    )  # (phi, mode, grid) -> [checked, valid, matching]
    metric_gaps: list[float] = field(default_factory=list)  # mobile: true cost - their-metric cost

    def add(self, check: ReplayCheck) -> None:
        self.checked += 1
        row = self.by_setting.setdefault(check.run.setting, [0, 0, 0])
        row[0] += 1
        if check.valid:
            self.valid += 1
            row[1] += 1
            if (
                check.run.mode == "mobile"
                and check.cost_true is not None
                and check.cost is not None
            ):
                self.metric_gaps.append(check.cost_true - check.cost)
            if check.error is not None and check.error > self.worst_error:
                self.worst_error, self.worst = check.error, check
        if check.matches(self.tol):
            self.matching += 1
            row[2] += 1
        else:
            self.failures.append(check)


class SceneCache:
    """Scenes loaded once per ``(spec, mode)``."""

    def __init__(self, scenes_dir: str | os.PathLike) -> None:
        self.dir = Path(scenes_dir)
        self._cache: dict[tuple[str, str], Scene] = {}

    def get(self, run: PaperRun) -> Scene:
        spec = scene_spec(self.dir, run)
        key = (spec, run.mode)
        if key not in self._cache:
            self._cache[key] = load_scene(spec, mode=run.mode)
        return self._cache[key]


def check_run(run: PaperRun, scene: Scene) -> ReplayCheck:
    """Decode, replay and cost one solved row."""
    try:
        actions = decode_plan(run.codes, scene)
    except (ValueError, IndexError) as exc:
        return ReplayCheck(run, False, None, None, f"undecodable plan: {exc}")
    try:
        cost = validate(scene, actions, stacking=run.stacking, paper_metric=True)
        true = validate(scene, actions, stacking=run.stacking) if scene.mode == "mobile" else cost
    except PlanError as exc:
        return ReplayCheck(run, False, None, None, str(exc))
    error = None if run.cost is None else abs(cost - float(run.cost))
    return ReplayCheck(run, True, cost, error, cost_true=true)


def replay_results(
    results: str | os.PathLike,
    scenes_dir: str | os.PathLike,
    tol: float = 1e-6,
    runs: Iterable[PaperRun] | None = None,
    on_row: Callable[[int], None] | None = None,
) -> ReplaySummary:
    """Check every solved row; a scene that cannot be loaded is a recorded failure."""
    cache = SceneCache(scenes_dir)
    summary = ReplaySummary(results=str(results), scenes=str(scenes_dir), tol=tol)
    rows = runs if runs is not None else iter_paper_runs(results)
    for k, run in enumerate(rows):
        if on_row is not None:
            on_row(k)
        if not run.solved:
            continue
        try:
            scene = cache.get(run)
        except SceneError as exc:
            summary.add(ReplayCheck(run, False, None, None, f"scene: {exc}"))
            continue
        summary.add(check_run(run, scene))
    return summary


def summary_markdown(s: ReplaySummary, command: str = "") -> str:
    """The ``paper_replay.md`` page."""
    lines = [
        "# Replay of the authors' stored plans",
        "",
        "Every solved row of the authors' `results.csv` was decoded from their action codes "
        "(`planning/paper_results.py`), replayed by our independent validator "
        "(`planning.validate`, under the stacking rules of the row's algorithm: NS, SS or DS) "
        "and costed with the compatibility metric (`paper_metric=True`: the authors' ring "
        "numbering in mobile mode, Euclidean when stationary).",
        "",
    ]
    if command:
        lines += ["Command:", "", "```", command, "```", ""]
    lines += [
        f"| plans checked | valid | cost matches (within {s.tol:g}) | worst error (valid plans) |",
        "|---:|---:|---:|---:|",
        f"| {s.checked} | {s.valid} | {s.matching} | {s.worst_error:.3g} |",
        "",
        "Per setting:",
        "",
        "| φ | mode | grid | checked | valid | matching |",
        "|---|---|---|---:|---:|---:|",
    ]
    for (phi, mode, grid), (c, v, m) in sorted(s.by_setting.items()):
        lines.append(f"| {phi:g} | {mode} | {grid[0]}×{grid[1]} | {c} | {v} | {m} |")
    lines.append("")
    if s.worst is not None:
        w = s.worst.run
        lines += [
            f"Worst error: {s.worst_error:.3g} on line {w.line} ({w.alg}, φ={w.phi:g}, {w.mode}, "
            f"grid {w.grid[0]}.{w.grid[1]}, n={w.n}, scene {w.scene_id}).",
            "",
        ]
    if s.metric_gaps:
        gaps = [abs(g) for g in s.metric_gaps]
        differ = sum(g > s.tol for g in gaps)
        lines += [
            f"Mobile plans in our true perimeter metric: {differ} of {len(gaps)} cost differently "
            f"from the authors' ring numbering (largest difference {max(gaps):.3g}, mean "
            f"{sum(gaps) / len(gaps):.3g}); that is why mobile comparisons use `cost_paper`.",
            "",
        ]
    if s.failures:
        lines += [
            f"## Failures ({len(s.failures)})",
            "",
            "| line | alg | setting | n | scene | reason |",
            "|---:|---|---|---:|---:|---|",
        ]
        for f in s.failures[:50]:
            r = f.run
            why = f.reason or f"cost {f.cost:.9g} vs stored {r.cost:.9g} (error {f.error:.3g})"
            lines.append(
                f"| {r.line} | {r.alg} | φ={r.phi:g} {r.mode} {r.grid[0]}.{r.grid[1]} | {r.n} | "
                f"{r.scene_id} | {why} |"
            )
        if len(s.failures) > 50:
            lines.append(f"| … | {len(s.failures) - 50} more | | | | |")
        lines.append("")
    else:
        lines += ["Every stored plan is valid and reproduces its stored cost.", ""]
    return "\n".join(lines)
