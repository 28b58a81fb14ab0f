"""Decoding the authors' results.csv and replaying their plans."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from planning.bench.paper_check import replay_results, summary_markdown
from planning.paper_results import (
    ALG_TO_OURS,
    PaperResultsError,
    alg_info,
    decode_code,
    decode_plan,
    encode_action,
    load_paper_runs,
    scene_spec,
)
from planning.plan import Action
from planning.scene_io import load_scene
from planning.validate import validate

DATA = Path(__file__).resolve().parents[1] / "data"
SAMPLE = DATA / "paper_results_sample.csv"


@pytest.fixture(scope="module")
def scenes_dir(tmp_path_factory) -> Path:
    """The two test copies laid out like the authors' scenes folder."""
    root = tmp_path_factory.mktemp("paper_scenes")
    for name, sub in (
        ("paper_phi0.5_g100.100_n5.jsonl", "phi_0.5/g100.100/n5.jsonl"),
        ("paper_phi0.2_g101.201_n4.jsonl", "phi_0.2/g101.201/n4.jsonl"),
    ):
        (root / sub).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(DATA / name, root / sub)
    return root


def test_alg_names_map_to_ours():
    assert ALG_TO_OURS["StrapGA+S_4b"] == "strap+ds"
    assert ALG_TO_OURS["Labbe"] == "mcts"
    assert alg_info("StrapGA+SS_sort_6b").stacking == "ss"
    assert alg_info("StrapGA+SS_sort_6b").buffers == 6
    assert alg_info("Labbe+S").stacking == "ds"
    assert alg_info("StrapGA_10b").stacking == "ns"
    with pytest.raises(PaperResultsError, match="unknown algorithm"):
        alg_info("Dijkstra")


def test_decode_stack_and_move_codes():
    scene = load_scene(DATA / "paper_phi0.2_g101.201_n4.jsonl#0", mode="mobile")
    ids = scene.ids
    n, (H, W) = 4, scene.grid
    # stack codes: i * (n-1) + jj, j skips i
    assert decode_code(0, scene) == Action("stack", ids[0], on=ids[1])
    assert decode_code(1 * (n - 1) + 0, scene) == Action("stack", ids[1], on=ids[0])
    assert decode_code(1 * (n - 1) + 1, scene) == Action("stack", ids[1], on=ids[2])
    c = n * (n - 1) + 2 * H * W + 7 * W + 9
    assert decode_code(c, scene) == Action("move", ids[2], to=(7, 9))
    for code in (0, 5, 11, c, n * (n - 1) + 3 * H * W + (H - 1) * W + W - 1):
        assert encode_action(decode_code(code, scene), scene) == code
    with pytest.raises(ValueError, match="names object"):
        decode_code(n * (n - 1) + n * H * W, scene)


def test_sample_rows_replay_to_stored_cost(scenes_dir):
    runs = [r for r in load_paper_runs(SAMPLE) if r.solved][:12]
    assert runs
    for r in runs:
        scene = load_scene(scene_spec(scenes_dir, r), mode=r.mode)
        cost = validate(scene, decode_plan(r.codes, scene), stacking=r.stacking, paper_metric=True)
        assert cost == pytest.approx(r.cost, abs=1e-6)


def test_replay_summary_on_sample(scenes_dir):
    s = replay_results(SAMPLE, scenes_dir)
    solved = sum(r.solved for r in load_paper_runs(SAMPLE))
    assert s.checked == solved
    assert s.valid == s.matching == s.checked
    assert s.worst_error < 1e-6
    md = summary_markdown(s)
    assert f"| {s.checked} | {s.valid} | {s.matching} |" in md


def test_tampered_plan_is_a_recorded_mismatch(tmp_path, scenes_dir):
    lines = SAMPLE.read_text().splitlines()
    head, row = lines[0], lines[1].split(",")
    row[7] = str(float(row[7]) + 0.5)  # wrong stored cost
    bad = lines[2].split(",")
    bad[-1] = "0"  # a single stack action: leaves the scene unsolved
    (tmp_path / "r.csv").write_text("\n".join([head, ",".join(row), ",".join(bad)]) + "\n")
    s = replay_results(tmp_path / "r.csv", scenes_dir)
    assert s.checked == 2 and s.valid == 1 and s.matching == 0
    assert "Failures (2)" in summary_markdown(s)


def test_bad_csv_names_file_line_and_column(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("phi,mode\n0.2,mobile\n")
    with pytest.raises(PaperResultsError, match="missing columns"):
        load_paper_runs(p)
    lines = SAMPLE.read_text().splitlines()[:2]
    lines[1] = lines[1].replace("101.201", "101x201", 1)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(PaperResultsError, match=r"line 2: column 'grid'"):
        load_paper_runs(p)
    with pytest.raises(PaperResultsError, match="cannot read"):
        load_paper_runs(tmp_path / "missing.csv")
