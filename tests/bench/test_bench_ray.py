"""The Ray engine on a local one-CPU Ray instance (skipped when Ray is not installed)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

import bench_toy_planner as toy  # noqa: E402

from planning.bench.runner import read_runs, run_bench  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.mark.slow
def test_ray_engine_matches_local(tmp_path, monkeypatch):
    here = str(Path(__file__).resolve().parent)
    root = str(Path(__file__).resolve().parents[2])
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join([here, root, os.environ.get("PYTHONPATH", "")])
    )
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        specs = [f"{DATA / 'paper_phi0.5_g100.100_n5.jsonl'}#{k}" for k in range(3)]
        a, b = tmp_path / "ray", tmp_path / "local"
        run_bench(
            specs,
            ["strap"],
            a,
            1.0,
            engine="ray",
            planner_fn=toy.direct,
        )
        run_bench(
            specs,
            ["strap"],
            b,
            1.0,
            workers=0,
            planner_fn=toy.direct,
        )
    finally:
        ray.shutdown()
    drop = ("seconds",)

    def rows(d):
        return sorted(
            ({k: v for k, v in r.items() if k not in drop} for r in read_runs(d / "runs.csv")),
            key=lambda r: r["scene"],
        )

    assert rows(a) == rows(b) and len(rows(a)) == 3
