"""Snapshots of the main screens at 80x24 (pytest-textual-snapshot). Update them with
``pytest tests/console/test_snapshots.py --snapshot-update`` after an intended change."""

from __future__ import annotations

import asyncio

import pytest

from dbrp_console.app import ConsoleApp
from dbrp_console.session import ConnectConfig, Session
from tests.console.conftest import DEMO, SETTINGS
from tests.console.fakes import FakeDriver

SIZE = (80, 24)


@pytest.fixture
def app(tmp_path, monkeypatch, budget_planner):
    """A console on the test-double robot in a folder named ``snap`` (stable text), planning
    under an expansion budget (the same plans on any machine)."""
    monkeypatch.chdir(tmp_path)
    session = Session.create(
        "snap",
        ConnectConfig(driver="sim", task="scenes/demo.scene.json"),
        planner_fn=budget_planner,
        planning=SETTINGS,
    )
    yield ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    session.close()


def ready(app, stage: str, overlap: bool = False):
    s = app.session
    s.attach_driver(FakeDriver())
    s.load_scene_file(DEMO)
    if overlap:
        s.edit("set_field", "initial", "fork-1", "x", "0.16")
        s.edit("set_field", "initial", "fork-1", "y", "0.16")
    if stage in ("plan", "execute"):
        s.confirm_scene()
        s.plan("strap+ds", 5.0, seed=0)
        s.plan("strap", 5.0, seed=0)
        for p in s.plans.values():
            p.seconds = 0.5  # planner time varies run to run; the snapshot must not
    if stage == "execute":
        s.choose_plan("strap+ds")
        s.execute_next()
    app._start = stage


def test_connect_screen(snap_compare, app):
    assert snap_compare(app, terminal_size=SIZE)


def test_correct_screen_flags_overlap(snap_compare, app):
    ready(app, "correct", overlap=True)
    assert snap_compare(app, terminal_size=SIZE)


def test_plan_screen_compares_planners(snap_compare, app):
    ready(app, "plan")
    assert snap_compare(app, terminal_size=SIZE)


def test_execute_screen_after_one_step(snap_compare, app):
    ready(app, "execute")
    assert snap_compare(app, terminal_size=SIZE)


def test_help_screen(snap_compare, app):
    assert snap_compare(app, terminal_size=SIZE, press=["f1"])


def test_plan_screen_side_by_side(snap_compare, app):
    """v shows the second planner's actions beside the selected plan's."""
    ready(app, "plan")
    assert snap_compare(app, terminal_size=SIZE, press=["v"])


def test_side_by_side_lists_both_plans(app):
    ready(app, "plan")
    asyncio.run(_side_by_side(app))


async def _side_by_side(app):
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        await pilot.press("v")
        await pilot.pause()
        screen = app.screen
        other = screen.query_one("#other-actions")
        mine = screen.query_one("#actions")
        plans = app.session.plans
        shown, second = screen.shown, screen.other_plan()
        assert {shown, second} == {"strap+ds", "strap"}
        assert other.row_count == len(plans[second].actions) + 1  # + return home
        assert mine.row_count == len(plans[shown].actions) + 1
        assert screen.query_one("#plan-main").has_class("comparing")
        await pilot.press("v")
        assert not screen.query_one("#plan-main").has_class("comparing")
