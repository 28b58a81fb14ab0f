"""Independent plan replay: every rule checked again, the cost recomputed.

Deliberately shares no transition code with the planners (only the scene
model, the catalogue and the metric), so a planner bug cannot hide behind the
same bug in its checker.
"""

from __future__ import annotations

from dataclasses import dataclass

from planning.catalogue import Catalogue, default_catalogue
from planning.cost import make_metric, normaliser
from planning.plan import Action
from planning.scene import Scene, footprint_bounds, resolve_positions


class PlanError(ValueError):
    """A plan breaks a rule; ``step`` is the 0-based index of the failing action (or None
    when the plan ends short of the goal)."""

    def __init__(self, step: int | None, message: str) -> None:
        self.step = step
        self.reason = message
        where = f"action {step + 1}" if step is not None else "end of plan"
        super().__init__(f"{where}: {message}")


@dataclass
class Replay:
    cost: float
    action_costs: list[float]
    positions: list[dict[str, tuple[int, int]]]  # after each action
    bases: list[dict[str, str | None]]


def replay(
    scene: Scene,
    actions: list[Action],
    stacking: str = "ds",
    paper_metric: bool = False,
    catalogue: Catalogue | None = None,
    require_goal: bool = True,
) -> Replay:
    """Replay ``actions`` from the scene's start; raise :class:`PlanError` at the first fault."""
    catalogue = catalogue or default_catalogue()
    metric = make_metric(scene.mode, scene.grid, paper=paper_metric)
    nu = normaliser(scene.grid)
    H, W = scene.grid
    objs = {o.id: o for o in scene.objects}
    base: dict[str, str | None] = {o.id: o.start.on for o in scene.objects}
    start = resolve_positions(scene, "start")
    table_pos: dict[str, tuple[int, int]] = {o: start[o] for o in objs if base[o] is None}

    def top(oid: str) -> str | None:
        for k, b in base.items():
            if b == oid:
                return k
        return None

    def root(oid: str) -> str:
        while (b := base[oid]) is not None:
            oid = b
        return oid

    def chain(oid: str | None) -> list[str]:
        out = []
        while oid is not None:
            out.append(oid)
            oid = top(oid)
        return out

    def extent(members: list[str]) -> tuple[int, int]:
        """Footprint of a stack: the widest of its members on each axis."""
        return (max(objs[m].size[0] for m in members), max(objs[m].size[1] for m in members))

    def room(k: int, who: str, at: tuple[int, int], size: tuple[int, int], skip: set[str]) -> None:
        """The stack footprint ``size`` at ``at`` must be on the table and clear of every
        other stack on the table (``skip``: stacks not counted)."""
        x0, x1, y0, y1 = footprint_bounds(at, size)
        if x0 < 0 or y0 < 0 or x1 > H - 1 or y1 > W - 1:
            raise PlanError(k, f"{who} at {at} would stand off the table")
        for other, p in table_pos.items():
            if other in skip:
                continue
            members = [m for m in chain(other) if m not in skip]
            ox0, ox1, oy0, oy1 = footprint_bounds(p, extent(members))
            if not (x1 < ox0 or ox1 < x0 or y1 < oy0 or oy1 < y0):
                raise PlanError(k, f"{who} at {at} would overlap {other!r}")

    def where(oid: str) -> tuple[int, int]:
        return table_pos[root(oid)]

    arm = scene.home_cell
    total = 0.0
    costs: list[float] = []
    positions, bases = [], []
    for k, a in enumerate(actions):
        if a.object not in objs:
            raise PlanError(k, f"unknown object {a.object!r}")
        o = a.object
        if stacking in ("ss", "ns") and top(o) is not None:
            raise PlanError(k, f"{o!r} carries {top(o)!r} and static stacking forbids moving it")
        pick = where(o)
        if a.kind == "stack":
            if stacking == "ns":
                raise PlanError(k, "stack actions are not allowed without stacking")
            b = a.on
            if b not in objs:
                raise PlanError(k, f"unknown base object {b!r}")
            if b == o:
                raise PlanError(k, f"{o!r} cannot be stacked on itself")
            if not catalogue.can_stack(objs[o].cls, objs[b].cls):
                raise PlanError(
                    k,
                    f"unstable stack: a {objs[o].cls} ({o!r}) may not stand on a "
                    f"{objs[b].cls} ({b!r})",
                )
            if top(b) is not None:
                raise PlanError(k, f"base {b!r} already carries {top(b)!r}")
            # b must not be in o's own stack
            cur = top(o)
            while cur is not None:
                if cur == b:
                    raise PlanError(k, f"{b!r} stands on {o!r}: stacking would make a cycle")
                cur = top(cur)
            place = where(b)
            moving = chain(o)
            r = root(b)
            grown = extent(chain(r) + moving)
            if grown != extent(chain(r)):  # a wider child: the stack needs more room
                room(k, f"stack of {r!r} with {o!r} on {b!r}", table_pos[r], grown, {r, *moving})
            table_pos.pop(o, None)
            base[o] = b
        elif a.kind == "move":
            if a.to is None:
                raise PlanError(k, f"move of {o!r} has no target cell")
            place = (int(a.to[0]), int(a.to[1]))
            moving = chain(o)
            room(k, repr(o), place, extent(moving), set(moving))
            base[o] = None
            table_pos[o] = place
        else:
            raise PlanError(k, f"unknown action kind {a.kind!r}")
        c = nu * (metric.d(arm, pick) + metric.d(pick, place)) + scene.pick_place_cost
        costs.append(c)
        total += c
        arm = place
        positions.append({oid: where(oid) for oid in objs})
        bases.append(dict(base))
    total += nu * metric.d(arm, scene.home_cell)
    if require_goal:
        for ob in scene.objects:
            g = ob.goal
            if g.on is not None:
                if base[ob.id] != g.on:
                    raise PlanError(
                        None,
                        f"{ob.id!r} should stand on {g.on!r} but "
                        f"{'stands on ' + repr(base[ob.id]) if base[ob.id] else 'is on the table'}",
                    )
                continue
            assert g.at is not None  # a placement is on an object or at a cell
            goal_at = (g.at[0], g.at[1])
            if base[ob.id] is not None or table_pos[ob.id] != goal_at:
                now = f"on {base[ob.id]!r}" if base[ob.id] else f"at {table_pos[ob.id]}"
                raise PlanError(None, f"{ob.id!r} should be at {goal_at} but is {now}")
    return Replay(cost=total, action_costs=costs, positions=positions, bases=bases)


def validate(
    scene: Scene,
    plan,
    stacking: str = "ds",
    paper_metric: bool = False,
    catalogue: Catalogue | None = None,
) -> float:
    """Check a plan (or a list of actions) against the scene; return its cost ``J``."""
    actions = plan.actions if hasattr(plan, "actions") else list(plan)
    return replay(scene, actions, stacking, paper_metric, catalogue).cost
