"""The benchmark end to end on the stand-in: tasks run, rows written, a rerun resumes,
and the closed loop sees what a wrong first reading missed. Planning uses expansion
budgets (repeatable), never wall time."""

from __future__ import annotations

import json

import pytest

from dbrp_console.cli import main
from dbrp_console.pipeline.artifacts import load_rows, task_dir
from dbrp_console.pipeline.bench import PipelineError, run_pipeline
from dbrp_console.pipeline.oracle import OracleEyes
from dbrp_console.pipeline.report import write_report
from dbrp_console.pipeline.runner import TaskTrace, run_task
from drivers.render import KitchenRenderer
from tests.pipeline.helpers import DroppingEyes, small_options, write_task_scenes


@pytest.fixture(scope="module")
def renderer():
    r = KitchenRenderer()
    yield r
    r.close()


def _run_one(renderer, eyes, **opts) -> dict:
    trace = TaskTrace()
    try:
        return run_task(0, small_options(objects=3, **opts), eyes, renderer, trace)
    finally:
        if trace.staged is not None:
            trace.staged.close()


def test_two_tasks_end_to_end_with_the_oracle_then_resume(tmp_path):
    out = tmp_path / "run"
    opts = small_options(perception="oracle")
    s = run_pipeline(out, opts, 2, workers=0, eyes=OracleEyes())
    assert (s.ran, s.skipped, s.solved) == (2, 0, 2)
    rows = load_rows(out / "tasks.jsonl")
    assert sorted(r["index"] for r in rows) == [0, 1]
    for r in rows:
        assert r["solved"] and r["cause"] is None and r["perception_ok"]
        assert r["actions_executed"] == r["actions_planned"] > 0
        # the stand-in follows the plan: the cost measured from where it gripped and
        # let go is the planned cost, and (perfect perception) the true scene's
        assert r["cost_executed"] == pytest.approx(r["cost_planned"], abs=1e-6)
        assert r["cost_planned"] == pytest.approx(r["cost_true"], abs=1e-6)
        d = task_dir(out, r["index"])
        for name in ("initial.png", "target.png", "final.png", "recording.rrd", "scene.json"):
            assert (d / name).stat().st_size > 0, name
        assert json.loads((d / "initial.camera.json").read_text())["format"] == "dbrp-camera/1"
    # a rerun skips what is done; other options into the same folder are refused
    again = run_pipeline(out, opts, 2, workers=0, eyes=OracleEyes())
    assert (again.ran, again.skipped) == (0, 2)
    other = r"run.json: this folder's run has other options \(objects 5 there, 4 here"
    with pytest.raises(PipelineError, match=other):
        run_pipeline(out, small_options(perception="oracle", objects=4), 2, eyes=OracleEyes())
    report = write_report([out], tmp_path / "report")
    text = report.read_text()
    assert "**2/2**" in text and "No task failed." in text


def test_a_missed_object_fails_open_loop_and_the_read_back_says_so(renderer):
    row = _run_one(renderer, DroppingEyes())
    assert not row["solved"] and row["stopped"] is None
    assert row["cause"]["stage"] == "perception" and row["cause"]["kind"] == "count"
    assert "wanted within 10 mm" in row["goal"]  # the read-back shows the mismatch


def test_closed_loop_stops_at_the_first_look_that_differs(renderer):
    row = _run_one(renderer, DroppingEyes(), verify_steps=True)
    assert not row["solved"]
    assert row["stopped"].startswith("closed loop: the table differs")
    assert row["actions_executed"] == 1


def test_closed_loop_replans_from_the_perceived_table_and_solves(renderer):
    eyes = DroppingEyes()
    row = _run_one(renderer, eyes, verify_steps=True, auto_replan=1)
    assert row["solved"], row["goal"]
    assert row["replans"] == 1 and eyes.pairs == 2
    assert row["perception_faults"][0]["kind"] == "count"
    assert eyes.dropped in row["perception_faults"][0]["message"]


def test_bad_options_get_clear_messages(tmp_path, capsys):
    out = str(tmp_path / "x")
    assert main(["bench", "pipeline", "--out", out, "--auto-replan", "1"]) == 2
    assert "--auto-replan needs --verify-steps" in capsys.readouterr().err
    assert main(["bench", "pipeline", "--out", out, "--seed", "1", "2"]) == 2
    assert "--seed: give one seed" in capsys.readouterr().err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not weights")
    assert main(["bench", "pipeline", "--out", out, "--weights", str(bad)]) == 2
    assert "bad" in capsys.readouterr().err


def test_task_scenes_are_valid_scene_files(tmp_path):
    from planning.scene import check_scene
    from planning.scene_io import load_scene

    paths = write_task_scenes(tmp_path, seed=0, count=2, objects=5)
    for p in paths:
        scene = load_scene(p)
        assert len(scene.objects) == 5 and not check_scene(scene)


def test_a_folder_written_before_an_option_existed_resumes(tmp_path):
    from dbrp_console.pipeline.bench import open_run
    from dbrp_console.pipeline.runner import RunOptions

    opts = small_options(perception="oracle")
    open_run(tmp_path, opts, 2, {"perception": "oracle"})
    head = json.loads((tmp_path / "run.json").read_text())
    del head["options"]["settle"]  # as written before --settle
    (tmp_path / "run.json").write_text(json.dumps(head))
    open_run(tmp_path, opts, 2, {"perception": "oracle"})  # the default: the same run
    with pytest.raises(PipelineError, match=r"settle False there, True here"):
        open_run(
            tmp_path, RunOptions(**{**opts.to_dict(), "settle": True}), 2, {"perception": "oracle"}
        )


def test_the_settle_pass_picks_an_object_where_an_earlier_plan_let_it_go():
    from dbrp_console.pipeline.settle import pick_point
    from drivers.base import Step
    from vision.perceived import ObjectView, PerceivedObject, PerceivedScene

    def move(oid, pick, place):
        return Step(0, oid, "move", pick, place, 0.01, 0.0, 0.2)

    def read(oid, xy):
        v = ObjectView((0, 0, 0, 0), (0, 0, 0, 0), (0, 0), xy, xy, None, 1.0, 1.0, 0.02)
        return PerceivedObject(oid, "knife", {"knife": 1.0}, (0.03, 0.19), v, v, 1.0)

    # before a replan the robot let knife-1 go at (0.40, 0.30); the replan's reading calls
    # it knife-2 and reads it 8 mm off: it is gripped where it was let go, not at the reading
    earlier = [move("knife-1", (0.10, 0.10), (0.40, 0.30))]
    now = [move("fork-1", (0.70, 0.70), (0.60, 0.60))]
    pair = PerceivedScene([read("knife-2", (0.408, 0.30)), read("fork-1", (0.60, 0.60))])
    assert pick_point(now, earlier, "knife-2", pair) == (0.40, 0.30)
    assert pick_point(now, earlier, "fork-1", pair) == (0.60, 0.60)  # this plan's own move
    # something was picked from there since: the release point no longer says anything
    later = [*now, move("spoon-1", (0.401, 0.30), (0.20, 0.80))]
    assert pick_point(later, earlier, "knife-2", pair) == (0.408, 0.30)


def _scripted_settle(monkeypatch, looks, planner="strap+ds", carried=False):
    """The pipeline's settle pass on a scripted table: ``looks[k]`` is what the
    alignment of look k+1 says of one object on the table; the moves are recorded."""
    from dbrp_console.pipeline import settle as pass_
    from drivers.base import StepReport, StepStatus
    from planning.plan import Action
    from tests.pipeline.helpers import task_scene

    scene = task_scene(0, 0, objects=3)
    oid = next(o.id for o in scene.objects if o.start.on is None and o.goal.on is None)
    said = iter(looks)
    monkeypatch.setattr(pass_, "align_pair", lambda *a, **k: {oid: next(said)})
    moves = []

    class Sim:
        def shoot(self, rig, rng):
            return None

        def check_steps(self, steps):
            pass

    def run_step(step):
        moves.append(step)
        return StepReport(step.index, StepStatus.DONE)

    class Pair:  # with carried: something stands on the object in the target reading
        objects = [type("O", (), {"target": type("V", (), {"on": oid})()})()] if carried else []

    rig = type("Rig", (), {"camera": None})()
    goal = [Action("move", oid, to=scene.obj(oid).goal.at)]
    steps = [pass_.shift_step(scene, [], oid, (0.3, 0.3), (0.0, 0.0), 0)]
    steps[0] = type(steps[0])(**{**steps[0].__dict__, "kind": "move"})
    log = pass_.settle(
        Sim(), rig, None, None, None, scene, goal, steps, Pair(), run_step, planner=planner
    )
    return oid, log, moves


def test_a_settle_move_the_next_look_does_not_confirm_is_set_back(monkeypatch):
    from vision.align import Alignment

    first = Alignment((0.01, 0.0), 0.0, 0.9, 500)  # trusted: 1 cm off
    worse = Alignment((-0.012, 0.0), 0.0, 0.8, 500)  # after the move: off the other way
    oid, log, moves = _scripted_settle(monkeypatch, [first, worse, worse])
    assert [m.description.split(" ")[0] for m in moves] == ["settle", "undo:"]
    assert moves[1].pick == moves[0].place and moves[1].place == moves[0].pick
    assert [r.status for r in log if r.acted] == ["done", "undone"]
    # confirmed: the look after finds it where the target image shows it, no undo
    near = Alignment((0.001, 0.0), 0.0, 0.9, 500)
    _, log, moves = _scripted_settle(monkeypatch, [first, near])
    assert len(moves) == 1 and [r.status for r in log if r.acted] == ["done"]


def test_without_dynamic_stacking_a_base_that_carries_something_is_not_settled(monkeypatch):
    from vision.align import Alignment

    first = Alignment((0.01, 0.0), 0.0, 0.9, 500)
    _, log, moves = _scripted_settle(monkeypatch, [first], "strap+ss", carried=True)
    assert moves == [] and [r.status for r in log] == ["carries"]
    near = Alignment((0.001, 0.0), 0.0, 0.9, 500)
    _, log, moves = _scripted_settle(monkeypatch, [first, near], "strap+ds", carried=True)
    assert len(moves) == 1  # under dynamic stacking its stack rides along
