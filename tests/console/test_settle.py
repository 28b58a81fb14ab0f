"""The settle pass in the console (``Session.settle``, ``dbrp run --settle``, ``e`` on
Execute): on the stand-in with vision perception, an object moved by hand about 1 cm after
the plan is set back where the target image shows it, by moves recorded as ``settle``
events and costed apart from the plan; an object the operator corrected is left alone;
the oracle, image files and a scene file are refused with their reasons (by ``dbrp run``
before anything moves); a resumed session that cannot read its pair reading back says
so; the key shows only when it applies. Plans under an expansion budget, never the
clock."""

from __future__ import annotations

import asyncio
import io
import json
import math
from dataclasses import dataclass

import cv2
import pybullet as p
import pytest
from textual.widgets._footer import FooterKey

from dbrp_console import headless
from dbrp_console.app import ConsoleApp
from dbrp_console.capture import CaptureFlow
from dbrp_console.cli import main as dbrp
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.perception import perceived_record
from dbrp_console.review import format_review, read_recording, session_recordings
from dbrp_console.session import ConnectConfig, Session, SessionError
from dbrp_console.settle import (
    FILES_REFUSAL,
    ORACLE_REFUSAL,
    SCENE_FILE_REFUSAL,
    Settler,
    SettleResult,
    corrected_objects,
    last_summary,
    settle_rows,
    static_bases,
)
from drivers.base import DriverError, Step, StepStatus
from drivers.sim import SimDriver
from planning.camera import save_camera
from planning.catalogue import default_catalogue
from planning.scene_io import load_scene
from planning.validate import PlanError
from tests.console.conftest import BUDGET, DEMO, SETTINGS
from tests.console.fakes import FakeDriver, NudgedStandIn, nudge
from tests.console.imaging import camera, capture_painted
from tests.console.pilot import until
from tests.console.test_perception_draft import demo_perceived
from tests.console.test_plan_gap import APPLES
from vision.align import Alignment, Footprint

NUDGED = "mug-1"  # moved by hand after the plan, about 1 cm
CORRECTED = "apple-1"  # its goal moved 1 cm by the operator on Correct


def xy(robot: SimDriver, oid: str) -> tuple[float, float]:
    pos, _ = p.getBasePositionAndOrientation(robot.bodies[oid], physicsClientId=robot.client)
    return (pos[0], pos[1])


@dataclass
class Settled:
    session: Session
    robot: SimDriver
    result: SettleResult
    before: dict[str, tuple[float, float]]  # after the plan, before the hand
    after: dict[str, tuple[float, float]]  # after the settle pass


@pytest.fixture(scope="module")
def settled(tmp_path_factory, budget_planner):
    """One session on the stand-in, by vision: the operator moves apple-1's goal 1 cm,
    the plan runs to its end, a hand moves the mug (7, 7) mm, then the settle pass."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(SimDriver, "default_time_step", 1.0 / 120.0)  # as the console tests run
        scene = load_scene(DEMO)
        robot = SimDriver(scene)
        root = tmp_path_factory.mktemp("settle") / "s"
        s = Session.create(
            root,
            ConnectConfig(driver="sim", task=str(DEMO)),
            planner_fn=budget_planner,
            planning=SETTINGS,
        )
        s.attach_driver(robot)
        s.capture_standin(scene)
        goal = s.draft.find("target", CORRECTED)
        s.edit("set_field", "target", CORRECTED, "x", str(round(goal.x + 0.01, 4)))
        s.confirm_scene()
        s.plan("strap+ds")
        s.choose_plan("strap+ds")
        s.run_all()
        assert all(st.status is StepStatus.DONE for st in s.segment.steps)
        assert s.settle_refusal() is None
        before = {oid: xy(robot, oid) for oid in (NUDGED, CORRECTED)}
        nudge(robot, NUDGED, 0.007, 0.007)
        result = s.settle()
        after = {oid: xy(robot, oid) for oid in (NUDGED, CORRECTED)}
        yield Settled(s, robot, result, before, after)
        s.close()
        robot.close()


@pytest.mark.xdist_group("settle-session")  # one worker sets the session up
def test_an_object_moved_by_hand_is_set_back_where_the_target_image_shows_it(settled):
    s, result = settled.session, settled.result
    moved = [r for r in result.moves if r.object == NUDGED]
    assert moved and all(r.status == "done" for r in moved), result.lines()
    assert result.stopped is None
    assert math.dist(settled.after[NUDGED], settled.before[NUDGED]) < 0.005
    assert math.dist(settled.after[NUDGED], (0.20, 0.80)) < 0.005  # the true goal
    assert {r.object for r in result.moves} == {NUDGED}  # nothing else was moved
    lines = result.lines()
    assert lines[0].startswith(f"settle: {NUDGED} moved by (-0.7, -0.7) cm (score ")
    assert "5 objects within 5 mm of the target image" in lines[-1]
    # kept in the session folder, costed apart from the plan's steps
    record = json.loads((s.store.root / "session.json").read_text())["settled"]
    assert [r["object"] for r in record if r["acted"]] == [r.object for r in moved]
    summary = s.summary()
    assert summary.settle_moves == len(moved) and summary.settle_cost > 0.2 * len(moved)
    assert summary.cost_executed == pytest.approx(summary.cost_planned)
    assert any(line.startswith("settle: ") and "extra" in line for line in summary.lines())
    assert (s.store.root / "images" / "settle-1.png").is_file()
    assert (s.store.root / "images" / "settle-1.camera.json").is_file()
    # recorded, and told by dbrp review
    review = read_recording(session_recordings(s.store.root))
    texts = [e.text for e in review.events if e.kind == "settle"]
    assert any(t.startswith(f"{NUDGED} moved by") and '"status": "done"' in t for t in texts)
    assert any(t.startswith("look 1 against the target image") for t in texts)
    assert any(e.kind == "sent" and e.text.startswith(f"settle {NUDGED} by") for e in review.events)
    text = format_review(review)
    assert "\n  settle  " in text and "== settle (after the plan's steps)" in text


@pytest.mark.xdist_group("settle-session")
def test_an_object_the_operator_corrected_is_not_settled(settled):
    s, result = settled.session, settled.result
    assert CORRECTED in result.corrected and result.corrected[CORRECTED] == "its goal position"
    assert all(r.object != CORRECTED for r in result.records)
    # it stays where the operator's goal put it, 1 cm from where the target image shows it
    assert math.dist(settled.after[CORRECTED], settled.before[CORRECTED]) < 0.001
    assert f"not settled (corrected by the operator): {CORRECTED}" in result.summary()
    review = read_recording(session_recordings(s.store.root))
    assert any(
        e.kind == "settle"
        and e.text.startswith(f"not settling {CORRECTED}: the operator corrected")
        for e in review.events
    )


def test_a_resumed_session_that_cannot_read_its_pair_reading_back_says_so(make_session):
    record = json.loads(json.dumps(perceived_record(demo_perceived(), "test weights")))
    del record["objects"][2]["target"]["top_z"]  # an older or damaged file
    s = make_session()
    s.store.write("perception.json", record)
    s.state.perception = {"mode": "vision", "file": "perception.json"}
    with pytest.raises(SessionError, match="a resumed session must capture again to settle"):
        s.capture.pair_reading()


def test_a_failed_settle_move_stops_the_pass_with_its_reason(make_session, monkeypatch):
    """On the test double (no camera, no physics): the look is the target image again and
    the alignment says the mug and the box lie 1 cm off; the mug's move fails."""
    robot = LookingFake()
    s = make_session(driver=robot)
    s.load_scene_file(DEMO)
    capture_painted(s, perceived=True)  # its reading is read back from perception.json
    _done_on_fake(s)
    target = cv2.imread(str(s.store.path("images/target.png")))
    looks: list[str] = []

    def snapshot(self, name: str, why: str):
        looks.append(name)
        return target, camera(s.draft.table)

    monkeypatch.setattr(CaptureFlow, "snapshot", snapshot)
    off = {oid: Alignment((0.01, 0.0), 0.0, 0.95, 400) for oid in ("mug-1", "box-1")}
    monkeypatch.setattr(Settler, "_align", lambda self, *args: off)
    robot.fail_at = {len(s.segment.steps)}  # the first move after the plan's steps
    result = s.settle()
    assert [(r.object, r.status) for r in result.moves] == [("mug-1", "failed")]
    assert result.stopped == "mug-1: failed: gripper lost the object"
    assert result.summary().startswith("settle STOPPED: 0 moves done")
    assert looks == ["settle-1"]  # no look after it
    assert s.summary().settle_moves == 0 and s.summary().settle_cost == 0.0
    review = read_recording(session_recordings(s.store.root))
    assert any(
        e.kind == "settle" and e.level == "WARN" and e.text.startswith("mug-1 NOT moved by")
        for e in review.events
    )
    asyncio.run(_settle_rows(s, robot))


async def _settle_rows(s: Session, robot: FakeDriver) -> None:
    """Execute shows the move as a row after the plan's steps, and the pass's summary."""
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: robot, start="execute")
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        table = app.screen.query_one("#steps")
        row = [str(c) for c in table.get_row_at(table.row_count - 1)]
        assert table.row_count == len(s.segment.steps) + 1
        assert row[:2] == ["S1", "settle mug-1 by (-1.0, +0.0) cm"] and row[3] == "failed"
        look = str(app.screen.query_one("#look-line").render())
        assert "settle STOPPED: 0 moves done" in look


class LookingFake(FakeDriver):
    """The test double with a camera of its own, as the stand-in has (a test patches the
    look in); ``has_camera`` False takes it away."""

    has_camera = True

    @property
    def camera(self):
        return object() if self.has_camera else None


class RefusingFake(LookingFake):
    """The test double whose workspace check refuses every settle move."""

    def check_steps(self, steps: list[Step]) -> None:
        if any(st.description.startswith("settle ") for st in steps):
            raise DriverError("(0.19, 0.80) is outside the workspace")


def test_a_refused_settle_move_is_not_sent_and_reads_back_as_it_was_told(make_session, monkeypatch):
    """The workspace check refuses the mug's move: nothing is sent, the pass is not
    stopped, and the summary read back from the session record is the live one."""
    robot = RefusingFake()
    s = make_session(driver=robot)
    s.load_scene_file(DEMO)
    capture_painted(s, perceived=True)
    _done_on_fake(s)
    _look_at_target(s, monkeypatch)
    off = {"mug-1": Alignment((0.01, 0.0), 0.0, 0.95, 400)}
    monkeypatch.setattr(Settler, "_align", lambda self, *args: off)
    sent = len(robot.executed)
    result = s.settle()
    assert len(robot.executed) == sent  # nothing was sent
    assert result.moves == [] and result.stopped is None
    assert [(r.object, r.status, r.acted) for r in result.refused] == [("mug-1", "refused", False)]
    live = result.summary()
    assert live.startswith("settle: 0 moves done") and "STOPPED" not in live
    assert "refused by the workspace check: mug-1" in live
    assert result.lines()[0].startswith("settle: mug-1 NOT moved by (-1.0, +0.0) cm: refused: ")
    record = json.loads((s.store.root / "session.json").read_text())["settled"]
    assert [(r["object"], r["acted"], r["status"]) for r in record] == [("mug-1", False, "refused")]
    corrected = corrected_objects(s.corrections, s.draft)
    assert last_summary(record, corrected) == live
    assert settle_rows(record) == []  # not a move: no S row on Execute
    old = [{**r, "acted": True} for r in record]  # as records of a refusal were written before
    assert last_summary(old, corrected) == live and settle_rows(old) == []
    assert s.summary().settle_moves == 0


def _look_at_target(s: Session, monkeypatch) -> None:
    """The pass's looks are the target image again (the test double has no camera)."""
    target = cv2.imread(str(s.store.path("images/target.png")))
    monkeypatch.setattr(CaptureFlow, "snapshot", lambda self, n, w: (target, camera(s.draft.table)))


OPENCV_FAULT = (
    "OpenCV(4.9.0) templmatch.cpp:1164: error: (-215:Assertion failed) _img.size().height "
    "<= _templ.size().height in function 'matchTemplate'\n"
)


def test_dbrp_run_settles_a_finished_plan_only_and_says_why_not_in_one_line(
    make_session, monkeypatch, capsys
):
    """``--settle`` after a failed step is not run at all; a fault of the pass (OpenCV
    failing on an image, the plan's steps that do not replay) is one line, not a
    traceback, and what the pass did before it is kept."""
    failed = make_session("failed", driver=LookingFake(fail_at={1}))
    failed.load_scene_file(DEMO)
    capture_painted(failed, perceived=True)
    failed.confirm_scene()
    failed.plan("strap+ds")
    failed.choose_plan("strap+ds")
    failed.run_all()
    assert failed.segment.steps[1].status is StepStatus.FAILED
    out = io.StringIO()
    assert headless._settle(failed, out) is False and out.getvalue() == ""
    assert capsys.readouterr().err.splitlines() == [
        "dbrp run: settle: not run: the plan did not finish (step 2 failed)"
    ]
    assert failed.state.settled == []

    s = make_session("fault", driver=LookingFake())
    s.load_scene_file(DEMO)
    capture_painted(s, perceived=True)
    _done_on_fake(s)
    _look_at_target(s, monkeypatch)
    off = {"mug-1": Alignment((0.01, 0.0), 0.0, 0.95, 400)}
    looks = iter([off, cv2.error(OPENCV_FAULT)])

    def align(self, *args):
        got = next(looks)
        if isinstance(got, Exception):
            raise got
        return got

    monkeypatch.setattr(Settler, "_align", align)
    out = io.StringIO()
    assert headless._settle(s, out) is False
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("settle: mug-1 moved by (-1.0, +0.0) cm")
    why = f"aligning with the target image failed: {OPENCV_FAULT.strip()}"
    assert lines[1].startswith("settle STOPPED: 1 move done") and lines[1].endswith(f"({why})")
    assert capsys.readouterr().err.splitlines() == [f"dbrp run: settle stopped: {why}"]
    assert [r["object"] for r in s.state.settled if r["acted"]] == ["mug-1"]  # kept
    assert s.settler.last_summary() == lines[1]  # read back, it says the same

    # a fault before anything moved: not run, one line
    monkeypatch.setattr(Settler, "_align", lambda self, *args: off)

    def broken(self, *args):
        raise PlanError(2, "move of 'mug-1' has no target cell")

    monkeypatch.setattr(Settler, "_pick", broken)
    assert headless._settle(s, io.StringIO()) is False
    assert capsys.readouterr().err.splitlines() == [
        "dbrp run: settle: not run: the plan's done steps do not replay for a settle move: "
        "action 3: move of 'mug-1' has no target cell"
    ]
    asyncio.run(_finish_says_the_pass_ran(s))


async def _finish_says_the_pass_ran(s: Session) -> None:
    """Finish shows how the pass left the table, not the offer to settle."""
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: LookingFake(), start="finish")
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        text = str(app.screen.query_one("#summary").render())
        assert "settle STOPPED: 1 move done" in text
        assert "e aligns the table" not in text


def _done_on_fake(s: Session) -> None:
    s.confirm_scene()
    s.plan("strap+ds")
    s.choose_plan("strap+ds")
    s.run_all()
    assert s.current_step() is None


def _swapped_apples(make_session, tmp_path, name: str, skip: str | None = None) -> Session:
    """Two look-alike apples made interchangeable, a plan that fills each one's goal with
    the other, run to its end on the test double (``skip``: that object's move skipped)."""
    path = tmp_path / "apples.scene.json"
    path.write_text(json.dumps(APPLES))
    s = make_session(name, driver=LookingFake())
    s.load_scene_file(path)
    capture_painted(s, perceived=True)
    s.confirm_scene()
    assert s.set_interchangeable(True) == (("apple-1", "apple-2"),)
    plan = s.plan("strap+ds").plan
    assert plan.stats["assignment"] == {"apple-1": "apple-2", "apple-2": "apple-1"}
    s.choose_plan("strap+ds")
    while (st := s.current_step()) is not None:
        if st.action.object == skip:
            s.skip()
        else:
            s.execute_next()
    return s


def test_interchangeable_duplicates_move_the_object_that_fills_the_goal(
    make_session, tmp_path, monkeypatch
):
    """The plan put apple-2 in apple-1's goal: apple-1's goal, aligned where the target
    image shows it, is set right by moving apple-2, picked where the robot let it go."""
    s = _swapped_apples(make_session, tmp_path, "swapped")
    _look_at_target(s, monkeypatch)
    near = Alignment((0.001, 0.0), 0.0, 0.95, 400)
    first = {"apple-1": Alignment((0.01, 0.0), 0.0, 0.95, 400), "apple-2": near, "mug-1": near}
    calls: list[set[str]] = []

    def align(self, pair, target, target_cam, look, cam, slots):
        calls.append(set(slots))
        return {k: (first[k] if len(calls) == 1 else near) for k in ("apple-1", "apple-2", "mug-1")}

    monkeypatch.setattr(Settler, "_align", align)
    result = s.settle()
    assert calls[0] == {"apple-1", "apple-2", "mug-1"}
    [move] = result.moves
    assert (move.object, move.slot, move.status) == ("apple-2", "apple-1", "done")
    # picked where the plan set apple-2 down (apple-1's goal), not apple-1 in apple-2's
    assert math.dist(move.pick, (0.5, 0.45)) < 0.011, move.pick
    assert move.place == pytest.approx((move.pick[0] - 0.01, move.pick[1]))
    assert result.lines()[0].startswith("settle: apple-2 (in apple-1's place) moved by (-1.0, ")
    record = json.loads((s.store.root / "session.json").read_text())["settled"]
    moved = [r for r in record if r["acted"]]
    assert [(r["object"], r["slot"]) for r in moved] == [("apple-2", "apple-1")]
    assert settle_rows(record)[0].label.startswith("settle apple-2 by (-1.0, ")
    assert s.settler.last_summary() == result.summary()
    review = read_recording(session_recordings(s.store.root))
    look = (
        "look 1 against the target image: apple-2 (in apple-1's place) (+1.0, +0.0) cm "
        "(score 0.95); apple-1 (in apple-2's place) (+0.1, +0.0) cm (score 0.95); mug-1 "
    )
    assert any(e.kind == "settle" and e.text.startswith(look) for e in review.events)


def test_interchangeable_duplicates_whose_goals_are_not_known_filled_are_left_out(
    make_session, tmp_path, monkeypatch
):
    """apple-1's move was skipped: apple-2's goal has no apple, so which apple fills which
    goal is not known, and neither is moved; the summary and a settle event say so."""
    s = _swapped_apples(make_session, tmp_path, "skipped", skip="apple-1")
    _look_at_target(s, monkeypatch)
    near = Alignment((0.001, 0.0), 0.0, 0.95, 400)
    calls: list[set[str]] = []

    def align(self, pair, target, target_cam, look, cam, slots):
        calls.append(set(slots))
        return {k: near for k in slots}

    monkeypatch.setattr(Settler, "_align", align)
    result = s.settle()
    assert calls == [{"mug-1"}] and result.moves == []
    why = "interchangeable with {}: which fills which goal is not known"
    assert result.left_out == {"apple-1": why.format("apple-2"), "apple-2": why.format("apple-1")}
    assert (
        f"not settled: apple-1 ({why.format('apple-2')}), apple-2 ({why.format('apple-1')})"
        in result.summary()
    )
    assert s.settler.last_summary() == result.summary()
    review = read_recording(session_recordings(s.store.root))
    texts = [e.text for e in review.events if e.kind == "settle"]
    assert any(t.startswith(f"not settling apple-1: {why.format('apple-2')}") for t in texts)


def test_a_base_that_carries_something_is_left_out_without_dynamic_stacking(
    make_session, tmp_path, monkeypatch
):
    """The spoon's goal is in the bowl; under strap+ss (static stacking) an object that
    carries another may not move, so the bowl, 1 cm off, is left out and named; under
    strap+ds its stack would ride along, and it is not."""
    data = json.loads(DEMO.read_text())
    spoon = next(o for o in data["objects"] if o["id"] == "spoon-1")
    spoon["goal"] = {"on": "bowl-1"}
    path = tmp_path / "stack.scene.json"
    path.write_text(json.dumps(data))
    s = make_session(driver=LookingFake())
    s.load_scene_file(path)
    capture_painted(s, perceived=True)
    s.confirm_scene()
    s.plan("strap+ss")
    s.choose_plan("strap+ss")
    s.run_all()
    assert s.current_step() is None
    assert s.state.believed_scene().obj("spoon-1").start.on == "bowl-1"
    _look_at_target(s, monkeypatch)
    off = Alignment((0.01, 0.0), 0.0, 0.95, 400)
    calls: list[set[str]] = []

    def align(self, pair, target, target_cam, look, cam, slots):
        calls.append(set(slots))
        return {k: off if k == "bowl-1" else None for k in slots}

    monkeypatch.setattr(Settler, "_align", align)
    result = s.settle()
    assert "bowl-1" not in calls[0] and "mug-1" in calls[0]
    assert result.moves == []
    why = "it carries spoon-1, and under strap+ss (static stacking) a stack does not move"
    assert result.left_out == {"bowl-1": why}
    assert f"not settled: bowl-1 ({why})" in result.summary()
    assert s.settler.last_summary() == result.summary()
    review = read_recording(session_recordings(s.store.root))
    assert any(
        e.kind == "settle" and e.text.startswith(f"not settling bowl-1: {why}")
        for e in review.events
    )
    believed = s.state.believed_scene()
    assert static_bases("strap+ds", believed) == {}
    assert static_bases("strap", believed) == {
        "bowl-1": why.replace("strap+ss (static", "strap (no")
    }


def test_an_object_the_operator_added_hides_what_it_hides_from_its_neighbours(
    make_session, monkeypatch
):
    """The pair reading lacks an object the operator added to the target on Correct, but
    the target image shows it: it is masked, where the operator put it, for every object
    aligned (and is not aligned itself: it is the operator's)."""
    s = make_session()
    s.load_scene_file(DEMO)
    capture_painted(s, perceived=True)
    s.add_object("target", "apple", 0.45, 0.3)
    added = s.draft.target[-1]
    pair = s.capture.pair_reading()
    assert added.id not in {o.id for o in pair.objects}
    masked: dict[str, list[Footprint]] = {}

    def align(target, target_camera, look, look_camera, obj, others=()):
        oid = next(o.id for o in pair.objects if tuple(o.target.xy) == obj.xy)
        masked[oid] = list(others)
        return None

    monkeypatch.setattr("vision.align.align", align)
    image = cv2.imread(str(s.store.path("images/target.png")))
    cam = camera(s.draft.table)
    ids = {o.id for o in pair.objects} | {added.id}
    found = s.settler._align(pair, image, cam, image, cam, ids)
    on_table = {o.id for o in pair.objects if o.target.on is None}
    assert set(found) == set(masked) == on_table
    apple = default_catalogue().get("apple")
    footprint = Footprint((0.45, 0.3), apple.footprint, 0.0, apple.height)
    assert all(footprint in others for others in masked.values()), masked
    assert all(len(others) == len(pair.objects) for others in masked.values())


def test_the_oracle_image_files_and_a_scene_file_are_refused_with_their_reasons(make_session):
    oracle = make_session("oracle", perception="oracle")
    oracle.load_scene_file(DEMO)
    _done_on_fake(oracle)
    with pytest.raises(SessionError) as err:
        oracle.settle()
    assert str(err.value) == ORACLE_REFUSAL
    assert "the oracle gives the stand-in's ground truth" in ORACLE_REFUSAL
    assert "nothing to align the table to" in ORACLE_REFUSAL
    files = make_session("files", camera="files")
    files.load_scene_file(DEMO)
    capture_painted(files, perceived=True)
    _done_on_fake(files)
    assert files.settle_refusal() == FILES_REFUSAL and "image files" in FILES_REFUSAL
    scene_file = make_session("scene-file")
    scene_file.load_scene_file(DEMO)
    _done_on_fake(scene_file)
    assert scene_file.settle_refusal() == SCENE_FILE_REFUSAL
    assert "came from a scene file" in SCENE_FILE_REFUSAL
    pending = make_session("pending")
    pending.load_scene_file(DEMO)
    capture_painted(pending, perceived=True)
    pending.confirm_scene()
    pending.plan("strap+ds")
    pending.choose_plan("strap+ds")
    assert pending.settle_refusal() == (
        "step 1 is pending: settle once every step of the plan is done (or skipped)"
    )


def test_dbrp_run_refuses_settle_before_anything_moves(tmp_path, capsys):
    base = ["run", "--yes", "--settle", "--budget", str(BUDGET)]
    root = tmp_path / "oracle"
    code = dbrp(
        base + ["--driver", "sim", "--perception", "oracle", "--scene", str(DEMO)]
        + ["--session-dir", str(root)]
    )  # fmt: skip
    assert code == 2
    assert f"dbrp run: --settle: {ORACLE_REFUSAL}" in capsys.readouterr().err
    assert not root.exists()
    cam = tmp_path / "camera.json"
    save_camera(camera(), cam)
    root = tmp_path / "files"
    code = dbrp(
        base + ["--driver", "sim", "--scene", str(DEMO), "--images", "a.png", "b.png"]
        + ["--camera-file", str(cam), "--session-dir", str(root)]
    )  # fmt: skip
    assert code == 2
    assert f"dbrp run: --settle: {FILES_REFUSAL}" in capsys.readouterr().err
    assert not root.exists()


def test_dbrp_run_settle_prints_each_move_and_a_summary(tmp_path):
    """The hand moves the mug 8 mm just after the plan's last step set it down."""
    scene = load_scene(DEMO)
    robot = NudgedStandIn(scene, after=4, oid=NUDGED, dx=0.008)
    out, root = io.StringIO(), tmp_path / "run"
    opts = RunOptions(
        driver="sim", scene=str(DEMO), session_dir=str(root), budget=BUDGET, settle=True
    )
    code = run_headless(opts, out, driver=robot)
    text = out.getvalue()
    assert robot.nudged and code == 0, text
    lines = text.splitlines()
    first = lines.index(next(x for x in lines if x.startswith("settle: ")))
    assert lines[first].startswith(f"settle: {NUDGED} moved by (-0.8, ")
    summary = next(x for x in lines[first:] if "within 5 mm" in x)
    assert summary.startswith("settle: ") and "6 objects within 5 mm of the target image" in summary
    assert lines.index(summary) < lines.index(next(x for x in lines if x.startswith("goal: ")))
    assert "goal: reached" in text
    assert math.dist(robot.closed_at, robot.before) < 0.005  # closed by the run's end


def test_the_settle_key_shows_only_when_it_applies(make_session):
    s = make_session(driver=LookingFake())
    s.load_scene_file(DEMO)
    capture_painted(s, perceived=True)  # a draft and images as vision perception gives
    s.confirm_scene()
    s.plan("strap+ds")
    s.choose_plan("strap+ds")
    asyncio.run(_settle_key(s))


async def _settle_key(s: Session) -> None:
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="execute")

    def keys() -> list[str]:
        return [k.description for k in app.screen.query(FooterKey)]

    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert "settle" not in keys() and "step" in keys()  # steps still to run
        await pilot.press("r")
        await until(pilot, lambda: s.current_step() is None, "the run")
        await app.workers.wait_for_complete()
        await pilot.press("f6")  # the run ends on Finish
        await until(pilot, lambda: "settle" in keys(), "the settle key")
        assert "step" not in keys() and "help" in keys()  # all fit at 80 columns
        s.config.perception = "oracle"
        app.screen.refresh_bindings()
        await until(pilot, lambda: "settle" not in keys(), "the key hidden for the oracle")
        s.config.perception = "vision"
        app.screen.refresh_bindings()
        await until(pilot, lambda: "settle" in keys(), "the key back")
        # a robot without a camera of its own, the stand-in's camera chosen: refused up
        # front, before the pass records anything
        s.driver.has_camera = False
        app.screen.refresh_bindings()
        await until(pilot, lambda: "settle" not in keys(), "the key hidden without a camera")
        await pilot.press("e")
        await pilot.pause()
        assert not app.robot_busy
        assert s.settle_refusal() == (
            "settling looks with the stand-in's camera, but the connected robot (fake) has "
            "none: connect the stand-in, or use an OpenCV camera with its camera file"
        )
        with pytest.raises(SessionError, match="the connected robot \\(fake\\) has none"):
            s.settle()
        review = read_recording(session_recordings(s.store.root))
        assert not [e for e in review.events if e.kind == "settle" or e.text.startswith("settle")]
