"""``planning.plan``: one entry point for every planner, by name."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

# numpy.random loads on first use (about 40 ms): import it with the planner, so that the
# first run in a process does not spend a third of a 0.1 s limit importing it
import numpy.random  # noqa: F401

from planning.astar import SearchConfig, astar
from planning.catalogue import Catalogue, default_catalogue
from planning.feasibility import infeasibility_reason
from planning.mcts import mcts_solve
from planning.plan import Action, Plan, PlanResult, Progress
from planning.problem import Problem, compile_problem
from planning.prune import prune_wasted
from planning.refine import refine as refine_plan
from planning.scene import Scene, validate_scene
from planning.simulate import simulate_valid
from planning.state import Act, initial_state, is_goal
from planning.validate import replay

PLANNERS = ("mcts", "mcts+ss", "mcts+ds", "strap", "strap+ss", "strap+ds")
DEFAULT_PLANNER = "strap+ds"


class PlannerError(ValueError):
    """Bad planner arguments (unknown name, negative limit)."""


def stacking_of(planner: str) -> str:
    """``ns`` / ``ss`` / ``ds`` for a planner name."""
    if planner not in PLANNERS:
        raise PlannerError(f"unknown planner {planner!r} (choose from {', '.join(PLANNERS)})")
    return {"ss": "ss", "ds": "ds"}.get(planner.partition("+")[2], "ns")


def to_actions(p: Problem, acts: list[Act]) -> list[Action]:
    ids = p.scene.ids
    out = []
    for a in acts:
        if a.kind == "move":
            assert a.to is not None  # a move always has its cell
            out.append(Action("move", ids[a.obj], to=a.to))
        else:
            assert a.on is not None  # a stack always has its base
            out.append(Action("stack", ids[a.obj], on=ids[a.on]))
    return out


def from_actions(p: Problem, actions: list[Action]) -> list[Act]:
    idx = {oid: i for i, oid in enumerate(p.scene.ids)}
    out = []
    for a in actions:
        if a.kind == "move":
            assert a.to is not None
            out.append(Act("move", idx[a.object], to=(a.to[0], a.to[1])))
        else:
            assert a.on is not None
            out.append(Act("stack", idx[a.object], on=idx[a.on]))
    return out


def plan(
    scene: Scene,
    planner: str = DEFAULT_PLANNER,
    time_limit: float = 10.0,
    seed: int = 0,
    on_progress: Callable[[Progress], None] | None = None,
    budget: int | None = None,
    buffers: int = 4,
    refine: bool = True,
    catalogue: Catalogue | None = None,
    should_stop: Callable[[], bool] | None = None,
    config: SearchConfig | None = None,
) -> PlanResult:
    """Plan ``scene`` with the named planner.

    ``time_limit`` bounds the wall time (refinement included); ``budget`` bounds A*
    expansions or MCTS iterations, which with a fixed ``seed`` makes a run
    repeatable. ``should_stop`` lets a caller (the console) end the search early;
    the incumbent is returned.
    """
    stacking = stacking_of(planner)
    if not math.isfinite(time_limit) or time_limit <= 0:
        raise PlannerError(f"time limit must be a positive number of seconds, got {time_limit}")
    if budget is not None and budget < 1:
        raise PlannerError(f"budget must be at least 1, got {budget}")
    if buffers < 1:
        raise PlannerError(f"--buffers must be at least 1, got {buffers}")
    catalogue = catalogue or default_catalogue()
    validate_scene(scene, catalogue)
    t0 = time.perf_counter()
    p = compile_problem(scene, stacking, catalogue)
    rng = np.random.default_rng(seed)
    reason = infeasibility_reason(p)
    if reason is not None:
        return PlanResult(None, False, time.perf_counter() - t0, 0, message=reason)
    if is_goal(p, initial_state(p)):
        pl = Plan(scene.name, scene.mode, [], 0.0, planner, seed, time_limit, 0.0)
        return PlanResult(pl, True, 0.0, 0, 0.0, 0.0, "already at the goal", [(0.0, 0.0)])
    cfg = config or SearchConfig(n_buf=buffers, budget=budget)
    search_share = 1.0 - cfg.refine_share if refine else 1.0
    expansions = 0
    history: list[tuple[float, float]] = []
    first_t = final_t = None
    if planner.startswith("mcts"):
        res = mcts_solve(
            p, initial_state(p), rng, deadline=t0 + time_limit * search_share, max_iterations=budget
        )
        acts = res.actions
        expansions = res.iterations
        if acts is not None:
            first_t = final_t = time.perf_counter() - t0
            history.append((first_t, simulate_valid(p, acts).total))
    else:
        cfg.n_buf, cfg.budget = buffers, budget
        sr = astar(p, rng, time_limit * search_share, cfg, on_progress, should_stop, time_limit)
        acts, expansions = sr.actions, sr.expansions
        first_t, final_t, history = (
            sr.first_solution_seconds,
            sr.final_cost_seconds,
            list(sr.history),
        )
    if acts is None:
        secs = time.perf_counter() - t0
        return PlanResult(
            None,
            False,
            secs,
            expansions,
            message=f"no plan found within {time_limit:g} s"
            + (f" / {budget} expansions" if budget else ""),
        )
    if refine:
        before = simulate_valid(p, acts).total
        deadline = None if budget is not None else t0 + time_limit
        acts = refine_plan(p, acts, deadline=deadline)
        after = simulate_valid(p, acts).total
        if after < before - 1e-12:
            final_t = time.perf_counter() - t0
            history.append((final_t, after))
    # no returned plan holds a wasted action (planning/prune.py); its replays are also the
    # independent check that a planner bug never reaches the robot
    actions, pruned = prune_wasted(scene, to_actions(p, acts), stacking, catalogue)
    cost = replay(scene, actions, stacking=stacking, catalogue=catalogue).cost
    secs = time.perf_counter() - t0
    pl = Plan(
        scene.name,
        scene.mode,
        actions,
        cost,
        planner,
        seed,
        time_limit,
        secs,
        stats={
            "expansions": expansions,
            "buffers": buffers,
            "refined": refine,
            "pruned": pruned,
        },
    )
    if on_progress:
        on_progress(Progress(secs, expansions, cost, None, "done"))
    return PlanResult(pl, True, secs, expansions, first_t, final_t, "", history)
