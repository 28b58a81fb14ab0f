"""``tools.plan_check``: per-scene figures for before / after comparisons; under a budget
the same plan hash on every run (what makes two planner versions diffable)."""

import hashlib
from pathlib import Path

from planning.api import plan
from planning.scene_io import load_scene
from tools.plan_check import main

DATA = Path(__file__).resolve().parents[1] / "data"


def test_budget_lines_name_the_plan_and_repeat(capsys):
    specs = [f"{DATA / 'paper_phi0.5_g100.100_n4.jsonl'}#{k}" for k in (0, 2)]
    assert main(["--budget", "2", *specs]) == 0
    first = capsys.readouterr()
    lines = first.out.splitlines()
    assert lines[0].endswith("unsolved: " + plan(load_scene(specs[0]), budget=2).message)
    r = plan(load_scene(specs[1]), "strap+ds", time_limit=1e9, seed=0, budget=2)
    assert r.plan is not None
    digest = hashlib.md5(repr(r.plan.actions).encode()).hexdigest()[:8]
    assert lines[1] == f"paper_phi0.5_g100.100_n4.jsonl#2 cost {r.plan.cost:.6f} plan {digest}"
    assert "solved 1, mean cost" in first.err
    assert main(["--budget", "2", *specs]) == 0
    assert capsys.readouterr().out == first.out
