"""The whole workflow driven through the TUI with Textual's pilot on the PyBullet stand-in:
capture, correct (class, stack relation, a flagged overlap), plan, step, abort in the middle
of a step, resume from the folder, run to the end, finish with the goal reached. The quit
dialog and the palette use the protocol test double (no physics needed)."""

from __future__ import annotations

import asyncio
import threading

from textual.widgets import Input

from dbrp_console.app import ConsoleApp
from dbrp_console.review import read_recording, session_recordings
from dbrp_console.session import ConnectConfig, Session
from drivers.base import StepStatus
from tests.console.conftest import DEMO
from tests.console.fakes import FailingConnectDriver, FakeDriver
from tests.console.pilot import message, settle, started, until


async def running(pilot, session, timeout: float = 5.0) -> None:
    """Wait, without blocking the app's loop, until the session is inside a step."""
    for _ in range(int(timeout / 0.005)):
        if session.running is not None:
            return
        await pilot.pause(0.005)
    raise AssertionError(
        f"the step never started: {message(pilot.app)}; {[s.status for s in session.segment.steps]}"
    )


async def command(pilot, line: str) -> None:
    """Type a command line as the operator does: ``:`` focuses the command input (the
    binding under test), the line goes in whole (Textual tests its Input's typing; a key
    press per character cost the suite seconds), Enter submits it."""
    await pilot.press("colon")
    box = pilot.app.screen.query_one("#command", Input)
    assert box.has_focus, "':' did not focus the command line"
    box.value = line
    await pilot.press("enter", "escape")  # escape: back from the command line to the table
    await pilot.pause()


def test_workflow_abort_resume_finish(tmp_path, budget_planner):
    asyncio.run(_test_workflow_abort_resume_finish(tmp_path, budget_planner))


async def _test_workflow_abort_resume_finish(tmp_path, budget_planner):
    from drivers.sim import SimDriver

    root = tmp_path / "s"
    session = Session.create(
        root,
        ConnectConfig(driver="sim", task=str(DEMO), perception="oracle"),
        planner_fn=budget_planner,
    )
    robots: list[SimDriver] = []

    def standin(cfg, scene):
        robots.append(SimDriver(scene))  # at 120 Hz (conftest: standin_at_120_hz)
        return robots[-1]

    app = ConsoleApp(session, driver_factory=standin)
    async with app.run_test(size=(80, 24)) as pilot:
        assert app.current_mode == "connect"
        await pilot.press("c")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert session.robot_state == "homed" and app.current_mode == "capture"
        await pilot.press("g")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert "captured both arrangements" in message(app), message(app)
        assert {o.source for o in session.draft.initial} == {"ORACLE: stand-in ground truth"}
        assert (root / "images" / "initial.png").is_file() and (
            root / "images" / "target.png"
        ).is_file()
        await pilot.press("f4")
        await pilot.pause()
        # change a class (the pair then disagrees, which the console says at once)
        await command(pilot, "class mug-1 paper-cup")
        assert "class paper-cup but its target 'mug-1' is a mug" in str(
            app.screen.query_one("#problems").render()
        )
        await pilot.press("t")
        await command(pilot, "class mug-1 paper-cup")
        # a stack relation in the target arrangement
        await command(pilot, "on apple-1 box-1")
        assert session.draft.find("target", "apple-1").on == "box-1"
        # an overlap the console flags, then fixed
        await pilot.press("t")
        await command(pilot, "move fork-1 0.16 0.16")
        assert "overlapping footprints in initial" in str(
            app.screen.query_one("#problems").render()
        )
        await pilot.press("c")
        await pilot.pause()
        assert app.current_mode == "correct" and "not valid yet" in message(app)
        await command(pilot, "move fork-1 0.50 0.15")
        assert "valid" in str(app.screen.query_one("#problems").render())
        await pilot.press("c")
        await pilot.pause()
        assert app.current_mode == "plan"
        assert session.scene.obj("apple-1").goal.on == "box-1"
        assert session.scene.obj("mug-1").cls == "paper-cup"
        await pilot.press("p")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert "strap+ds:" in message(app), message(app)
        await pilot.press("x")
        await pilot.pause()
        assert app.current_mode == "execute"
        await pilot.press("s")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert session.segment.steps[0].status is StepStatus.DONE, session.segment.steps[0].message
        # abort in the middle of the second step (run it in real time so that it lasts)
        robots[-1].real_time = True
        await pilot.press("s")
        await running(pilot, session)
        await pilot.press("a")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert session.segment.steps[1].status is StepStatus.INTERRUPTED, session.segment.steps[1]
        assert "interrupted" in message(app)
        await pilot.press("ctrl+q")
        await pilot.pause()

    # a new console resumes from the folder; the stand-in lays out the believed
    # arrangement and the step reported done is not run again
    resumed = Session.resume(root)
    assert [s.status for s in resumed.segment.steps][:2] == [
        StepStatus.DONE,
        StepStatus.INTERRUPTED,
    ]
    app2 = ConsoleApp(resumed, driver_factory=standin)
    async with app2.run_test(size=(80, 24)) as pilot:
        await pilot.press("c")
        await app2.workers.wait_for_complete()
        await pilot.pause()
        assert app2.current_mode == "execute"
        assert (
            robots[-1].scene.obj(resumed.segment.steps[0].action.object).start.at
            == resumed.segment.steps[0].action.to
        )
        await pilot.press("t")  # retry the interrupted step
        await app2.workers.wait_for_complete()
        await pilot.pause()
        await pilot.press("r")
        await app2.workers.wait_for_complete()
        await pilot.pause()
        assert app2.current_mode == "finish"
        summary = str(app2.screen.query_one("#summary").render())
        assert "goal: reached" in summary and "sim table: all 6 objects at their goals" in summary
    assert [s.attempts for s in resumed.segment.steps][0] == 1


def test_quit_while_moving_asks_first(tmp_path, budget_planner):
    asyncio.run(_test_quit_while_moving_asks_first(tmp_path, budget_planner))


async def _test_quit_while_moving_asks_first(tmp_path, budget_planner):
    session = Session.create(
        tmp_path / "q", ConnectConfig(driver="sim", task=str(DEMO)), planner_fn=budget_planner
    )
    robot = FakeDriver(step_seconds=10.0)
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: robot)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("c")
        await app.workers.wait_for_complete()
        session.load_scene_file(DEMO)
        session.confirm_scene()
        session.plan("strap+ds", 5.0)
        session.choose_plan("strap+ds")
        app.goto("execute")
        await pilot.pause()
        await pilot.press("s")
        await started(pilot, robot)
        await pilot.press("ctrl+q")
        await pilot.pause()
        assert app.screen.__class__.__name__ == "Confirm"
        await pilot.press("n")
        await pilot.pause()
        assert app.is_running and session.running is not None
        await pilot.press("ctrl+q")
        await pilot.pause()
        await pilot.press("y")
        await app.workers.wait_for_complete()
    assert robot.stops >= 1
    assert session.segment.steps[0].status is StepStatus.INTERRUPTED


def test_palette_and_help(tmp_path):
    asyncio.run(_test_palette_and_help(tmp_path))


async def _test_palette_and_help(tmp_path):
    session = Session.create(tmp_path / "h", ConnectConfig(driver="sim", task=str(DEMO)))
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("f1")
        await pilot.pause()
        assert app.screen.__class__.__name__ == "HelpScreen"
        await pilot.press("escape")
        await pilot.press("ctrl+p")
        await pilot.pause()
        for ch in "go to plan":
            await pilot.press(ch if ch != " " else "space")
        await pilot.pause(0.3)
        await pilot.press("enter")
        await pilot.pause(0.3)
        assert app.current_mode == "plan"


def test_failures_keep_the_console_up(tmp_path):
    asyncio.run(_test_failures_keep_the_console_up(tmp_path))


async def _test_failures_keep_the_console_up(tmp_path):
    """A failed connect can be retried; a bad time limit is refused; a planner bug is shown
    and recorded, and the console keeps running."""
    robots = [FailingConnectDriver(), FakeDriver()]

    def broken_planner(*a, **kw):
        raise RuntimeError("planner bug")

    root = tmp_path / "e"
    session = Session.create(
        root, ConnectConfig(driver="sim", task=str(DEMO)), planner_fn=broken_planner
    )
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: robots.pop(0))
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("c")
        await settle(pilot)
        assert "cannot open /dev/ttyUSB9" in message(app) and "connect again" in message(app)
        assert session.driver is None and app.current_mode == "connect"
        await pilot.press("c")
        await settle(pilot)
        assert session.robot_state == "homed" and app.current_mode == "capture", message(app)
        session.load_scene_file(DEMO)
        session.confirm_scene()
        app.goto("plan")
        await pilot.pause()
        app.screen.query_one("#time-limit").value = "nan"
        app.screen.action_plan()
        await pilot.pause()
        assert "time limit: expected a positive number of seconds, got 'nan'" in message(app)
        app.screen.query_one("#time-limit").value = "1"
        app.screen.action_plan()
        await settle(pilot)
        assert app.is_running
        assert "planner strap+ds: unexpected RuntimeError: planner bug" in message(app), message(
            app
        )
    review = read_recording(session_recordings(root))
    assert any(e.kind == "error" and "planner bug" in e.text for e in review.events)


def test_release_after_an_abort_and_replan_blocks_steps(tmp_path, budget_planner):
    asyncio.run(_test_release_after_an_abort_and_replan_blocks_steps(tmp_path, budget_planner))


async def _test_release_after_an_abort_and_replan_blocks_steps(tmp_path, budget_planner):
    gate, inside = threading.Event(), threading.Event()

    def planner(*a, **kw):
        if kw.get("time_limit") == 5.0 and len(session.segments) == 1:  # the replan
            inside.set()
            assert gate.wait(10.0)
        return budget_planner(*a, **kw)

    robot = FakeDriver(step_seconds=10.0, hold_on_stop=True)
    session = Session.create(
        tmp_path / "r", ConnectConfig(driver="sim", task=str(DEMO)), planner_fn=planner
    )
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: robot)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("c")
        await settle(pilot)
        session.load_scene_file(DEMO)
        session.confirm_scene()
        session.plan("strap+ds", 2.0)
        session.choose_plan("strap+ds")
        first = session.segment.steps[0].action.object
        app.goto("execute")
        await pilot.pause()
        await pilot.press("s")
        await started(pilot, robot)
        await pilot.press("a")
        await settle(pilot)
        assert robot.holding == first
        assert f"HOLDING {first}" in str(app.screen.query_one("#robot-line").render())
        await pilot.press("t")
        await pilot.pause()
        assert f"the gripper still holds '{first}'" in message(app) and "press o" in message(app)
        await pilot.press("o")
        await settle(pilot)
        assert robot.releases == 1 and robot.holding is None and "gripper open" in message(app)
        robot.step_seconds = 0.0
        await pilot.press("t")
        await settle(pilot)
        assert session.segment.steps[0].status is StepStatus.DONE, message(app)
        await pilot.press("l")
        await until(pilot, inside.is_set, "the replan")
        await pilot.press("s")
        await pilot.pause()
        assert "replanning: wait for the new plan" in message(app)
        assert robot.executed == [0]
        gate.set()
        await settle(pilot)
        assert len(session.segments) == 2 and "replanned with strap+ds" in message(app), message(
            app
        )
    assert (
        threading.get_ident() not in robot.position_threads
    )  # the UI thread never asked the robot


def test_stop_planning_key_returns_the_incumbent(tmp_path, budget_planner):
    asyncio.run(_test_stop_planning_key_returns_the_incumbent(tmp_path, budget_planner))


async def _test_stop_planning_key_returns_the_incumbent(tmp_path, budget_planner):
    """s on the Plan screen reaches the planner's should_stop; the plan it returns is kept."""
    asked, stopped = threading.Event(), threading.Event()

    def planner(scene, **kw):
        asked.set()
        for _ in range(1000):  # until the operator presses s (10 s at most)
            if kw["should_stop"]():
                stopped.set()
                break
            threading.Event().wait(0.01)
        return budget_planner(scene, **kw)

    session = Session.create(
        tmp_path / "p", ConnectConfig(driver="sim", task=str(DEMO)), planner_fn=planner
    )
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("c")
        await settle(pilot)
        session.load_scene_file(DEMO)
        session.confirm_scene()
        app.goto("plan")
        await pilot.pause()
        await pilot.press("s")
        assert "not planning" in message(app)
        await pilot.press("p")
        for _ in range(500):
            if asked.is_set():
                break
            await pilot.pause(0.01)
        await pilot.press("s")  # the planner now returns at once: no message to catch between
        await settle(pilot)
        assert stopped.is_set() and "strap+ds" in session.plans
        assert "(stopped: best so far); x executes it" in message(app), message(app)
