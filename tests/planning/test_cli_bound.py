"""``dbrp bound``: the JSON contract, the paper metric, clear errors."""

import json

import pytest

from dbrp_console.cli import main
from planning import load_scene, plan
from planning.bound import lower_bound
from planning.problem import compile_problem

MOBILE = "tests/data/paper_phi0.2_g101.201_n4.jsonl#1"
STATIONARY = "tests/data/paper_phi0.5_g100.100_n5.jsonl#1"


def test_json_is_exactly_bound_and_method(capsys):
    assert main(["bound", STATIONARY, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"bound", "method"} and data["method"] == "dp"
    p = compile_problem(load_scene(STATIONARY), "ds")
    assert data["bound"] == round(lower_bound(p).value, 9)


def test_bound_is_below_a_plan_and_paper_metric_changes_the_number(capsys):
    assert main(["bound", MOBILE, "--json"]) == 0
    true_b = json.loads(capsys.readouterr().out)["bound"]
    assert main(["bound", MOBILE, "--json", "--paper-metric"]) == 0
    paper_b = json.loads(capsys.readouterr().out)["bound"]
    assert paper_b != true_b
    res = plan(load_scene(MOBILE), "strap+ds", budget=30, seed=0, time_limit=60)
    assert res.plan is not None and true_b <= res.plan.cost + 1e-9


def test_text_output(capsys):
    assert main(["bound", STATIONARY]) == 0
    assert capsys.readouterr().out.startswith("lower bound ")


def test_text_output_names_each_relaxation_and_the_bound_is_their_largest(capsys):
    """Which relaxation decided is on the second line: the bound is the largest part."""
    assert main(["bound", STATIONARY]) == 0
    lines = capsys.readouterr().out.splitlines()
    value = float(lines[0].split()[2])
    assert lines[1].startswith("the largest of: the DP with one buffer tracked ")
    parts = [float(chunk.rsplit(" ", 1)[1]) for chunk in lines[1].split(": ", 1)[1].split(", ")]
    assert len(parts) == 3  # stationary, 5 objects to move: the buffers DP runs too
    assert max(parts) == pytest.approx(value, abs=1e-6)
    assert main(["bound", MOBILE]) == 0  # on the ring too, up to 5 objects to move
    assert "every buffer at once" in capsys.readouterr().out


def test_bad_input_is_exit_2_without_a_traceback(tmp_path, capsys):
    assert main(["bound", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err
    f = tmp_path / "bad.json"
    f.write_text("{not json")
    assert main(["bound", str(f)]) == 2
    assert "bad.json" in capsys.readouterr().err
