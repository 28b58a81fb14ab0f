"""``planning.plan``: one entry point for every planner, by name."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

# numpy.random loads on first use (about 40 ms): import it with the planner, so that the
# first run in a process does not spend a third of a 0.1 s limit importing it
import numpy.random  # noqa: F401

from planning.astar import SearchConfig, astar
from planning.catalogue import Catalogue, default_catalogue
from planning.feasibility import infeasibility_reason
from planning.goal_choice import rank_assignments
from planning.interchange import describe, moved, relabel
from planning.mcts import mcts_solve
from planning.plan import Action, Plan, PlanResult, Progress
from planning.problem import Problem, compile_problem
from planning.prune import prune_wasted
from planning.refine import refine as refine_plan
from planning.scene import Scene, validate_scene
from planning.simulate import simulate_valid
from planning.state import Act, initial_state, is_goal
from planning.validate import replay

ASSIGNMENTS_PLANNED = 2  # with interchangeable groups: how many assignments are planned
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


def _plan_fixed(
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
    """Plan ``scene`` (its goals as written) with the named planner."""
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
    assignments: int = ASSIGNMENTS_PLANNED,
) -> PlanResult:
    """Plan ``scene`` with the named planner.

    ``time_limit`` bounds the wall time (refinement included); ``budget`` bounds A*
    expansions or MCTS iterations, which with a fixed ``seed`` makes a run
    repeatable. ``should_stop`` lets a caller (the console) end the search early;
    the incumbent is returned.

    With interchangeable groups (``scene.interchangeable``) the planner also chooses
    which object fills which goal: the ``assignments`` best-ranked assignments
    (:func:`planning.goal_choice.rank_assignments`) are planned in turn, each with an
    equal share of the time and of the budget, and the cheapest plan is kept. The plan
    is on the scene's own ids; ``plan.stats["assignment"]`` holds the slots filled by
    another object than their own (``{slot: object}``).
    """
    if not scene.interchangeable:
        return _plan_fixed(
            scene,
            planner,
            time_limit,
            seed,
            on_progress,
            budget,
            buffers,
            refine,
            catalogue,
            should_stop,
            config,
        )
    stacking = stacking_of(planner)
    if assignments < 1:
        raise PlannerError(f"assignments must be at least 1, got {assignments}")
    if not math.isfinite(time_limit) or time_limit <= 0:
        raise PlannerError(f"time limit must be a positive number of seconds, got {time_limit}")
    catalogue = catalogue or default_catalogue()
    validate_scene(scene, catalogue)
    t0 = time.perf_counter()
    cands = rank_assignments(scene, stacking, catalogue)[:assignments]
    best: PlanResult | None = None
    last: PlanResult | None = None
    spent = 0
    history: list[tuple[float, float]] = []
    for k, cand in enumerate(cands):
        if k and should_stop is not None and should_stop():
            break
        left = len(cands) - k
        offset = time.perf_counter() - t0
        share_t = max(1e-3, (time_limit - offset) / left)
        share_b = None if budget is None else max(1, (budget - spent) // left)
        floor = best.plan.cost if best is not None and best.plan is not None else None

        def progress(
            pr: Progress, offset: float = offset, floor: float | None = floor, spent: int = spent
        ) -> None:
            inc = pr.incumbent_cost
            if floor is not None:
                inc = floor if inc is None else min(inc, floor)
            assert on_progress is not None
            on_progress(
                Progress(
                    offset + pr.elapsed, spent + pr.expansions, inc, pr.best_open_f, pr.message
                )
            )

        res = _plan_fixed(
            relabel(scene, cand.sigma),
            planner,
            share_t,
            seed,
            progress if on_progress is not None else None,
            share_b,
            buffers,
            refine,
            catalogue,
            should_stop,
            config,
        )
        spent += res.expansions
        # the incumbent over all assignments: only what beats the best so far
        history += [(offset + t, c) for t, c in res.history if floor is None or c < floor]
        last = res
        if res.plan is not None and (floor is None or res.plan.cost < floor - 1e-12):
            best = replace(
                res,
                first_solution_seconds=None
                if res.first_solution_seconds is None
                else offset + res.first_solution_seconds,
                final_cost_seconds=None
                if res.final_cost_seconds is None
                else offset + res.final_cost_seconds,
            )
    secs = time.perf_counter() - t0
    if best is None or best.plan is None:
        assert last is not None
        return replace(last, seconds=secs, expansions=spent)
    if history:  # the first solution of any assignment
        best = replace(best, first_solution_seconds=history[0][0])
    pl = best.plan
    assert pl is not None
    # the independent check on the scene with its groups: which assignment it reached
    rep = replay(scene, pl.actions, stacking=stacking, catalogue=catalogue)
    assert rep.assignment is not None
    pl.cost = rep.cost
    pl.time_limit = time_limit
    pl.seconds = secs
    pl.stats = {
        **pl.stats,
        "expansions": spent,
        "assignment": moved(rep.assignment),
        "assignments_planned": len(cands),
    }
    msg = describe(rep.assignment)
    return replace(best, seconds=secs, expansions=spent, message=msg, history=history)
