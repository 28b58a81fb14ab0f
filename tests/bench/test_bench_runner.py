"""The benchmark runner's bookkeeping, with test-double planners
(tests/bench/bench_toy_planner.py)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import bench_toy_planner as toy
import pytest

from dbrp_console.commands.bench_progress import BenchProgress
from planning.bench.runner import (
    HISTORY_FILE,
    RUN_COLUMNS,
    RUNS_FILE,
    BenchError,
    nominal_phi,
    parse_planners,
    read_runs,
    run_bench,
)
from planning.generate import GenerateConfig, generate_scene
from planning.scene_io import load_scene, save_scene, scene_to_paper, write_json_atomic
from planning.validate import validate

DATA = Path(__file__).resolve().parents[1] / "data"


def one_object_scenes(folder: Path, count: int = 3, seed: int = 0) -> Path:
    """Trivial 1-object scenes (always solvable by one direct move) in the authors' layout."""
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(count):
        s = generate_scene(GenerateConfig(phi=0.2, n=1), seed, k)
        write_json_atomic(folder / f"scene_{k:04d}.json", scene_to_paper(s, scene_id=k))
    return folder


def rows_of(out: Path) -> list[dict]:
    with (out / RUNS_FILE).open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_rows_are_validated_and_complete(tmp_path):
    scenes = one_object_scenes(tmp_path / "phi_0.2" / "g100.100" / "n1")
    out = tmp_path / "runs"
    s = run_bench(
        [str(scenes)],
        ["strap", "strap+ds"],
        out,
        time_limit=1.0,
        seeds=[0, 1],
        workers=0,
        planner_fn=toy.direct,
    )
    assert (s.ran, s.skipped, s.solved, s.failed) == (12, 0, 12, 0)
    rows = rows_of(out)
    assert len(rows) == 12 and list(rows[0].keys()) == list(RUN_COLUMNS)
    for r in rows:
        assert r["status"] == "ok" and r["solved"] == "1"
        assert (r["phi"], r["mode"], r["grid"], r["n"]) == ("0.2", "stationary", "100.100", "1")
        scene = load_scene(r["scene"])
        assert float(r["cost"]) == pytest.approx(validate(scene, toy.direct(scene).plan))
        assert r["cost_paper"] == r["cost"]  # stationary: the metrics agree
        assert r["actions"] == "1" and r["plan"]
    hist = [json.loads(line) for line in (out / HISTORY_FILE).read_text().splitlines()]
    assert len(hist) == 12 and all(len(h["history"]) == 2 for h in hist)


def test_resume_skips_finished_runs(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=2)
    out = tmp_path / "runs"
    kw = dict(workers=0, planner_fn=toy.direct)
    run_bench([str(scenes)], ["strap"], out, 1.0, seeds=[0], **kw)
    before = (out / RUNS_FILE).read_text()
    s = run_bench([str(scenes)], ["strap"], out, 1.0, seeds=[0], **kw)
    assert (s.ran, s.skipped) == (0, 2)
    assert (out / RUNS_FILE).read_text() == before
    s = run_bench([str(scenes)], ["strap", "mcts"], out, 1.0, seeds=[0], **kw)  # only mcts is new
    assert (s.ran, s.skipped) == (2, 2)
    s = run_bench(
        [str(scenes)], ["strap"], out, 2.0, seeds=[0], **kw
    )  # another time limit is another run
    assert s.ran == 2
    assert len(rows_of(out)) == 6


def test_resume_refuses_other_options_and_changed_scenes(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=2)
    out = tmp_path / "runs"
    kw = dict(workers=0, planner_fn=toy.direct)
    run_bench([str(scenes)], ["strap"], out, 1.0, **kw)
    before = (out / RUNS_FILE).read_text()
    with pytest.raises(BenchError, match="--buffers 4; this campaign asks --buffers 8"):
        run_bench([str(scenes)], ["strap"], out, 1.0, buffers=8, **kw)
    with pytest.raises(BenchError, match="asks --buffers 4 --no-refine"):
        run_bench([str(scenes)], ["strap"], out, 1.0, refine=False, **kw)
    # the same file name with other content (a generator run again) is not the same scene
    again = generate_scene(GenerateConfig(phi=0.2, n=1), 7, 0)
    changed = sorted(scenes.iterdir())[0]
    write_json_atomic(changed, scene_to_paper(again, scene_id=0))
    with pytest.raises(BenchError, match=f"{changed}: the scene file has changed"):
        run_bench([str(scenes)], ["strap"], out, 1.0, **kw)
    assert (out / RUNS_FILE).read_text() == before  # nothing written by a refused campaign


def test_an_older_runs_csv_keeps_its_columns_on_resume(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=2)
    out = tmp_path / "runs"
    kw = dict(workers=0, planner_fn=toy.direct)
    run_bench([str(scenes)], ["strap"], out, 1.0, **kw)
    rows = rows_of(out)
    old = [c for c in RUN_COLUMNS if c not in ("refine", "scene_sha")]
    with (out / RUNS_FILE).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=old, extrasaction="ignore")
        w.writeheader()
        w.writerow(rows[0])  # one run recorded before the columns existed
    s = run_bench([str(scenes)], ["strap"], out, 1.0, **kw)
    assert (s.ran, s.skipped) == (1, 1)
    again = rows_of(out)
    assert list(again[0].keys()) == old and len(again) == 2


def test_earlier_failures_are_counted_on_resume(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=1)
    out = tmp_path / "runs"
    run_bench([str(scenes)], ["strap"], out, 1.0, workers=0, planner_fn=toy.crash)
    s = run_bench([str(scenes)], ["strap"], out, 1.0, workers=0, planner_fn=toy.direct)
    assert (s.ran, s.skipped, s.failed, s.skipped_failed) == (0, 1, 0, 1)


def test_torn_last_row_is_rerun(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=2)
    out = tmp_path / "runs"
    kw = dict(workers=0, planner_fn=toy.direct)
    run_bench([str(scenes)], ["strap"], out, 1.0, **kw)
    text = (out / RUNS_FILE).read_text()
    (out / RUNS_FILE).write_text(text[: len(text) - 40])  # crash in the middle of the last row
    assert len(read_runs(out / RUNS_FILE)) == 1
    s = run_bench([str(scenes)], ["strap"], out, 1.0, **kw)
    assert s.ran == 1
    assert len(read_runs(out / RUNS_FILE)) == 2


def test_invalid_plan_and_crash_are_recorded_failures(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=1)
    out = tmp_path / "runs"
    s = run_bench(
        [str(scenes)],
        ["strap"],
        out,
        1.0,
        workers=0,
        planner_fn=toy.invalid,
    )
    assert (s.solved, s.failed) == (0, 1)
    r = rows_of(out)[0]
    assert r["status"] == "invalid" and r["solved"] == "0" and "off the table" in r["reason"]
    assert r["cost"] == ""
    s = run_bench(
        [str(scenes)],
        ["mcts"],
        out,
        1.0,
        workers=0,
        planner_fn=toy.crash,
    )
    r = rows_of(out)[-1]
    assert r["status"] == "error" and "planner exploded" in r["reason"]


def test_unsolved_is_not_a_failure(tmp_path):
    # two objects that must swap places: the direct planner is blocked
    scene = load_scene(DATA / "paper_phi0.5_g100.100_n5.jsonl#0")
    blocked = [
        k
        for k in range(40)
        if not toy.direct(load_scene(DATA / f"paper_phi0.5_g100.100_n5.jsonl#{k}")).solved
    ]
    assert scene and blocked
    out = tmp_path / "runs"
    s = run_bench(
        [f"{DATA / 'paper_phi0.5_g100.100_n5.jsonl'}#{blocked[0]}"],
        ["strap"],
        out,
        1.0,
        workers=0,
        planner_fn=toy.direct,
    )
    r = rows_of(out)[0]
    assert (s.solved, s.failed) == (0, 0) and r["status"] == "unsolved" and r["reason"] == "blocked"
    assert (r["phi"], r["scene_id"], r["n"]) == ("0.5", str(blocked[0]), "5")


def test_process_pool_gives_the_same_rows(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=3)
    a, b = tmp_path / "inline", tmp_path / "pool"
    run_bench(
        [str(scenes)],
        ["strap"],
        a,
        1.0,
        workers=0,
        planner_fn=toy.direct,
    )
    calls: list[tuple[int, int]] = []
    run_bench(
        [str(scenes)],
        ["strap"],
        b,
        1.0,
        workers=2,
        planner_fn=toy.direct,
        on_row=lambda row, done, total: calls.append((done, total)),
        max_tasks_per_child=1,
    )
    key = lambda r: r["scene"]  # noqa: E731
    strip = ("seconds",)
    ra = [{k: v for k, v in r.items() if k not in strip} for r in sorted(rows_of(a), key=key)]
    rb = [{k: v for k, v in r.items() if k not in strip} for r in sorted(rows_of(b), key=key)]
    assert ra == rb
    assert calls == [(1, 3), (2, 3), (3, 3)]


def test_mode_override_and_dbrp_files(tmp_path):
    folder = tmp_path / "d"
    save_scene(
        generate_scene(GenerateConfig(phi=0.05, n=1, grid=(100, 100)), 0, 0),
        folder / "a.scene.json",
    )
    out = tmp_path / "runs"
    run_bench(
        [str(folder)],
        ["strap"],
        out,
        1.0,
        mode="mobile",
        workers=0,
        planner_fn=toy.direct,
    )
    r = rows_of(out)[0]
    assert r["mode"] == "mobile" and r["phi"] == "0.05"  # no phi_ in the path: the scene's density
    assert r["cost_paper"] != "" and r["cost"] != ""


def test_bad_inputs_name_the_problem(tmp_path):
    with pytest.raises(BenchError, match="unknown planner"):
        parse_planners("strap,astar", known=("strap",))
    with pytest.raises(BenchError, match="no scene files"):
        run_bench([str(tmp_path)], ["strap"], tmp_path / "o", 1.0, workers=0, planner_fn=toy.direct)
    (tmp_path / "bad.json").write_text(
        '{"format": "dbrp-scene/1", "table": {"size": [1, 1]}, "objects": []}'
    )
    with pytest.raises(BenchError, match="bad.json"):
        run_bench(
            [str(tmp_path / "bad.json")],
            ["strap"],
            tmp_path / "o",
            1.0,
            workers=0,
            planner_fn=toy.direct,
        )
    with pytest.raises(BenchError, match="time-limit"):
        run_bench([str(tmp_path)], ["strap"], tmp_path / "o", 0.0)


def test_nominal_phi_from_path():
    s = load_scene(DATA / "paper_phi0.5_g100.100_n5.jsonl#0")
    assert nominal_phi("x/phi_0.2/g100.100/n5.jsonl#0", s) == 0.2
    assert nominal_phi(str(DATA / "paper_phi0.5_g100.100_n5.jsonl#0"), s) == 0.5
    assert nominal_phi("elsewhere.jsonl#0", s) == 0.48


def test_bench_progress_plain_lines_on_a_file():
    buf = io.StringIO()
    with BenchProgress(buf, every_s=0.0) as bar:
        bar({"planner": "strap", "n": "4", "status": "ok", "solved": "1"}, 1, 2)
        bar({"planner": "strap", "n": "4", "status": "invalid", "solved": "0"}, 2, 2)
    out = buf.getvalue().splitlines()
    assert len(out) == 2 and "1/2 solved 1 failed 0" in out[0]
    assert out[-1].startswith("bench ") and "2/2 solved 1 failed 1" in out[-1]
    assert "strap n=4 invalid" in out[-1]


def test_a_bad_runs_csv_is_named_by_file_line_and_column(tmp_path):
    from planning.bench.report_data import typed_run

    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / RUNS_FILE).write_bytes(b"scene,planner\n\xd0\xff\xfe\n")
    with pytest.raises(BenchError, match="not a runs.csv \\(not CSV text"):
        read_runs(tmp_path / "bin" / RUNS_FILE)
    scenes = one_object_scenes(tmp_path / "s", count=1)
    run_bench([str(scenes)], ["strap"], tmp_path / "runs", 1.0, workers=0, planner_fn=toy.direct)
    row = rows_of(tmp_path / "runs")[0]
    with pytest.raises(BenchError, match="line 2: column 'cost': bad value 'abc'"):
        typed_run({**row, "cost": "abc"}, "line 2")
    row.pop("phi")
    with pytest.raises(BenchError, match="line 2: missing column 'phi'"):
        typed_run(row, "line 2")


def test_an_option_the_action_does_not_read_is_refused(tmp_path, capsys):
    from dbrp_console.cli import main

    args = ["bench", "pipeline", "--tasks", "1", "--buffers", "3", "--engine", "ray"]
    assert main([*args, "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert "--buffers, --engine: not an option of dbrp bench pipeline" in err
    assert not (tmp_path / "p").exists()
    assert main(["bench", "report", "--runs", str(tmp_path), "--out", "r", "--tol", "1"]) == 2
    assert "--tol: not an option of dbrp bench report" in capsys.readouterr().err


def test_resume_keeps_both_modes_a_torn_digest_and_an_older_folder(tmp_path):
    scenes = one_object_scenes(tmp_path / "s", count=2)
    out = tmp_path / "runs"
    kw = dict(workers=0, planner_fn=toy.direct)
    run_bench([str(scenes)], ["strap"], out, 1.0, mode="stationary", **kw)
    s = run_bench([str(scenes)], ["strap"], out, 1.0, mode="mobile", **kw)  # not "changed"
    assert (s.ran, s.skipped) == (2, 0)
    # a crash cut the last row inside its digest: that run is run again, nothing refused
    text = (out / RUNS_FILE).read_text()
    (out / RUNS_FILE).write_text(text[: len(text) - 7])
    s = run_bench([str(scenes)], ["strap"], out, 1.0, mode="mobile", **kw)
    assert (s.ran, s.skipped) == (1, 1)
    # a folder from before the refine column, made with --no-refine, resumes with it
    old = tmp_path / "old"
    run_bench([str(scenes)], ["strap"], old, 1.0, refine=False, **kw)
    rows = rows_of(old)
    legacy = [c for c in RUN_COLUMNS if c not in ("refine", "scene_sha")]
    with (old / RUNS_FILE).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=legacy, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    s = run_bench([str(scenes)], ["strap"], old, 1.0, refine=False, **kw)
    assert (s.ran, s.skipped) == (0, 2)


def test_bench_pipeline_takes_its_report_option(tmp_path, capsys):
    from dbrp_console.commands.bench_cmd import USED_BY

    assert "report" in USED_BY["pipeline"]
