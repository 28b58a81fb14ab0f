"""Test doubles for the benchmark harness: tiny planners with ``planning.plan``'s signature.

``direct`` moves each object straight to its goal whenever the goal footprint is free
(so it solves scenes without cyclic blocking, e.g. any 1-object scene); ``invalid``
returns a plan that drives an object off the table; ``crash`` raises.
"""

from __future__ import annotations

from planning.plan import Action, Plan, PlanResult
from planning.scene import Scene, footprint_bounds
from planning.validate import validate


def _free(scene: Scene, pos: dict, oid: str, cell: tuple[int, int]) -> bool:
    sz = {o.id: o.size for o in scene.objects}
    x0, x1, y0, y1 = footprint_bounds(cell, sz[oid])
    for other, p in pos.items():
        if other == oid:
            continue
        a0, a1, b0, b1 = footprint_bounds(p, sz[other])
        if not (x1 < a0 or a1 < x0 or y1 < b0 or b1 < y0):
            return False
    return True


def direct(
    scene: Scene,
    planner: str = "strap",
    time_limit: float = 1.0,
    seed: int = 0,
    budget=None,
    buffers: int = 4,
    refine: bool = True,
    on_progress=None,
) -> PlanResult:
    pos = {o.id: o.start.at for o in scene.objects}
    todo = [o for o in scene.objects if o.start.at != o.goal.at]
    actions: list[Action] = []
    while todo:
        movable = [o for o in todo if _free(scene, pos, o.id, o.goal.at)]
        if not movable:
            return PlanResult(None, False, 0.01, expansions=len(actions), message="blocked")
        o = movable[0]
        actions.append(Action("move", o.id, to=o.goal.at))
        pos[o.id] = o.goal.at
        todo.remove(o)
    cost = validate(scene, actions)
    plan = Plan(scene.name, scene.mode, actions, cost, planner, seed, time_limit, 0.01)
    hist = [(0.005, cost + 1.0), (0.01, cost)]
    return PlanResult(
        plan,
        True,
        0.01,
        expansions=len(actions),
        first_solution_seconds=0.005,
        final_cost_seconds=0.01,
        history=hist,
    )


def invalid(
    scene: Scene,
    planner: str = "strap",
    time_limit: float = 1.0,
    seed: int = 0,
    budget=None,
    buffers: int = 4,
    refine: bool = True,
    on_progress=None,
) -> PlanResult:
    o = scene.objects[0]
    plan = Plan(
        scene.name,
        scene.mode,
        [Action("move", o.id, to=(-50, -50))],
        1.0,
        planner,
        seed,
        time_limit,
    )
    return PlanResult(
        plan,
        True,
        0.01,
        expansions=1,
        first_solution_seconds=0.01,
        final_cost_seconds=0.01,
        history=[(0.01, 1.0)],
    )


def crash(scene: Scene, **kwargs) -> PlanResult:
    raise RuntimeError("planner exploded")
