"""The whole session end to end without the TUI (``dbrp run``): connect, capture,
confirm, plan, execute every step, finish. Prints one line per stage."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import TextIO

from dbrp_console.robot import capture_standin, open_robot
from dbrp_console.session import PlanSettings, SessionError, new_session
from dbrp_console.store import SessionFileError
from drivers.base import Driver, StepStatus
from planning.scene import SceneError
from planning.scene_io import load_scene

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NO_PLAN = 0, 1, 2, 3


@dataclass
class RunOptions:
    driver: str
    scene: str
    port: str | None = None
    profile: str | None = None
    planner: str = "strap+ds"
    time_limit: float = 5.0
    seed: int = 0
    session_dir: str | None = None
    connect: str | None = None
    budget: int | None = None  # A* expansions / MCTS iterations: a repeatable plan

    def plan_settings(self) -> PlanSettings:
        return PlanSettings(self.planner, self.time_limit, self.seed, self.budget)


def run_headless(opts: RunOptions, out: TextIO | None = None, driver: Driver | None = None) -> int:
    """Exit 0 only when every step was acknowledged (and on the stand-in the goal check passed).
    ``driver`` overrides the one the options name (tests pass a test double)."""
    out = out or sys.stdout
    try:
        scene = load_scene(opts.scene)
    except SceneError as exc:
        print(f"dbrp run: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        session = new_session(
            opts.driver,
            opts.scene,
            opts.port,
            opts.profile,
            opts.session_dir,
            opts.connect,
            planning=opts.plan_settings(),
        )
    except (SessionError, SessionFileError) as exc:
        print(f"dbrp run: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"dbrp run: session folder {opts.session_dir or 'sessions/'}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    config = session.config
    print(f"session: {session.store.root}", file=out)
    try:
        try:
            drv = driver if driver is not None else open_robot(config, scene)
            session.attach_driver(drv)
        except SessionError as exc:
            print(f"dbrp run: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"robot: {drv.name} {session.robot_state}", file=out)
        if opts.driver == "sim":
            capture_standin(session, scene)
            print(
                "capture: initial and target images from the stand-in; objects from its ground truth",
                file=out,
            )
        else:
            session.load_scene_file(opts.scene)
            print(
                "capture: objects from the scene file (table taken to be in the start arrangement)",
                file=out,
            )
        problems = session.problems()
        if problems:
            for p in problems:
                print(f"dbrp run: {p}", file=sys.stderr)
            return EXIT_BAD_INPUT
        session.decide("scene confirmed without review (--yes)")
        session.confirm_scene()
        result = session.plan()
        if result.plan is None:
            print(f"dbrp run: no plan from {opts.planner}: {result.message}", file=sys.stderr)
            return EXIT_NO_PLAN
        seg = session.choose_plan(opts.planner)
        print(
            f"plan: {opts.planner}, {len(seg.steps)} actions, cost {result.plan.cost:.3f} "
            f"(return home included)",
            file=out,
        )
        while session.current_step() is not None:
            st = session.execute_next()
            print(
                f"  step {st.index + 1}/{len(seg.steps)} {st.status.value:<11} {st.describe(seg.scene)}"
                + (f"  ({st.message})" if st.message and st.status is not StepStatus.DONE else ""),
                file=out,
            )
            if st.status is not StepStatus.DONE:
                break
        summary = session.finish()
        for line in summary.lines():
            print(line, file=out)
        all_done = all(s.status is StepStatus.DONE for s in session.segment.steps)
        goal_ok = summary.goal_reached is not False
        return EXIT_OK if all_done and goal_ok else EXIT_FAILED
    except SessionError as exc:
        print(f"dbrp run: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        session.close()
