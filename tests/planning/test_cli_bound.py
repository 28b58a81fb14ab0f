"""``dbrp bound``: the JSON contract, the paper metric, clear errors."""

import json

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


def test_bad_input_is_exit_2_without_a_traceback(tmp_path, capsys):
    assert main(["bound", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err
    f = tmp_path / "bad.json"
    f.write_text("{not json")
    assert main(["bound", str(f)]) == 2
    assert "bad.json" in capsys.readouterr().err
