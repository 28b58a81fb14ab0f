"""``dbrp run`` end to end on the test-double robot, then ``dbrp review`` of its recording."""

from __future__ import annotations

import io

import pytest

from dbrp_console.cli import main as dbrp
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.review import format_review, read_recording, session_recordings
from planning.plan import load_plan
from planning.scene_io import load_scene
from planning.validate import replay
from tests.console.conftest import BUDGET, DEMO
from tests.console.fakes import FakeDriver


def test_headless_run_and_review(tmp_path):
    out = io.StringIO()
    root = tmp_path / "run"
    code = run_headless(
        RunOptions(
            driver="serial", port="fake", scene=str(DEMO), session_dir=str(root), budget=BUDGET
        ),
        out,
        driver=FakeDriver(),
    )
    assert code == 0, out.getvalue()
    assert "goal: reached" in out.getvalue()

    scene = load_scene(root / "segment-0.scene.json")
    plan = load_plan(root / "segment-0.plan.json", scene)
    costs = replay(scene, plan.actions).action_costs
    review = read_recording(session_recordings(root))
    by_step = review.by_step()
    # every action: what was sent, what the robot answered, its state, and the planned cost
    for k, a in enumerate(plan.actions, start=1):
        kinds = [e.kind for e in by_step[k]]
        assert {"sent", "reply", "step"} <= set(kinds), (k, kinds)
        assert any(e.text.startswith(f"step {k}: {a.describe(scene)}") for e in by_step[k])
        assert any(e.text.startswith(f"step {k} done") for e in by_step[k])
        assert abs(review.action_costs[k] - costs[k - 1]) < 1e-9
    setup = " ".join(e.text for e in by_step[0])
    assert "scene confirmed: 6 objects" in setup and "strap+ds: 5 actions" in setup
    assert review.incumbents["strap+ds"] and review.incumbents["strap+ds"][-1] >= plan.cost - 1e-9
    assert review.positions >= len(plan.actions)
    text = format_review(review)
    assert "== step 3" in text and "open in the Rerun viewer: rerun" in text


def test_failed_step_gives_exit_1(tmp_path):
    out = io.StringIO()
    code = run_headless(
        RunOptions(
            driver="serial",
            port="fake",
            scene=str(DEMO),
            session_dir=str(tmp_path / "s"),
            budget=BUDGET,
        ),
        out,
        driver=FakeDriver(fail_at={2}),
    )
    assert code == 1
    assert "step 3/5 failed" in out.getvalue()


def test_cli_refuses_without_yes_and_names_bad_inputs(tmp_path, capsys):
    assert dbrp(["run", "--driver", "sim", "--scene", str(DEMO)]) == 2
    assert "add --yes" in capsys.readouterr().err
    assert dbrp(["run", "--driver", "sim", "--scene", str(tmp_path / "none.json"), "--yes"]) == 2
    assert "none.json: no such file" in capsys.readouterr().err
    assert (
        dbrp(
            [
                "run",
                "--driver",
                "serial",
                "--scene",
                str(DEMO),
                "--yes",
                "--session-dir",
                str(tmp_path / "s"),
            ]
        )
        == 2
    )
    assert "give the port URL" in capsys.readouterr().err
    assert dbrp(["review", str(tmp_path / "missing.rrd")]) == 2
    assert "missing.rrd: no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.rrd"
    junk.write_bytes(b"not a recording at all")
    assert dbrp(["review", str(junk)]) == 2
    assert "junk.rrd: not a readable Rerun recording" in capsys.readouterr().err


def test_review_command_prints_steps(tmp_path, capsys):
    root = tmp_path / "r"
    assert (
        run_headless(
            RunOptions(
                driver="serial", port="fake", scene=str(DEMO), session_dir=str(root), budget=BUDGET
            ),
            io.StringIO(),
            driver=FakeDriver(),
        )
        == 0
    )
    assert dbrp(["review", str(root / "recording.rrd")]) == 0
    text = capsys.readouterr().out
    assert "== setup (before execution)" in text and "== finish" in text
    assert "reply      ok" in text


def test_dbrp_run_on_the_standin_reaches_the_goal_and_records_images(tmp_path, capsys):
    root = tmp_path / "sim"
    assert (
        dbrp(
            ["run", "--driver", "sim", "--scene", str(DEMO), "--session-dir", str(root)]
            + ["--budget", str(BUDGET), "--yes"]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "sim table: all 6 objects at their goals" in out
    review = read_recording(session_recordings(root))
    assert sorted(review.images[0]) == [
        "/camera/initial/image 640x640",
        "/camera/target/image 640x640",
    ]
    assert "/camera/initial/detections" in review.entities and "/table/initial" in review.entities
    assert "/stacks/target" in review.entities and "/plan/path" in review.entities
    assert any(e.kind == "finish" and "goal reached" in e.text for e in review.events)


def test_run_refuses_bad_planner_time_limit_and_viewer_url(tmp_path, capsys):
    base = [
        "run",
        "--driver",
        "sim",
        "--scene",
        str(DEMO),
        "--yes",
        "--session-dir",
        str(tmp_path / "s"),
    ]
    with pytest.raises(SystemExit) as exc:
        dbrp(base + ["--planner", "bogus"])
    assert exc.value.code == 2 and "--planner: invalid choice: 'bogus'" in capsys.readouterr().err
    assert dbrp(base + ["-t", "nan"]) == 2
    assert "--time-limit: must be a positive number of seconds, got nan" in capsys.readouterr().err
    assert dbrp(base + ["--budget", "0"]) == 2
    assert "--budget: must be a positive count, got 0" in capsys.readouterr().err
    assert dbrp(base + ["--connect", "localhost:9876"]) == 2
    assert (
        "dbrp run: --connect: 'localhost:9876': the scheme must be one of rerun://"
        in capsys.readouterr().err
    )
    assert not (tmp_path / "s").exists()


def test_console_refuses_a_bad_viewer_url(tmp_path, capsys):
    from dbrp_console.app import main as console

    assert console(["--connect", "bogus", "--session-dir", str(tmp_path / "c")]) == 2
    assert "dbrp-console: --connect: 'bogus': the scheme must be one of" in capsys.readouterr().err
