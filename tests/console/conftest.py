"""Shared set-up for the console tests: the demo scene, a planner bounded by an expansion
budget and a seed (never the clock), and sessions on a test-double robot.

Each (scene, planner, seed) is planned once per test session (``budget_planner``): the
plans are the same on any machine, and the suite does not wait on wall-clock plans. Only
tests about time limits plan against the clock.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

import planning
from dbrp_console.session import ConnectConfig, PlanSettings, Session
from planning.plan import PlanResult
from planning.scene import Scene
from planning.scene_io import load_scene, scene_to_dict
from tests.console.fakes import FakeDriver

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "scenes" / "demo.scene.json"
BUDGET = 2000  # A* expansions / MCTS iterations: ample for the demo's six objects
SETTINGS = PlanSettings(budget=BUDGET)
GENEROUS = 120.0  # s: the budget, not the clock, ends these plans


@pytest.fixture(autouse=True)
def standin_at_120_hz(monkeypatch):
    """The console's tests are about the console, so the stand-in runs its physics at 120 Hz,
    half the ticks of its default 240 Hz (which tests/drivers covers); the pipeline
    benchmark's reports ran at 120 Hz too (``--sim-hz``)."""
    from drivers.sim import SimDriver

    monkeypatch.setattr(SimDriver, "default_time_step", 1.0 / 120.0)


@pytest.fixture
def demo_scene():
    return load_scene(DEMO)


@pytest.fixture(scope="session")
def budget_planner():
    """``planning.plan`` under :data:`BUDGET` and the caller's seed; each distinct
    (scene, planner, seed) is planned once per test session and a copy handed out."""
    made: dict[tuple[str, str, int, int], PlanResult] = {}

    def plan(scene: Scene, planner: str = "strap+ds", seed: int = 0, **kw) -> PlanResult:
        budget = kw.get("budget") or BUDGET
        key = (json.dumps(scene_to_dict(scene), sort_keys=True), planner, seed, budget)
        if key not in made:
            made[key] = planning.plan(
                scene,
                planner=planner,
                seed=seed,
                budget=budget,
                time_limit=GENEROUS,
                on_progress=kw.get("on_progress"),
            )
        return copy.deepcopy(made[key])

    return plan


@pytest.fixture
def make_session(tmp_path, budget_planner):
    made = []

    def make(name: str = "session", driver=None, **cfg) -> Session:
        s = Session.create(
            tmp_path / name,
            ConnectConfig(driver="serial", port="fake", task=str(DEMO), **cfg),
            planner_fn=budget_planner,
            planning=SETTINGS,
        )
        s.attach_driver(driver or FakeDriver())
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()
