"""``dbrp plan`` and ``dbrp validate``: output, files, exit codes, clear errors."""

import json

from dbrp_console.cli import main

PAPER = "tests/data/paper_phi0.5_g100.100_n5.jsonl"


def test_plan_writes_a_plan_that_validates(tmp_path, capsys):
    out = tmp_path / "p.plan.json"
    rc = main(["plan", f"{PAPER}#1", "-t", "20", "--budget", "20", "--seed", "3", "-o", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "return home" in text and "cost" in text
    data = json.loads(out.read_text())
    assert data["format"] == "dbrp-plan/1" and data["planner"] == "strap+ds" and data["actions"]
    rc = main(["validate", f"{PAPER}#1", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and text.startswith("valid:") and f"{data['cost']:.6f}"[:6] in text


def test_plan_json_output(capsys):
    rc = main(["plan", f"{PAPER}#1", "-p", "mcts", "-t", "10", "--budget", "200", "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["planner"] == "mcts"


def test_invalid_plan_names_the_action(tmp_path, capsys):
    plan = {
        "format": "dbrp-plan/1",
        "actions": [{"kind": "stack", "object": "spoon-0", "on": "apple-1"}],
    }
    f = tmp_path / "bad.plan.json"
    f.write_text(json.dumps(plan))
    assert main(["validate", f"{PAPER}#1", str(f)]) == 1
    assert "INVALID: action 1: unknown object 'spoon-0'" in capsys.readouterr().out


def test_bad_scene_is_exit_2_with_a_message(tmp_path, capsys):
    f = tmp_path / "s.scene.json"
    f.write_text(
        json.dumps(
            {
                "format": "dbrp-scene/1",
                "table": {"size": [1, 1]},
                "objects": [
                    {
                        "id": "a",
                        "class": "teapot",
                        "start": {"at": [0.5, 0.5]},
                        "goal": {"at": [0.5, 0.5]},
                    }
                ],
            }
        )
    )
    assert main(["plan", str(f)]) == 2
    err = capsys.readouterr().err
    assert "unknown class 'teapot'" in err and "Traceback" not in err


def test_no_plan_is_exit_3(tmp_path, capsys):
    f = tmp_path / "swap.scene.json"
    f.write_text(
        json.dumps(
            {
                "format": "dbrp-scene/1",
                "table": {"size": [0.03, 0.06]},
                "objects": [
                    {
                        "id": "a",
                        "class": "box",
                        "size": [0.03, 0.03],
                        "start": {"at": [0.01, 0.01]},
                        "goal": {"at": [0.01, 0.04]},
                    },
                    {
                        "id": "b",
                        "class": "box",
                        "size": [0.03, 0.03],
                        "start": {"at": [0.01, 0.04]},
                        "goal": {"at": [0.01, 0.01]},
                    },
                ],
            }
        )
    )
    assert main(["plan", str(f), "-t", "0.5"]) == 3
    assert "no plan" in capsys.readouterr().err
