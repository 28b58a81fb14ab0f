"""The Plan screen's gap line (a proven lower bound, computed off the UI thread) and the
offer to treat look-alike duplicates as interchangeable (recorded in the session)."""

from __future__ import annotations

import asyncio
import io
import json

import pytest

from dbrp_console.app import ConsoleApp
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.planner import duplicates_line, gap_line
from dbrp_console.session import ConnectConfig, Session, SessionError
from planning.bound import Bound
from planning.plan import load_plan
from planning.scene_io import load_scene
from planning.validate import replay
from tests.console.conftest import DEMO
from tests.console.fakes import FakeDriver

# two apples that would cross the table as written, and a mug


def _obj(oid: str, cls: str, start: list[float], goal: list[float]) -> dict:
    return {"id": oid, "class": cls, "start": {"at": start}, "goal": {"at": goal}}


APPLES = {
    "format": "dbrp-scene/1",
    "name": "apples",
    "table": {"size": [0.6, 0.6], "resolution": 0.01},
    "robot": {"mode": "stationary", "pick_place_cost": 0.2},
    "objects": [
        _obj("apple-1", "apple", [0.1, 0.1], [0.5, 0.45]),
        _obj("apple-2", "apple", [0.5, 0.3], [0.1, 0.25]),
        _obj("mug-1", "mug", [0.3, 0.5], [0.3, 0.1]),
    ],
}


@pytest.fixture
def apples(tmp_path):
    path = tmp_path / "apples.scene.json"
    path.write_text(json.dumps(APPLES))
    return path


def test_gap_line_says_how_far_from_the_optimum_at_most():
    assert gap_line(11.0, Bound(10.0, "dp", 9.0)) == "at most 10.0 % above optimal (bound: dp)"
    assert gap_line(10.0, Bound(10.0, "dp", 9.0)).startswith("at most 0.0 %")
    assert gap_line(3.0, None) == ""
    assert gap_line(3.0, Bound(0.0, "count", 0.0)).startswith("gap unknown")


def test_toggle_is_saved_recorded_and_lowers_the_cost(make_session, apples, tmp_path):
    s = make_session()
    s.load_scene_file(apples)
    scene = s.confirm_scene()
    assert duplicates_line(scene) == "i: duplicates interchangeable?"
    written = s.plan("strap+ds", 5.0, seed=0).plan
    said: list[str] = []
    s.listeners.append(lambda kind, data: said.append(data.get("text", "")))
    assert s.set_interchangeable(True) == (("apple-1", "apple-2"),)
    assert duplicates_line(s.state.scene) == "duplicates interchangeable (i: off)"
    assert "duplicates interchangeable: apple-1/apple-2" in said  # a recorded decision
    free = s.plan("strap+ds", 5.0, seed=0).plan
    assert free.cost < written.cost - 1e-6 and free.stats["assignment"]
    bound = s.lower_bound()
    assert bound.value <= free.cost + 1e-9 and s.lower_bound() is bound  # computed once
    assert replay(s.state.scene, free.actions).assignment["apple-1"] == "apple-2"
    s.close()
    back = Session.resume(tmp_path / "session")  # the choice is in the saved scene
    assert back.state.scene.interchangeable == (("apple-1", "apple-2"),)
    back.close()


def test_no_duplicates_and_after_execution_are_refused(make_session):
    s = make_session()
    s.load_scene_file(DEMO)
    s.confirm_scene()
    with pytest.raises(SessionError, match="no look-alike duplicates"):
        s.set_interchangeable(True)
    assert duplicates_line(s.state.scene) == ""
    s.plan("strap+ds", 5.0, seed=0)
    s.choose_plan("strap+ds")
    with pytest.raises(SessionError, match="execution has begun"):
        s.set_interchangeable(False)


def test_plan_screen_offers_the_toggle_and_shows_the_gap(tmp_path, apples, budget_planner):
    asyncio.run(_screen(tmp_path, apples, budget_planner))


async def _screen(tmp_path, apples, budget_planner):
    session = Session.create(
        tmp_path / "p", ConnectConfig(driver="sim", task=str(DEMO)), planner_fn=budget_planner
    )
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    async with app.run_test(size=(120, 30)) as pilot:
        session.load_scene_file(apples)
        session.confirm_scene()
        app.goto("plan")
        await pilot.pause()
        gap = app.screen.query_one("#plan-gap")
        assert "i: duplicates interchangeable?" in str(gap.render())
        await pilot.press("i")
        await pilot.pause()
        assert session.state.scene.interchangeable == (("apple-1", "apple-2"),)
        assert "duplicates interchangeable (i: off)" in str(gap.render())
        await pilot.press("p")
        for _ in range(300):  # the planner worker, then the bound worker
            await pilot.app.workers.wait_for_complete()
            await pilot.pause(0.01)
            if "above optimal" in str(gap.render()):
                break
        text = str(gap.render())
        assert "above optimal (bound: dp)" in text, text
        pct = float(text.split("at most ")[1].split(" %")[0])
        cost = session.plans["strap+ds"].cost
        b = session.planner.known_bound(session.state.scene)
        assert pct == pytest.approx((cost - b.value) / b.value * 100, abs=0.06)
    session.close()


def test_headless_run_with_interchangeable_duplicates(tmp_path, apples):
    out = io.StringIO()
    opts = RunOptions(
        driver="serial",
        port="fake",
        scene=str(apples),
        session_dir=str(tmp_path / "run"),
        budget=200,
        interchangeable=True,
    )
    assert run_headless(opts, out, driver=FakeDriver()) == 0, out.getvalue()
    text = out.getvalue()
    assert "interchangeable: apple-1 / apple-2" in text and "goal: reached" in text
    scene = load_scene(tmp_path / "run" / "segment-0.scene.json")
    plan = load_plan(tmp_path / "run" / "segment-0.plan.json", scene)
    assert replay(scene, plan.actions).assignment["apple-1"] == "apple-2"
