"""The session without any UI: plan, execute, abort, resume, retry, skip, replan."""

from __future__ import annotations

import json
import threading

import pytest

from dbrp_console.session import Session, SessionError
from dbrp_console.store import SessionFileError
from planning.validate import replay
from tests.console.fakes import FakeDriver


def planned(make_session, driver=None, name="session"):
    s = make_session(name, driver=driver)
    s.load_scene_file(s.config.task)
    s.confirm_scene()
    result = s.plan("strap+ds", 5.0, seed=0)
    assert result.plan is not None, result.message
    s.choose_plan("strap+ds")
    return s


def test_full_run_reaches_goal_and_saves_everything(make_session):
    s = planned(make_session)
    while s.current_step() is not None:
        assert s.execute_next().status == "done"
    summary = s.finish()
    assert summary.goal_reached is True
    assert summary.actions_done == len(s.segment.steps) == summary.actions_planned
    assert summary.cost_executed == pytest.approx(summary.cost_planned)
    data = json.loads((s.store.root / "session.json").read_text())
    assert [st["status"] for st in data["segments"][0]["steps"]] == ["done"] * len(s.segment.steps)
    for name in ("scene.scene.json", "draft.json", "segment-0.plan.json", "plans/strap+ds.plan.json",
                 "recording.rrd"):
        assert (s.store.root / name).is_file(), name


def test_demo_needs_the_dynamic_buffer(make_session):
    """strap+ds stacks the spoon into the bowl and is cheaper than strap on the demo."""
    s = make_session()
    s.load_scene_file(s.config.task)
    scene = s.confirm_scene()
    ds = s.plan("strap+ds", 5.0).plan
    ns = s.plan("strap", 5.0).plan
    assert any(a.kind == "stack" for a in ds.actions)
    assert replay(scene, ds.actions).cost < replay(scene, ns.actions).cost - 0.3


def test_abort_mid_step_then_resume_never_reruns_done_steps(make_session, tmp_path):
    slow = FakeDriver(step_seconds=5.0)
    s = planned(make_session, driver=slow)
    slow.step_seconds = 0.0
    assert s.execute_next().status == "done"
    slow.step_seconds = 5.0
    out = {}
    worker = threading.Thread(target=lambda: out.setdefault("st", s.execute_next()))
    worker.start()
    assert slow.started.wait(5.0)
    s.abort()  # from this (the "UI") thread while execute runs in the worker
    worker.join(5.0)
    assert not worker.is_alive()
    assert out["st"].status == "interrupted" and slow.stops == 1
    with pytest.raises(SessionError, match="step 2 interrupted: retry it, skip it or replan"):
        s.execute_next()
    root = s.store.root
    s.close()

    r = Session.resume(root)
    fresh = FakeDriver()
    r.attach_driver(fresh)
    assert [st.status for st in r.segment.steps][:2] == ["done", "interrupted"]
    r.retry()
    while r.current_step() is not None:
        assert r.execute_next().status == "done"
    assert 0 not in fresh.executed  # the step reported done before the abort never ran again
    assert fresh.executed == list(range(1, len(r.segment.steps)))
    assert r.finish().goal_reached is True
    assert len(r.store.recordings()) == 2  # recording.rrd + recording.part2.rrd
    r.close()


def test_crash_while_running_resumes_as_interrupted(make_session):
    s = planned(make_session)
    s.execute_next()
    st = s.current_step()
    st.status = "running"  # what the folder holds if the process died mid-step
    s.save()
    root = s.store.root
    s.close()
    r = Session.resume(root)
    assert r.current_step().status == "interrupted"
    assert "session ended while this step ran" in r.current_step().message
    r.close()


def test_failure_then_skip_and_replan_from_believed_arrangement(make_session):
    drv = FakeDriver(fail_at={1})
    s = planned(make_session, driver=drv)
    assert s.execute_next().status == "done"
    failed = s.execute_next()
    assert failed.status == "failed" and "gripper" in failed.message
    s.skip()
    believed = s.believed_scene()
    first = s.segment.steps[0].action
    assert believed.obj(first.object).start.at == first.to
    result = s.replan("strap+ds", 5.0)
    assert result.plan is not None and len(s.segments) == 2
    while s.current_step() is not None:
        assert s.execute_next().status == "done"
    summary = s.finish()
    assert summary.goal_reached is True and summary.replans == 1 and summary.actions_skipped == 1


def test_confirming_an_invalid_draft_names_the_problem(make_session):
    s = make_session()
    s.load_scene_file(s.config.task)
    s.edit("set_field", "initial", "apple-1", "x", "0.15")
    s.edit("set_field", "initial", "apple-1", "y", "0.15")
    with pytest.raises(SessionError, match="'bowl-1' and 'apple-1': overlapping footprints in initial"):
        s.confirm_scene()
    assert json.loads((s.store.root / "corrections.json").read_text())[-1]["problems"] == 1


def test_bad_scene_file_and_bad_folder_give_clear_messages(make_session, tmp_path):
    s = make_session()
    bad = tmp_path / "bad.scene.json"
    bad.write_text('{"format": "dbrp-scene/1", "table": {"size": [1, 1]}, "objects": '
                   '[{"id": "x", "class": "teapot", "start": {"at": [0.5, 0.5]}, "goal": {"at": [0.5, 0.5]}}]}')
    with pytest.raises(SessionError, match=r"bad.scene.json: object 'x': unknown class 'teapot'"):
        s.load_scene_file(bad)
    with pytest.raises(SessionFileError, match="session.json: missing"):
        Session.resume(tmp_path / "nowhere")
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "session.json").write_text("{not json")
    with pytest.raises(SessionFileError, match="session.json: not valid JSON"):
        Session.resume(tmp_path / "broken")


def test_abort_before_the_step_is_sent_is_not_lost(make_session):
    drv = FakeDriver()
    s = planned(make_session, driver=drv)
    s.arm()
    s.abort()  # pressed after the UI armed the step but before the worker sent it
    st = s.execute_next()
    assert st.status == "interrupted" and drv.executed == [] and not drv.started.is_set()
    s.retry()
    assert s.execute_next().status == "done" and drv.executed == [0]
