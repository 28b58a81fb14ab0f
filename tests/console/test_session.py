"""The session without any UI: plan, execute, abort, resume, retry, skip, replan."""

from __future__ import annotations

import json
import re
import threading

import numpy as np
import pytest

from dbrp_console.draft import DraftError
from dbrp_console.editcmd import apply_command
from dbrp_console.session import ConnectConfig, Session, SessionError
from dbrp_console.store import SessionFileError
from drivers.base import StepStatus
from planning.validate import replay
from tests.console.conftest import DEMO
from tests.console.fakes import FailingConnectDriver, FakeDriver, ReachDriver

FAR_SCENE = {
    "format": "dbrp-scene/1",
    "name": "far",
    "table": {"size": [2.0, 2.0], "resolution": 0.01},
    "robot": {"mode": "stationary", "pick_place_cost": 0.2},
    "objects": [
        {"id": "box-1", "class": "box", "start": {"at": [0.5, 0.5]}, "goal": {"at": [1.8, 1.8]}}
    ],
}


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
        assert s.execute_next().status is StepStatus.DONE
    summary = s.finish()
    assert summary.goal_reached is True
    assert summary.actions_done == len(s.segment.steps) == summary.actions_planned
    assert summary.cost_executed == pytest.approx(summary.cost_planned)
    data = json.loads((s.store.root / "session.json").read_text())
    assert [st["status"] for st in data["segments"][0]["steps"]] == ["done"] * len(s.segment.steps)
    for name in (
        "scene.scene.json",
        "draft.json",
        "segment-0.plan.json",
        "plans/strap+ds.1.plan.json",
        "recording.rrd",
    ):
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
    assert s.execute_next().status is StepStatus.DONE
    slow.step_seconds = 5.0
    out = {}
    worker = threading.Thread(target=lambda: out.setdefault("st", s.execute_next()))
    worker.start()
    assert slow.started.wait(5.0)
    s.abort()  # from this (the "UI") thread while execute runs in the worker
    worker.join(5.0)
    assert not worker.is_alive()
    assert out["st"].status is StepStatus.INTERRUPTED and slow.stops == 1
    with pytest.raises(SessionError, match="step 2 interrupted: retry it, skip it or replan"):
        s.execute_next()
    root = s.store.root
    s.close()

    r = Session.resume(root)
    fresh = FakeDriver()
    r.attach_driver(fresh)
    assert [st.status for st in r.segment.steps][:2] == [StepStatus.DONE, StepStatus.INTERRUPTED]
    r.retry()
    while r.current_step() is not None:
        assert r.execute_next().status is StepStatus.DONE
    assert 0 not in fresh.executed  # the step reported done before the abort never ran again
    assert fresh.executed == list(range(1, len(r.segment.steps)))
    assert r.finish().goal_reached is True
    assert len(r.store.recordings()) == 2  # recording.rrd + recording.part2.rrd
    r.close()


def test_crash_while_running_resumes_as_interrupted(make_session):
    s = planned(make_session)
    s.execute_next()
    st = s.current_step()
    st.status = StepStatus.RUNNING  # what the folder holds if the process died mid-step
    s.save()
    root = s.store.root
    s.close()
    r = Session.resume(root)
    assert r.current_step().status is StepStatus.INTERRUPTED
    assert "session ended while this step ran" in r.current_step().message
    r.close()
    # the resume is recorded where it happened on the step timeline (step 2), not as setup
    from dbrp_console.review import read_recording, session_recordings

    events = read_recording(session_recordings(root)).events
    resumed = [e for e in events if e.text.startswith("session resumed")]
    assert [e.step for e in resumed] == [2]


def test_failure_then_skip_and_replan_from_believed_arrangement(make_session):
    drv = FakeDriver(fail_at={1})
    s = planned(make_session, driver=drv)
    assert s.execute_next().status is StepStatus.DONE
    failed = s.execute_next()
    assert failed.status is StepStatus.FAILED and "gripper" in failed.message
    s.skip()
    believed = s.believed_scene()
    first = s.segment.steps[0].action
    assert believed.obj(first.object).start.at == first.to
    result = s.replan("strap+ds", 5.0)
    assert result.plan is not None and len(s.segments) == 2
    while s.current_step() is not None:
        assert s.execute_next().status is StepStatus.DONE
    summary = s.finish()
    assert summary.goal_reached is True and summary.replans == 1 and summary.actions_skipped == 1


def test_confirming_an_invalid_draft_names_the_problem(make_session):
    s = make_session()
    s.load_scene_file(s.config.task)
    s.edit("set_field", "initial", "apple-1", "x", "0.15")
    s.edit("set_field", "initial", "apple-1", "y", "0.15")
    with pytest.raises(
        SessionError, match="'bowl-1' and 'apple-1': overlapping footprints in initial"
    ):
        s.confirm_scene()
    assert json.loads((s.store.root / "corrections.json").read_text())[-1]["problems"] == 1


def test_bad_scene_file_and_bad_folder_give_clear_messages(make_session, tmp_path):
    s = make_session()
    bad = tmp_path / "bad.scene.json"
    bad.write_text(
        '{"format": "dbrp-scene/1", "table": {"size": [1, 1]}, "objects": '
        '[{"id": "x", "class": "teapot", "start": {"at": [0.5, 0.5]}, "goal": {"at": [0.5, 0.5]}}]}'
    )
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
    assert st.status is StepStatus.INTERRUPTED and drv.executed == [] and not drv.started.is_set()
    s.retry()
    assert s.execute_next().status is StepStatus.DONE and drv.executed == [0]


def running_step(s, drv):
    """Start the current step in a worker thread; return the thread once the robot is in it."""
    worker = threading.Thread(target=s.execute_next)
    worker.start()
    assert drv.started.wait(5.0)
    return worker


def test_failed_connect_can_be_retried(tmp_path):
    s = Session.create(tmp_path / "c", ConnectConfig(driver="serial", port="fake", task=str(DEMO)))
    broken = FailingConnectDriver()
    with pytest.raises(SessionError, match="driver fake: cannot open /dev/ttyUSB9: no such device"):
        s.attach_driver(broken)
    assert s.driver is None and broken.closes == 1 and s.stage == "connect"
    s.attach_driver(FakeDriver())
    assert s.robot_state == "homed" and s.stage == "capture"
    s.close()


def test_replan_choose_skip_retry_refused_while_a_step_runs(make_session):
    drv = FakeDriver(step_seconds=5.0)
    s = planned(make_session, driver=drv)
    worker = running_step(s, drv)
    for op in (
        lambda: s.replan("strap+ds", 1.0),
        lambda: s.choose_plan("strap+ds"),
        s.skip,
        s.retry,
        s.release,
    ):
        with pytest.raises(SessionError, match="a step is running"):
            op()
    s.abort()
    worker.join(5.0)
    assert len(s.segments) == 1 and s.segment.steps[0].status is StepStatus.INTERRUPTED


def test_no_step_starts_while_a_replan_runs(make_session, budget_planner):
    gate, inside = threading.Event(), threading.Event()

    def slow_planner(*a, **kw):
        inside.set()
        assert gate.wait(10.0)
        return budget_planner(*a, **kw)

    s = planned(make_session)
    assert s.execute_next().status is StepStatus.DONE
    s.planner.planner_fn = slow_planner
    worker = threading.Thread(target=s.replan, args=("strap+ds", 1.0))
    worker.start()
    assert inside.wait(10.0)
    with pytest.raises(SessionError, match="a replan is running"):
        s.execute_next()
    with pytest.raises(SessionError, match="a replan is running"):
        s.choose_plan("strap+ds")
    gate.set()
    worker.join(10.0)
    assert len(s.segments) == 2 and s.execute_next().status is StepStatus.DONE


def test_non_finite_coordinates_are_refused_with_object_and_field(make_session):
    s = make_session()
    s.load_scene_file(s.config.task)
    before = len(s.corrections)
    with pytest.raises(
        DraftError, match=r"initial object 'box-2': x: must be a finite number, got nan"
    ):
        apply_command(s, "initial", "add box nan 0.1")
    with pytest.raises(
        DraftError, match=r"target object 'apple-2': y: must be a finite number, got inf"
    ):
        apply_command(s, "target", "add apple 0.2 inf")
    assert len(s.corrections) == before and s.problems() == []


def test_bad_viewer_url_is_refused_before_any_folder_is_made(tmp_path):
    for url, why in (
        ("bogus", "the scheme must be one of rerun://"),
        ("rerun+http://127.0.0.1:9876", "the path must be /proxy"),
    ):
        with pytest.raises(SessionError, match=re.escape(f"--connect: '{url}': {why}")):
            Session.create(tmp_path / "v", ConnectConfig(), connect_viewer=url)
    assert not (tmp_path / "v").exists()


def test_the_viewer_path_follows_the_installed_rerun():
    from dbrp_console.viewer import _viewer_paths, check_viewer_url

    assert _viewer_paths("0.41.2") == ("/proxy",)
    assert _viewer_paths("0.47.0") == ("/proxy", "/relay")
    assert _viewer_paths("1.0.0rc1") == ("/proxy", "/relay")
    assert _viewer_paths("dev") == ("/proxy",)
    check_viewer_url("rerun+http://127.0.0.1:9876/proxy")  # every Rerun takes it


def test_abort_while_holding_needs_release_before_retry(make_session):
    drv = FakeDriver(step_seconds=5.0, hold_on_stop=True)
    s = planned(make_session, driver=drv)
    first = s.segment.steps[0].action.object
    worker = running_step(s, drv)
    s.abort()
    worker.join(5.0)
    assert drv.holding == first
    with pytest.raises(SessionError, match=f"step 1: the gripper still holds '{first}': .*press o"):
        s.retry()
    assert s.current_step().status is StepStatus.INTERRUPTED
    assert s.release() == first and drv.releases == 1 and drv.holding is None
    drv.step_seconds = 0.0
    s.retry()
    assert s.execute_next().status is StepStatus.DONE and drv.executed == [0]


def test_held_object_follows_the_drivers_gripper_state(make_session):
    from drivers.base import Gripper, GripperState

    class Reported(FakeDriver):
        grip = Gripper(GripperState.UNTRACKED)

        def gripper(self) -> Gripper:
            return self.grip

    drv = Reported()
    s = make_session(driver=drv)
    assert s.held_object() is None  # a driver that cannot say blocks nothing
    drv.grip = Gripper(GripperState.CLOSED, "mug-1")
    assert s.held_object() == "mug-1"
    drv.grip = Gripper(GripperState.UNKNOWN)
    assert s.held_object() == "?"
    drv.grip = Gripper(GripperState.OPEN)
    assert s.held_object() is None


def test_unreachable_plan_is_refused_before_anything_is_sent(make_session, tmp_path):
    far = tmp_path / "far.scene.json"
    far.write_text(json.dumps(FAR_SCENE))
    drv = ReachDriver()
    s = make_session(driver=drv)
    s.load_scene_file(far)
    s.confirm_scene()
    assert s.plan("strap+ds", 2.0).plan is not None
    with pytest.raises(
        SessionError,
        match=r"the strap\+ds plan leaves the robot's reach, nothing was sent: "
        r"step 1: point 'over place' at table \(1.800, 1.800, 0.150\) m",
    ):
        s.choose_plan("strap+ds")
    assert (
        drv.checked == [1] and s.segments == [] and drv.executed == [] and not drv.started.is_set()
    )


def test_the_demo_plan_passes_the_workspace_check(make_session):
    drv = ReachDriver()
    s = planned(make_session, driver=drv)
    assert drv.checked == [len(s.segment.steps)]


def test_step_reports_update_the_cached_position(make_session):
    drv = FakeDriver()
    s = planned(make_session, driver=drv)
    asked = len(drv.position_threads)
    s.execute_next()
    assert s.robot_position == drv._pos != (0.5, 0.5, 0.2)  # where the report says the arm ended
    assert len(drv.position_threads) == asked  # taken from the report, not queried


def test_every_plan_file_is_kept_and_resume_loads_the_latest(make_session):
    s = make_session()
    s.load_scene_file(s.config.task)
    s.confirm_scene()
    first = s.plan("strap+ds", 1.0, seed=0).plan
    second = s.plan("strap+ds", 1.0, seed=1).plan
    root = s.store.root
    assert (root / "plans/strap+ds.1.plan.json").is_file() and (
        root / "plans/strap+ds.2.plan.json"
    ).is_file()
    assert first is not None and second is not None
    s.close()
    r = Session.resume(root)
    assert r.plan_files == {"strap+ds": "plans/strap+ds.2.plan.json"}
    assert r.plans["strap+ds"].actions == second.actions
    r.close()


def broken_copy(make_session, edit):
    """A finished-planning session folder, then ``edit(root, data)`` breaks it."""
    s = planned(make_session)
    root = s.store.root
    s.close()
    data = json.loads((root / "session.json").read_text())
    edit(root, data)
    (root / "session.json").write_text(json.dumps(data))
    return root


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda root, d: d.update(stage="bogus"),
            r"session.json: stage: 'bogus' is not one of connect, capture",
        ),
        (lambda root, d: d.update(config=None), r"session.json: config: bad or missing"),
        (
            lambda root, d: d.update(started="soon"),
            r"session.json: started: bad or missing \(ValueError",
        ),
        (
            lambda root, d: d["segments"][0].update(steps=[]),
            r"segments\[0\] has 0 step states for 5 actions",
        ),
        (
            lambda root, d: d["segments"][0].update(steps=[{"status": "done"}] * 5),
            r"session.json: segments\[0\]: bad or missing \(KeyError: 'index'\)",
        ),
        (
            lambda root, d: d["segments"].append("junk"),
            r"session.json: segments\[1\]: bad or missing",
        ),
        (
            lambda root, d: (root / "segment-0.plan.json").write_text('{"format": "nope"}'),
            r"segment-0.plan.json: not a dbrp-plan/1 file",
        ),
        (
            lambda root, d: (root / "draft.json").write_text('{"name": 3}'),
            r"draft.json: not a valid draft",
        ),
    ],
)
def test_malformed_session_folder_names_the_file_and_field(make_session, edit, message):
    root = broken_copy(make_session, edit)
    with pytest.raises(SessionFileError, match=message):
        Session.resume(root)


def test_image_that_cannot_be_written_names_the_file(make_session):
    s = make_session()
    with pytest.raises(SessionError, match=r"images/initial.png: cannot write the initial image"):
        s.capture_image("initial", np.zeros((0, 0, 3), dtype=np.uint8))
    assert "initial" not in s.images and not (s.store.root / "images" / "initial.png").exists()


def test_a_command_typed_after_its_colon_is_read(make_session):
    s = make_session()
    s.load_scene_file(s.config.task)
    apply_command(s, "initial", ":class mug-1 bowl")  # ":" focuses the line; typed again
    assert {o.id: o.cls for o in s.draft.initial}["mug-1"] == "bowl"


def test_off_says_where_the_object_is_left_and_how_to_move_it(make_session):
    s = make_session()
    s.load_scene_file(s.config.task)
    apply_command(s, "initial", "on apple-1 box-1")
    said, _ = apply_command(s, "initial", "off apple-1")
    assert said.startswith("initial: apple-1 no longer on box-1; it is still drawn where box-1")
    assert "move apple-1 X Y" in said


def test_after_a_replan_a_step_is_named_by_its_number_in_the_session(make_session):
    """The table, the review's timeline and the messages count steps across segments:
    the first step of a replan made after two of five is step 6 (the first plan's five
    rows stay in the record), not step 1."""
    robot = FakeDriver()
    s = make_session(driver=robot)
    s.load_scene_file(s.config.task)
    s.confirm_scene()
    s.plan("strap+ds")
    s.choose_plan("strap+ds")
    for _ in range(2):
        assert s.execute_next().status is StepStatus.DONE
    s.replan("strap+ds")
    robot.fail_at = {0}  # the replan's first step (its own index 0)
    st = s.execute_next()
    assert s.step_number(st) == 6 and st.status is StepStatus.FAILED
    with pytest.raises(SessionError, match="step 6 failed: retry it, skip it or replan"):
        s.execute_next()
