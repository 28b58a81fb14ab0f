"""``dbrp plan`` and ``dbrp validate``: output, files, exit codes, clear errors."""

import json
from pathlib import Path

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


def test_plan_file_fields_and_outputs_are_checked(tmp_path, capsys):
    out = tmp_path / "p.plan.json"
    assert main(["plan", f"{PAPER}#1", "--budget", "20", "-q", "-o", str(out)]) == 0
    good = json.loads(out.read_text())
    capsys.readouterr()
    for change, message in (
        ({"cost": "x"}, "\"cost\" must be a number, got 'x'"),
        ({"seconds": float("inf")}, '"seconds" must be a number, got inf'),
    ):
        f = tmp_path / "bad.plan.json"
        f.write_text(json.dumps({**good, **change}))
        assert main(["validate", f"{PAPER}#1", str(f)]) == 2
        assert message in capsys.readouterr().err
    moved = json.loads(json.dumps(good))
    first = next(a for a in moved["actions"] if a["kind"] == "move")
    first["to"] = [float("nan"), 0.5]
    f.write_text(json.dumps(moved))
    assert main(["validate", f"{PAPER}#1", str(f)]) == 2
    assert 'needs "to": [x, y] in metres, got [nan, 0.5]' in capsys.readouterr().err
    f.write_text(json.dumps({**good, "scene": "another"}))
    assert main(["validate", f"{PAPER}#1", str(f)]) == 0
    assert "note: the plan file was made for scene 'another'" in capsys.readouterr().out
    # the plan never overwrites its own scene file
    scene = tmp_path / "s.jsonl"
    text = Path(PAPER).read_text()
    scene.write_text(text)
    assert main(["plan", f"{scene}#1", "--budget", "20", "-q", "-o", str(scene)]) == 2
    assert "that is the scene file" in capsys.readouterr().err
    assert scene.read_text() == text
