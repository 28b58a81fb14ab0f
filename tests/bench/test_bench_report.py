"""The paper's measures and the Markdown / PNG report."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import bench_toy_planner as toy
import numpy as np
import pytest

from dbrp_console.cli import main
from planning.bench.metrics import compare, esc, incumbent_at, mean_curve, ops, ops_range, pir
from planning.bench.report import load_report, report_markdown, win_tie_loss, write_report
from planning.bench.runner import RUNS_FILE, BenchError, read_runs, run_bench

DATA = Path(__file__).resolve().parents[1] / "data"
SAMPLE = DATA / "paper_results_sample.csv"


def test_esc_ops_pir_as_the_paper_defines():
    assert esc([6.0, 8.0], 4) == pytest.approx(7.0 / 0.5)
    assert esc([], 4) is None
    assert ops_range(0.5) == (5, 6, 7, 8) and ops_range(0.2) == (4, 5, 6, 7, 8)
    val, complete = ops({4: 1.0, 5: 2.0, 6: 3.0, 7: 4.0, 8: 5.0}, ops_range(0.2))
    assert val == pytest.approx(3.0) and complete
    val, complete = ops({5: 2.0, 6: None}, ops_range(0.5))
    assert val == pytest.approx(2.0) and not complete
    assert pir(10.0, 8.0) == pytest.approx(0.2)
    assert pir(None, 8.0) is None


def test_compare_with_tolerance():
    assert compare(1.0, 1.0 + 5e-7) == "tie"
    assert compare(1.0, 1.1) == "win" and compare(1.1, 1.0) == "loss"
    assert compare(None, 1.0) == "loss" and compare(1.0, None) == "win"
    assert compare(None, None) == "both-unsolved"


def test_incumbent_curves():
    t = np.array([0.0, 0.5, 1.0, 2.0])
    got = incumbent_at([(0.4, 5.0), (1.5, 4.0)], t)
    assert math.isnan(got[0]) and list(got[1:]) == [5.0, 5.0, 4.0]
    mean, have = mean_curve([[(0.4, 5.0)], [(0.9, 3.0)]], t)
    assert list(have) == [0, 1, 2, 2] and mean[1] == 5.0 and mean[2] == 4.0


@pytest.fixture()
def runs_dir(tmp_path) -> Path:
    """Toy-planner runs on the authors' phi=0.2 mobile n=4 test scenes (the direct planner
    solves 5 of the first 8)."""
    scenes = tmp_path / "phi_0.2" / "g101.201"
    scenes.mkdir(parents=True)
    shutil.copy(DATA / "paper_phi0.2_g101.201_n4.jsonl", scenes / "n4.jsonl")
    specs = [f"{scenes / 'n4.jsonl'}#{k}" for k in range(8)]
    out = tmp_path / "runs"
    run_bench(
        specs,
        ["strap+ds", "mcts"],
        out,
        1.0,
        workers=0,
        planner_fn=toy.direct,
    )
    return out


def test_report_tables_against_the_authors(runs_dir):
    rep = load_report([runs_dir], SAMPLE)
    assert {pr.alg for pr in rep.paper} == {"StrapGA+S_4b", "Labbe"}
    assert len(rep.paper) == 16  # 8 scenes x 2 planners
    s = rep.settings[0]
    assert s == (0.2, "mobile", (101, 201))
    w = win_tie_loss(rep, s, "strap+ds")
    assert sum(w.values()) == 8
    ours = {r.scene_id: r for r in rep.runs if r.planner == "strap+ds"}
    theirs = {pr.scene_id: pr for pr in rep.paper if pr.alg == "StrapGA+S_4b"}
    expect = {"win": 0, "tie": 0, "loss": 0, "both-unsolved": 0}
    for k, r in ours.items():
        expect[
            compare(
                r.cost_paper if r.solved else None, theirs[k].cost if theirs[k].solved else None
            )
        ] += 1
    assert w == expect
    md = report_markdown(rep, "t")
    assert "| strap+ds | authors (StrapGA+S_4b) | authors' |" in md
    assert "| strap+ds | ours | true |" in md and "| strap+ds | ours | authors' |" in md
    assert "OPS = mean ESC over n = 4..8" in md
    solved = sum(r.solved for r in ours.values())
    assert solved == 5
    assert f"| strap+ds | {solved}/8 (" in md


def test_report_cli_writes_markdown_and_pngs(runs_dir, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "docs" / "bench"
    assert (
        main(
            [
                "bench",
                "report",
                "--runs",
                str(runs_dir),
                "--out",
                str(out),
                "--paper-results",
                str(SAMPLE),
            ]
        )
        == 0
    )
    assert (out / "report.md").exists()
    for name in ("cost_vs_n.png", "actions_vs_n.png", "seconds_vs_n.png", "anytime.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![anytime](anytime.png)" in (out / "report.md").read_text()


def test_report_bad_input(tmp_path, capsys):
    assert (
        main(["bench", "report", "--runs", str(tmp_path / "nope"), "--out", str(tmp_path / "o")])
        == 2
    )
    assert "no such file" in capsys.readouterr().err
    (tmp_path / RUNS_FILE).write_text("a,b\n1,2\n")
    with pytest.raises(BenchError, match="not a runs.csv"):
        read_runs(tmp_path / RUNS_FILE)
    with pytest.raises(BenchError):
        write_report([tmp_path], tmp_path / "o")


def test_bench_cli_end_to_end_with_report(tmp_path, monkeypatch, capsys):
    """`dbrp bench` through the CLI with the toy planner standing in for planning.plan."""
    import planning.bench.runner as runner

    monkeypatch.setattr(runner, "plan", toy.direct)
    scenes = DATA / "paper_phi0.5_g100.100_n5.jsonl"
    out, rep = tmp_path / "runs", tmp_path / "rep"
    args = [
        "bench",
        "--scenes",
        f"{scenes}#0",
        f"{scenes}#1",
        "--planners",
        "strap",
        "--time-limit",
        "1",
        "--workers",
        "0",
        "--out",
        str(out),
        "--report",
        str(rep),
        "--no-figures",
    ]
    assert main(args) == 0
    assert len(read_runs(out / RUNS_FILE)) == 2 and (rep / "report.md").exists()
    assert "bench " in (err := capsys.readouterr().err) and "2/2 solved" in err  # the rich bar
    assert main(args) == 0
    assert "0 runs" in capsys.readouterr().out
    assert (
        main(
            [
                "bench",
                "--scenes",
                str(scenes),
                "--planners",
                "astar",
                "--time-limit",
                "1",
                "--out",
                str(out),
            ]
        )
        == 2
    )
    assert main(["bench", "--scenes", str(scenes), "--out", str(out)]) == 2
