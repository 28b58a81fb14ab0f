"""The per-scene lower bound beside a benchmark's runs (issue 14, item 2): computed once per
scene, cached in the run folder, in the report's per-n table; old folders still load."""

from __future__ import annotations

import json
from pathlib import Path

import bench_toy_planner as toy
import pytest

import planning.bench.bounds as bounds_mod
from planning.bench.bounds import (
    BOUNDS_FILE,
    MODEL,
    SceneBound,
    ensure_bounds,
    read_bounds,
)
from planning.bench.report import load_report, report_markdown
from planning.bench.runner import RUNS_FILE, read_runs, run_bench
from planning.bound_groups import bound_over_assignments
from planning.scene_io import load_scene

DATA = Path(__file__).resolve().parents[1] / "data"
SCENES = [f"{DATA / 'paper_phi0.2_g101.201_n4.jsonl'}#{k}" for k in (0, 1, 2)]
REAL = dict(workers=0, budget=5)  # the real planner, repeatable: an expansion budget, seed 0


def _counting(monkeypatch) -> list[tuple[str, str]]:
    """Record every bound actually computed (the real computation still runs)."""
    calls: list[tuple[str, str]] = []
    real = bounds_mod.compute_bound

    def spy(scene: str, mode: str) -> SceneBound:
        calls.append((scene, mode))
        return real(scene, mode)

    monkeypatch.setattr(bounds_mod, "compute_bound", spy)
    return calls


def test_a_tiny_bench_bounds_each_scene_once_and_resume_reuses_them(tmp_path, monkeypatch):
    calls = _counting(monkeypatch)
    out = tmp_path / "runs"
    run_bench(SCENES[:2], ["strap", "strap+ds"], out, 60.0, seeds=[0, 1], **REAL)
    assert sorted(calls) == sorted((s, "mobile") for s in SCENES[:2])  # not per run
    cached = read_bounds(out)
    for s in SCENES[:2]:
        b = cached[(s, "mobile")]
        want = bound_over_assignments(load_scene(s), "ds")
        assert b.bound == pytest.approx(want.value) and b.method == want.method == "dp"
    # resume with one more scene: only that one is bounded
    run_bench(SCENES, ["strap"], out, 60.0, seeds=[0], **REAL)
    assert len(calls) == 3 and calls[-1] == (SCENES[2], "mobile")
    # the report reads the cache: nothing is computed again
    rep = load_report([out])
    assert len(calls) == 3
    md = report_markdown(rep, "t")
    assert "| bound (method) | bound / cost |" in md
    ok = [r for r in rep.runs if r.solved]
    assert len(ok) == len(rep.runs) == 2 * 2 * 2 + 1
    for r in ok:
        b = rep.bound_of(r)
        assert b is not None and r.cost is not None
        assert b.bound is not None and b.bound <= r.cost + 1e-9  # a lower bound on any plan
    row = next(line for line in md.splitlines() if line.startswith("| strap | 4 |"))
    assert "(dp)" in row


def test_an_old_run_folder_without_bounds_still_reports(tmp_path, monkeypatch):
    out = tmp_path / "runs"
    run_bench(SCENES[:1], ["strap"], out, 1.0, workers=0, planner_fn=toy.direct, bounds=False)
    assert not (out / BOUNDS_FILE).exists()
    calls = _counting(monkeypatch)
    rep = load_report([out])  # computes the missing bound and caches it
    assert calls == [(SCENES[0], "mobile")] and (out / BOUNDS_FILE).exists()
    assert rep.bounds[(SCENES[0], "mobile")].method == "dp"
    rep2 = load_report([out], bounds=False)
    assert rep2.bounds == {} and "| — | — |" in report_markdown(rep2, "t")
    assert len(read_runs(out / RUNS_FILE)) == 1


def test_cache_lines_torn_foreign_or_failed(tmp_path):
    d = tmp_path
    good = {"scene": "a", "mode": "mobile", "bound": 1.5, "method": "dp", "seconds": 0.1}
    good["model"] = MODEL
    # a line of an older scene model (none named) is stale, as if it were not there
    stale = {"scene": "s", "mode": "mobile", "bound": 9.0, "method": "dp", "seconds": 0.1}
    (d / BOUNDS_FILE).write_text(
        json.dumps(good) + "\n" + json.dumps(stale) + "\n" + '{"scene": "b"}\n{"scene": "c", "mo'
    )
    assert set(read_bounds(d)) == {("a", "mobile")}
    missing = str(tmp_path / "nope.scene.json")
    got = ensure_bounds(d, [("a", "mobile"), (missing, "mobile")])
    assert got[("a", "mobile")].bound == 1.5
    failed = got[(missing, "mobile")]
    assert failed.bound is None and failed.method.startswith("error:") and "nope" in failed.method
    # the failure is not cached (the file may only be elsewhere from this directory), and
    # the torn line did not swallow a record
    assert set(read_bounds(d)) == {("a", "mobile")}
    calls: list[str] = []

    def never(scene: str, mode: str) -> SceneBound:
        calls.append(scene)
        return SceneBound(scene, mode, 0.0, "dp")

    ensure_bounds(d, [("a", "mobile")], compute=never)
    assert calls == []


def test_cli_no_bounds_writes_no_cache_and_a_report_without_them(tmp_path):
    from dbrp_console.cli import main

    out, rep = tmp_path / "runs", tmp_path / "rep"
    args = ["bench", "--scenes", SCENES[0], "--planners", "strap", "--budget", "5"]
    args += ["--time-limit", "60", "--workers", "0", "--out", str(out)]
    args += ["--report", str(rep), "--no-figures", "--no-bounds"]
    assert main(args) == 0
    assert not (out / BOUNDS_FILE).exists()
    assert "| — | — |" in (rep / "report.md").read_text()
    assert main(["bench", "report", "--runs", str(out), "--out", str(rep), "--no-figures"]) == 0
    assert "(dp) |" in (rep / "report.md").read_text() and (out / BOUNDS_FILE).exists()
