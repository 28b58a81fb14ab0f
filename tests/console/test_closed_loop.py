"""The closed loop on the stand-in (``dbrp run --verify-steps``) with the explicitly named
oracle: a table disturbed between two steps (a test double of the stand-in moves the box
after step 1) stops the run with the difference shown; with ``--auto-replan 1`` the
session replans from the seen table and reaches the true goal. Also: the ORACLE label
in the session record, the recording and the draft."""

from __future__ import annotations

import asyncio
import io
import json

from dbrp_console.app import ConsoleApp
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.lookcheck import TableObject, compare
from dbrp_console.model import StepState
from dbrp_console.review import read_recording, session_recordings
from drivers.base import StepStatus
from planning.plan import Action
from planning.scene_io import load_scene
from tests.console.conftest import BUDGET, DEMO
from tests.console.fakes import FakeDriver, NudgedStandIn


def _run(tmp_path, name: str, auto_replan: int, dx: float):
    out, root = io.StringIO(), tmp_path / name
    opts = RunOptions(
        driver="sim",
        scene=str(DEMO),
        session_dir=str(root),
        budget=BUDGET,
        perception="oracle",
        verify_steps=True,
        auto_replan=auto_replan,
    )
    robot = NudgedStandIn(load_scene(DEMO), dx=dx)
    code = run_headless(opts, out, driver=robot)
    return code, out.getvalue(), root, robot


def test_a_disturbed_table_stops_the_run_with_the_difference(tmp_path, capsys):
    code, out, root, robot = _run(tmp_path, "stop", auto_replan=0, dx=-0.04)
    assert robot.nudged
    assert code == 1, out
    assert "look: box-1: seen at (0.710, 0.250), 4.0 cm from (0.750, 0.250)" in out, out
    assert "stopped: the camera sees the table differ" in capsys.readouterr().err
    assert "step 2/5" not in out  # nothing ran after the look
    session = json.loads((root / "session.json").read_text())
    assert session["mismatch"][0]["kind"] == "moved"
    # the oracle is named as such in the session record, its files and the recording
    assert session["config"]["perception"] == "oracle"
    assert json.loads((root / "perception.json").read_text())["mode"] == "oracle"
    draft = json.loads((root / "draft.json").read_text())
    assert {o["source"] for o in draft["initial"]} == {"ORACLE: stand-in ground truth"}
    review = read_recording(session_recordings(root))
    assert any(e.kind == "perception" and e.text.startswith("ORACLE") for e in review.events)
    assert any(e.kind == "verify" and "moved" in e.text for e in review.events)
    labels = " ".join(e.text for e in review.events if e.kind == "capture")
    assert "ORACLE" in labels
    # the look after step 1 is stored with its camera
    assert (root / "images" / "after-step-1.png").is_file()
    assert (root / "images" / "after-step-1.camera.json").is_file()


def test_auto_replan_from_the_seen_table_reaches_the_true_goal(tmp_path):
    # 12 cm: too far to be the same box by position (missing here, unexpected there), but
    # the same objects, so the replan knows which is which
    code, out, root, robot = _run(tmp_path, "replan", auto_replan=1, dx=-0.12)
    assert robot.nudged
    assert code == 0, out
    assert "look: box-1: not seen near (0.750, 0.250)" in out
    assert "replan 1: from the seen table" in out
    assert "goal: reached" in out and "checked against the true task" in out
    seg1 = load_scene(root / "segment-1.scene.json")
    assert seg1.cell_to_m(seg1.obj("box-1").start.at) == (0.63, 0.25)


def test_compare_names_each_kind_of_difference():
    believed = [
        TableObject("bowl-1", "bowl", (0.2, 0.2)),
        TableObject("spoon-1", "spoon", (0.2, 0.2), on="bowl-1"),
        TableObject("mug-1", "mug", (0.6, 0.6)),
        TableObject("apple-1", "apple", (0.8, 0.2)),
    ]
    seen = [
        TableObject("bowl-1", "bowl", (0.205, 0.2)),
        TableObject("spoon-1", "spoon", (0.23, 0.2)),  # fell off the bowl
        TableObject("paper-cup-1", "paper-cup", (0.6, 0.6)),  # where the mug should be
        TableObject("pear-1", "pear", (0.4, 0.9)),  # nothing should be here; apple gone
    ]
    kinds = sorted((d.kind, d.believed) for d in compare(seen, believed))
    assert kinds == [
        ("class", "mug-1"),
        ("missing", "apple-1"),
        ("moved", "spoon-1"),
        ("stacking", "spoon-1"),
        ("unexpected", None),
    ]
    assert compare(believed, believed) == []


def test_execute_screen_toggles_the_look_and_shows_why_it_stopped(make_session):
    asyncio.run(_execute_screen(make_session()))


async def _execute_screen(s) -> None:
    """The test-double robot has no camera: with the look on, the look after step 1
    fails, which stops the session just as a difference would, and the screen says so."""
    s.load_scene_file(DEMO)
    s.confirm_scene()
    s.plan("strap+ds")
    s.choose_plan("strap+ds")
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="execute")
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        look = app.screen.query_one("#look-line")
        assert "off (v turns it on)" in str(look.render())
        await pilot.press("v")
        await pilot.pause()
        assert s.config.verify_steps and "ON (v turns it off)" in str(look.render())
        await pilot.press("s")
        await app.workers.wait_for_complete()
        await pilot.pause()
        text = str(look.render())
        assert "LOOK: the camera sees the table differ" in text
        assert "after step 1: the look failed" in text
        await pilot.press("s")  # refused until the operator decides
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert "camera saw the table differ" in str(app.screen.query_one("#message").render())
        assert [st.status.value for st in s.segment.steps[:2]] == ["done", "pending"]
        await pilot.press("g")  # accept the belief
        await pilot.pause()
        assert s.state.mismatch == [] and "belief stands" in str(
            app.screen.query_one("#message").render()
        )


def test_a_look_unsure_between_two_classes_is_not_a_class_difference():
    believed = [TableObject("spoon-1", "spoon", (0.3, 0.12))]
    unsure = TableObject("fork-1", "fork", (0.302, 0.121), scores={"fork": 0.5, "spoon": 0.45})
    sure = TableObject("fork-1", "fork", (0.302, 0.121), scores={"fork": 0.9, "spoon": 0.05})
    assert compare([unsure], believed) == []
    assert [d.kind for d in compare([sure], believed)] == ["class"]


class _Looks:
    """A camera that returns scripted tables, one per look."""

    def __init__(self, tables) -> None:
        self.tables = list(tables)

    def look(self, name: str):
        return self.tables.pop(0)


class _Recorder:
    def __init__(self) -> None:
        self.events: list[tuple[str, str]] = []

    def event(self, kind: str, message: str, level: str = "INFO", **data) -> None:
        self.events.append((level, message))


def _loop_host(scene, tables, draft=None):
    from types import SimpleNamespace

    state = SimpleNamespace(
        config=SimpleNamespace(verify_steps=True),
        mismatch=[],
        believed_scene=lambda: scene,
        draft=draft,
        segments=[SimpleNamespace(scene=scene)],
    )
    return SimpleNamespace(
        state=state,
        recorder=_Recorder(),
        capture=_Looks(tables),
        save=lambda: None,
        decide=lambda text, **data: None,
        emit=lambda kind, **data: None,
    )


def test_the_console_loop_does_not_stop_on_a_look_that_misses_what_it_saw_there():
    """Look 1 sees the whole believed table; look 2 misses one object that look 1 saw at
    that very place: noted, no stop. A fresh loop (or one after a replan) that never saw
    the object stops on the same miss; a step reported done counts its object as seen."""
    from dbrp_console.closedloop import ClosedLoop
    from dbrp_console.lookcheck import believed_table

    scene = load_scene(DEMO)
    table = believed_table(scene)
    lone = next(o for o in table if o.on is None and all(t.on != o.id for t in table))
    without = [o for o in table if o.id != lone.id]
    pending = StepState(0, Action("move", "none-such", (0, 0)), 0.0)

    host = _loop_host(scene, [table, without])
    loop = ClosedLoop(host)
    assert loop.check(pending, 1) == []
    assert loop.check(pending, 2) == []
    assert host.state.mismatch == []
    assert any("not stopping for (missing)" in m and lone.id in m for _, m in host.recorder.events)

    fresh = _loop_host(scene, [without])
    diffs = ClosedLoop(fresh).check(pending, 1)
    assert [(d.kind, d.believed) for d in diffs] == [("missing", lone.id)]
    assert fresh.state.mismatch and fresh.state.mismatch[0]["believed"] == lone.id

    again = _loop_host(scene, [table, without])
    loop = ClosedLoop(again)
    loop.check(pending, 1)
    loop.forget()
    assert [d.believed for d in loop.check(pending, 2)] == [lone.id]

    done = StepState(0, Action("move", lone.id, (0, 0)), 0.0, status=StepStatus.DONE)
    placed = _loop_host(scene, [without])
    assert ClosedLoop(placed).check(done, 1) == []


def test_a_look_that_misses_what_the_capture_read_only_faintly_there_does_not_stop():
    """The capture kept one object on the target image's word (0.1 in the initial image,
    below a look's 0.3): the first look's miss of it at its place is noted, not a stop.
    Read clearly, or moved by the operator in the draft, the same miss stops the run."""
    from dbrp_console.closedloop import ClosedLoop
    from dbrp_console.draft import Draft
    from dbrp_console.lookcheck import believed_table

    scene = load_scene(DEMO)
    table = believed_table(scene)
    lone = next(o for o in table if o.on is None and all(t.on != o.id for t in table))
    without = [o for o in table if o.id != lone.id]
    pending = StepState(0, Action("move", "none-such", (0, 0)), 0.0)

    def drafted(score: float, moved: bool = False) -> Draft:
        d = Draft.from_scene(scene)
        for o in d.initial:
            o.detected = {"cls": o.cls, "x": o.x, "y": o.y, "on": o.on, "score": 0.9}
        o = d.find("initial", lone.id)
        o.detected["score"] = score
        if moved:
            o.detected["x"] = o.x + 0.05  # the operator moved it from where it was detected
        return d

    host = _loop_host(scene, [without], drafted(0.1))
    assert ClosedLoop(host).check(pending, 1) == []
    assert any("only faintly" in m and lone.id in m for _, m in host.recorder.events)
    for draft in (drafted(0.9), drafted(0.1, moved=True)):
        stops = ClosedLoop(_loop_host(scene, [without], draft)).check(pending, 1)
        assert [(d.kind, d.believed) for d in stops] == [("missing", lone.id)]
    loop = ClosedLoop(_loop_host(scene, [without, without], drafted(0.1)))
    loop.check(pending, 1)
    loop.forget()  # a replan from the seen table: its readings are the look's own
    assert [d.believed for d in loop.check(pending, 2)] == [lone.id]


def test_a_replan_from_a_look_mends_a_one_cell_overlap_and_says_so():
    """The look reads the spoon 6 cm from where the plan put it and one cell into the bowl
    beside it: the seen table is mended (moved apart by a cell) rather than refused, and
    the mending is a decision in the session record."""
    from dataclasses import replace as dc_replace

    from dbrp_console.closedloop import ClosedLoop
    from dbrp_console.lookcheck import believed_table
    from planning.scene import check_scene

    scene = load_scene(DEMO)
    table = believed_table(scene)
    seen = [dc_replace(o, xy=(0.24, 0.12)) if o.id == "spoon-1" else o for o in table]
    host = _loop_host(scene, [seen])
    decided: list[str] = []
    host.decide = lambda text, **data: decided.append(text)
    loop = ClosedLoop(host)
    pending = StepState(0, Action("move", "none-such", (0, 0)), 0.0)
    assert [d.kind for d in loop.check(pending, 1)] == ["moved"]
    start = loop.seen_scene()
    assert check_scene(start) == []
    spoon, bowl = start.obj("spoon-1").start.at, start.obj("bowl-1").start.at
    assert (spoon[0] - bowl[0]) == 24 - 15 + 1  # one cell apart more than the look read
    assert decided and "bowl-1 and spoon-1 overlapped by 1 cell(s) along x" in decided[0]


def test_a_class_the_operator_corrected_is_the_same_object_to_the_look_and_the_replan():
    """The detector read apple-1 as an apple; the operator corrected it to a pear. A look
    (the same detector) reads an apple there again: that is the corrected pear, in the
    comparison and in a replan from the seen table. Without the correction the same look
    cannot be paired up, and the refusal names the objects that differ."""
    from dataclasses import replace as dc_replace

    from dbrp_console.closedloop import ClosedLoop
    from dbrp_console.draft import Draft
    from dbrp_console.lookcheck import believed_table, far_matches, scene_from_seen

    base = load_scene(DEMO)
    objs = tuple(dc_replace(o, cls="pear") if o.id == "apple-1" else o for o in base.objects)
    scene = dc_replace(base, objects=objs)  # the scene the operator confirmed
    seen = [  # the look: the apple where the pear stands, the spoon 6 cm off (a difference)
        dc_replace(o, cls="apple", scores={"apple": 0.8})
        if o.id == "apple-1"
        else dc_replace(o, xy=(o.xy[0] + 0.06, o.xy[1]))
        if o.id == "spoon-1"
        else o
        for o in believed_table(base)
    ]
    believed = believed_table(scene, {"apple-1": {"apple"}})
    assert far_matches(seen, believed) is not None
    assert far_matches(seen, believed_table(scene)) is None
    try:
        scene_from_seen(scene, seen)
    except ValueError as exc:
        assert "not seen: apple-1 (pear)" in str(exc)
        assert "seen but not in the plan: an apple at" in str(exc)
    else:
        raise AssertionError("an uncorrected look must be refused")

    draft = Draft.from_scene(scene)
    for o in draft.initial:
        o.detected = {"cls": "apple" if o.id == "apple-1" else o.cls, "x": o.x, "y": o.y}
    host = _loop_host(scene, [seen], draft)
    loop = ClosedLoop(host)
    pending = StepState(0, Action("move", "none-such", (0, 0)), 0.0)
    assert [(d.kind, d.believed) for d in loop.check(pending, 1)] == [("moved", "spoon-1")]
    start = loop.seen_scene()  # the replan's start: the pear kept, where the look saw it
    assert start.obj("apple-1").cls == "pear"


def test_a_look_on_request_finds_what_no_step_said_and_the_replan_starts_there(make_session):
    """Looks after steps off; someone moves the box after step 1; ``w`` (look now) sees it,
    keeps the difference as a step's look would, and the replan starts from the seen box."""
    robot = NudgedStandIn(load_scene(DEMO), dx=-0.12)
    s = make_session(driver=robot, perception="oracle")
    s.capture_standin(load_scene(DEMO))
    s.confirm_scene()
    s.plan("strap+ds")
    s.choose_plan("strap+ds")
    assert s.execute_next().status is StepStatus.DONE and robot.nudged
    assert not s.config.verify_steps and s.state.mismatch == []
    diffs = s.look_now()
    assert diffs and any(d.message.startswith("box-1: not seen near") for d in diffs)
    assert s.state.mismatch and "look-1" in s.images
    asyncio.run(_look_on_screen(s, robot))
    s.replan_from_seen("strap+ds")
    assert s.segment.scene.cell_to_m(s.segment.scene.obj("box-1").start.at) == (0.63, 0.25)
    review = read_recording(session_recordings(s.store.root))
    assert any(e.kind == "verify" and e.text.startswith("on request:") for e in review.events)
    assert any(e.kind == "decision" and e.text == "look at the table now" for e in review.events)


async def _look_on_screen(s, robot) -> None:
    """Execute shows the look's image with its caption, and offers g (accept) now."""
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: robot, start="execute")
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.pause()
        panel = app.screen.query_one("#exec-camera")
        assert panel.view is not None and panel.view.caption.startswith("CAMERA on request")
        assert app.screen.check_action("accept", ()) is True
        assert app.screen.check_action("retry", ()) is False
