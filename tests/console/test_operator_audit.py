"""What an operator audit of the console found, each pinned down: the named oracle
labelled wherever its results show, the closed loop's non-stopping notes on screen, the
robot's state after it moved, and the look's state said once. Deterministic: the
test-double robot, budget-bounded plans, scripted looks."""

from __future__ import annotations

import asyncio

from dbrp_console.app import ConsoleApp
from dbrp_console.model import ORACLE_TAG
from tests.console.conftest import DEMO
from tests.console.fakes import FakeDriver
from tests.console.pilot import started, until


def _render(app, selector: str) -> str:
    return str(app.screen.query_one(selector).render())


def _planned(s, oracle: bool = False):
    s.load_scene_file(DEMO)
    if oracle:  # as CaptureFlow._oracle leaves it
        s.state.perception = {"mode": "oracle"}
        s.config.perception = "oracle"
    s.confirm_scene()
    s.plan("strap+ds")
    return s


def test_the_oracle_is_named_on_plan_execute_finish_and_in_the_looks(make_session):
    s = _planned(make_session(), oracle=True)
    s.config.verify_steps = True
    assert s.summary().lines()[0].startswith(f"perception: {ORACLE_TAG}")
    assert "the scene and the looks" in s.summary().lines()[0]
    asyncio.run(_oracle_screens(s))


async def _oracle_screens(s) -> None:
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="plan")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        assert ORACLE_TAG in _render(app, "#plan-gap")
        await pilot.press("x")  # execute the shown plan
        await pilot.pause()
        assert app.current_mode == "execute"
        assert f"look after every step ({ORACLE_TAG}): ON" in _render(app, "#look-line")


def test_a_vision_session_names_no_oracle(make_session):
    s = _planned(make_session())
    assert not any("ORACLE" in line for line in s.summary().lines())


def test_the_looks_verify_lines_name_the_oracle():
    from dbrp_console.closedloop import ClosedLoop
    from dbrp_console.lookcheck import believed_table
    from dbrp_console.model import StepState
    from planning.plan import Action
    from planning.scene_io import load_scene
    from tests.console.test_closed_loop import _loop_host

    scene = load_scene(DEMO)
    host = _loop_host(scene, [believed_table(scene)])
    host.state.config.perception = "oracle"
    ClosedLoop(host).check(StepState(0, Action("move", "none-such", (0, 0)), 0.0), 1)
    assert host.recorder.events[-1][1].startswith(f"after step 1: the camera ({ORACLE_TAG}) sees")


def test_the_execute_screen_shows_what_the_look_noted_without_stopping(make_session):
    """A look's own miss of an object seen there before does not stop the run, but the
    operator sees it (after the serious differences), not only the review."""
    s = _planned(make_session())
    s.choose_plan("strap+ds")
    s.loop.notes = ["not stopping for (missing): bowl-1: not seen near (0.150, 0.150)"]
    s.state.mismatch = [{"kind": "unexpected", "message": "a bowl is seen at (0.267, 0.267)"}]
    asyncio.run(_notes(s))


async def _notes(s) -> None:
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="execute")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        text = _render(app, "#look-line")
        assert text.index("a bowl is seen at") < text.index("not stopping for (missing): bowl-1")


def test_the_robot_line_says_where_the_robot_is_after_a_step_and_the_look_once(make_session):
    s = _planned(make_session())
    s.choose_plan("strap+ds")
    assert s.robot_state == "homed"
    asyncio.run(_robot_line(s))


async def _robot_line(s) -> None:
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="execute")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        await pilot.press("s")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert _render(app, "#robot-line").startswith("robot idle at (")
        await pilot.press("v")
        await pilot.pause()
        assert "ON (v turns it off)" in _render(app, "#look-line")
        assert "on" not in _render(app, "#message")  # said once, on the look line


def test_long_messages_and_problems_wrap_rather_than_lose_their_instruction(make_session):
    for k, size in enumerate(((120, 40), (80, 24))):
        s = _planned(make_session(f"wrap-{k}"))
        s.choose_plan("strap+ds")
        asyncio.run(_wrapped(s, size))


async def _wrapped(s, size) -> None:
    from dbrp_console.model import holding_message

    long = holding_message("bowl-1", 3)
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="execute")
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        app.screen.say(long, True)
        await pilot.pause()
        box = app.screen.query_one("#message")
        need = -(-len(long) // (size[0] - 2))  # lines at the width, padding aside
        assert box.size.height >= need, (size, box.size)
        for oid in ("spoon-1", "fork-1", "mug-1"):
            s.edit("set_field", "initial", oid, "x", "0.75")  # onto the box: problems
        app.goto("correct")
        await pilot.pause()
        problems = s.problems()
        assert len(problems) >= 3
        box = app.screen.query_one("#problems")
        assert box.size.height >= len(problems), (size, box.size, problems)


def test_the_plan_screen_shows_the_gap_of_the_plan_it_shows(make_session):
    """Plan strap+ds, switch to mcts (o) and plan again: the cost and the gap beside it
    are both mcts's, from the same (per-scene) bound; a replan on Execute uses the
    executed plan's planner, not the one the Plan screen shows now."""
    s = make_session()
    s.load_scene_file(DEMO)
    s.confirm_scene()
    asyncio.run(_gap(s))


async def _gap(s) -> None:
    from dbrp_console.planner import gap_line

    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="plan")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        await pilot.press("p")
        await app.workers.wait_for_complete()
        await pilot.pause()
        bound = s.planner.known_bound(s.current_start_scene())
        assert bound is not None
        await pilot.press("o")  # strap+ds -> mcts
        await pilot.press("p")
        await app.workers.wait_for_complete()
        await pilot.pause()
        await pilot.pause()
        assert app.screen.shown == "mcts"
        cost = s.plans["mcts"].cost
        assert _render(app, "#incumbent") == f"mcts: cost {cost:.3f}"
        assert gap_line(cost, bound) in _render(app, "#plan-gap")
        app.screen.query_one("#compare").focus()
        await pilot.press("up")  # the operator selects strap+ds's row: its own cost and gap
        await pilot.pause()
        assert app.screen.shown == "strap+ds"
        other = s.plans["strap+ds"].cost
        assert _render(app, "#incumbent") == f"strap+ds: cost {other:.3f}"
        assert gap_line(other, bound) in _render(app, "#plan-gap")
        s.choose_plan("strap+ds")
        app.goto("execute")
        await pilot.pause()
        assert app.screen.replan_settings()[0] == "strap+ds"


class _GatedDriver(FakeDriver):
    """The test double, except that each step ends only once ``gate`` is open."""

    def __init__(self) -> None:
        super().__init__()
        import threading

        self.gate = threading.Event()

    def execute(self, step, cancel=None):
        self.started.set()
        self.gate.wait(10.0)
        return super().execute(step, cancel)


def test_the_quit_dialog_pauses_the_run_and_no_resumes_it(make_session):
    """While the question is up the run stops after the current step (not steps 2-4);
    n takes the pause back and the run goes on; both are decisions in the session."""
    robot = _GatedDriver()
    s = _planned(make_session(driver=robot))
    s.choose_plan("strap+ds")
    decided: list[str] = []
    record = s.decide
    s.decide = lambda text, **data: (decided.append(text), record(text, **data))
    asyncio.run(_quit_dialog(s, robot, decided))


async def _quit_dialog(s, robot, decided) -> None:
    from drivers.base import StepStatus

    app = ConsoleApp(s, driver_factory=lambda cfg, scene: robot, start="execute")
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        await pilot.press("r")
        await started(pilot, robot)
        await pilot.press("ctrl+q")
        await pilot.pause()
        assert app.screen.__class__.__name__ == "Confirm"
        robot.gate.set()  # step 1 ends while the question is up
        await until(pilot, lambda: not app.robot_busy, "the step's end")
        assert [st.status for st in s.segment.steps].count(StepStatus.DONE) == 1
        assert s.robot_state.startswith("paused")  # said until the run goes on, not overwritten
        assert any(
            t.startswith("pause after the current step: the operator asked") for t in decided
        )
        await pilot.press("n")
        await app.workers.wait_for_complete()
        await pilot.pause()
        assert all(st.status is StepStatus.DONE for st in s.segment.steps)
        assert any(t.startswith("resume: the operator chose not to quit") for t in decided)


def test_opencv_keeps_its_own_warnings_off_the_terminal(tmp_path, capfd):
    """A non-image file read in Capture: OpenCV's [ WARN:...] line would print over the
    TUI; the console's own message says what is wrong with the file."""
    import cv2

    from dbrp_console.capture import quiet_opencv

    quiet_opencv()
    assert cv2.imread(str(tmp_path / "no-such-image.png")) is None
    assert "WARN" not in capfd.readouterr().err


def test_the_help_fits_its_box_and_names_every_execute_key():
    import re

    from dbrp_console.screens.help import HELP_TEXT

    lines = [re.sub(r"\[/?b\]", "", line) for line in HELP_TEXT.splitlines()]
    assert max(len(line) for line in lines) <= 73  # the box's text width at 80 columns
    assert any("add CLS X Y" in line for line in lines)  # a command never split
    text = "\n".join(lines)
    for key in ("v look after every step", "g accept the belief", "k skip: the step is not done"):
        assert key in text


def test_the_map_leaves_a_skipped_step_out():
    from dbrp_console.mapview import before_after
    from planning import load_scene, plan

    scene = load_scene("scenes/demo.scene.json")
    actions = plan(scene, "strap+ds", budget=20, seed=0, time_limit=60).plan.actions
    assert actions[0].object == "apple-1" and actions[1].object != "apple-1"

    def halves(text) -> tuple[str, str]:
        plain = text.plain
        cut = plain.index("\nafter ")
        return plain[:cut].split("\n", 1)[1], plain[cut + 1 :].split("\n", 1)[1]

    before0, after0 = halves(before_after(scene, actions, 0, skipped=frozenset({0})))
    assert before0 == after0  # skipped: nothing moved
    assert "skipped: not done" in before_after(scene, actions, 0, skipped=frozenset({0})).plain
    # the next step starts from the table the skip left, not from the plan's
    before1, _ = halves(before_after(scene, actions, 1, skipped=frozenset({0})))
    planned1, _ = halves(before_after(scene, actions, 1))
    assert before1 == before0 != planned1


def test_declining_to_quit_keeps_the_operators_own_pause(make_session):
    """Space (pause), then ctrl+q while the step runs, then n: the run stays paused, as
    the operator asked before the question; n takes back only a pause the question made."""
    from drivers.base import StepStatus

    robot = _GatedDriver()
    s = _planned(make_session(driver=robot))
    s.choose_plan("strap+ds")

    async def go() -> tuple[int, int]:
        app = ConsoleApp(s, driver_factory=lambda cfg, scene: robot, start="execute")
        async with app.run_test(size=(120, 40)) as pilot:
            await pilot.pause()
            await pilot.press("r")
            await started(pilot, robot)
            await pilot.press("space")
            await pilot.press("ctrl+q")
            await pilot.pause()
            robot.gate.set()
            await until(pilot, lambda: not app.robot_busy, "the step's end")
            before = [st.status for st in s.segment.steps].count(StepStatus.DONE)
            await pilot.press("n")
            await app.workers.wait_for_complete()
            await pilot.pause()
            return before, [st.status for st in s.segment.steps].count(StepStatus.DONE)

    before, after = asyncio.run(go())
    assert before == after == 1 and s.pause_pending


def test_no_step_starts_while_the_camera_looks_on_request(make_session):
    """w, then s while the look is still going: the step is refused (robot busy)."""
    import threading

    from drivers.base import StepStatus
    from drivers.sim import SimDriver
    from planning.scene_io import load_scene

    robot = SimDriver(load_scene(DEMO))
    s = make_session(driver=robot, perception="oracle")
    s.capture_standin(load_scene(DEMO))
    s.confirm_scene()
    s.plan("strap+ds")
    s.choose_plan("strap+ds")
    in_look, go_on = threading.Event(), threading.Event()
    real = s.loop.look_now

    def slow_look():
        in_look.set()
        go_on.wait(5)
        return real()

    s.loop.look_now = slow_look

    async def go() -> StepStatus:
        app = ConsoleApp(s, driver_factory=lambda cfg, scene: robot, start="execute")
        async with app.run_test(size=(120, 40)) as pilot:
            await pilot.pause()
            await pilot.press("w")
            await until(pilot, in_look.is_set, "the look")
            await pilot.press("s")
            await pilot.pause(0.2)
            status = s.segment.steps[0].status
            go_on.set()
            await app.workers.wait_for_complete()
            await pilot.pause()
            return status

    assert asyncio.run(go()) is StepStatus.PENDING


def test_the_robot_line_names_the_step_by_its_number_in_the_session(make_session):
    import threading

    robot = _GatedDriver()
    robot.gate.set()
    s = _planned(make_session(driver=robot))
    s.choose_plan("strap+ds")
    s.execute_next()
    s.replan("strap+ds")  # the first plan's rows stay: the replan's first step is row 6
    robot.gate.clear()
    robot.started.clear()
    worker = threading.Thread(target=s.execute_next)
    worker.start()
    robot.started.wait(5)
    line, number = s.robot_state, s.step_number(s.executor.running)
    robot.gate.set()
    worker.join(10)
    assert number == 6 and line == "moving (step 6)"
