"""Independent plan replay: every rule checked again, the cost recomputed.

Deliberately shares no transition code with the planners (only the scene
model, the catalogue and the metric), so a planner bug cannot hide behind the
same bug in its checker.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from planning.catalogue import Catalogue, default_catalogue
from planning.cost import make_metric, normaliser
from planning.interchange import Assignment, reached_assignment, relabel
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


@dataclass(frozen=True)
class PlanWarning:
    """A wasted action in a valid plan: ``step`` is its 0-based index."""

    step: int
    message: str

    def __str__(self) -> str:
        return f"action {self.step + 1}: {self.message}"


@dataclass
class Replay:
    cost: float
    action_costs: list[float]
    positions: list[dict[str, tuple[int, int]]]  # after each action
    bases: list[dict[str, str | None]]
    noops: list[int] = field(default_factory=list)  # actions that leave their object as it was
    warnings: list[PlanWarning] = field(default_factory=list)  # filled by check_waste
    # with interchangeable groups: the assignment the plan ends in (slot -> object)
    assignment: Assignment | None = None


def replay(
    scene: Scene,
    actions: list[Action],
    stacking: str = "ds",
    paper_metric: bool = False,
    catalogue: Catalogue | None = None,
    require_goal: bool = True,
    check_waste: bool = False,
) -> Replay:
    """Replay ``actions`` from the scene's start; raise :class:`PlanError` at the first fault.
    With ``check_waste``, ``warnings`` lists the wasted actions (:func:`wasted_actions`)."""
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
        """Footprint of a stack: the widest of its members on each axis, in the model's
        cells (:meth:`planning.scene.Scene.model_size`)."""
        sizes = [scene.model_size(objs[m]) for m in members]
        return (max(z[0] for z in sizes), max(z[1] for z in sizes))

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
    noops: list[int] = []
    for k, a in enumerate(actions):
        if a.object not in objs:
            raise PlanError(k, f"unknown object {a.object!r}")
        o = a.object
        if stacking in ("ss", "ns") and top(o) is not None:
            raise PlanError(k, f"{o!r} carries {top(o)!r} and static stacking forbids moving it")
        pick = where(o)
        before = (base[o], pick)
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
        if (base[o], where(o)) == before:
            noops.append(k)
        positions.append({oid: where(oid) for oid in objs})
        bases.append(dict(base))
    total += nu * metric.d(arm, scene.home_cell)
    reached: Assignment | None = None
    if require_goal:
        goal_scene = scene
        if scene.interchangeable:
            reached = reached_assignment(scene, base, table_pos)
            # none reached: report against the goal as written, object by object
            goal_scene = relabel(scene, reached) if reached is not None else scene
        try:
            _check_goal(goal_scene, base, table_pos)
        except PlanError as exc:
            if scene.interchangeable:
                raise PlanError(
                    None, f"{exc.reason} (nor is any assignment of the interchangeable groups met)"
                ) from None
            raise
    rep = Replay(
        cost=total,
        action_costs=costs,
        positions=positions,
        bases=bases,
        noops=noops,
        assignment=reached,
    )
    if check_waste:
        rep.warnings = wasted_actions(scene, actions, rep, stacking, paper_metric, catalogue)
    return rep


def _check_goal(
    scene: Scene, base: dict[str, str | None], table_pos: dict[str, tuple[int, int]]
) -> None:
    """Raise :class:`PlanError` (at the end of the plan) for the first object off its goal."""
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

            def where(cell: tuple[int, int]) -> str:  # metres, as every other message
                x, y = scene.cell_to_m(cell)
                return f"({x:.2f}, {y:.2f}) m (cell {cell[0]}, {cell[1]})"

            now = f"on {base[ob.id]!r}" if base[ob.id] else f"at {where(table_pos[ob.id])}"
            raise PlanError(None, f"{ob.id!r} should be at {where(goal_at)} but is {now}")


def wasted_actions(
    scene: Scene,
    actions: list[Action],
    rep: Replay,
    stacking: str = "ds",
    paper_metric: bool = False,
    catalogue: Catalogue | None = None,
) -> list[PlanWarning]:
    """Actions a valid plan does not need (warnings, not errors):

    - a *no-op*: the object ends on the base and cell where it already stood;
    - a *mergeable move*: the object's next action comes with no action in between
      touching its stack (picking it or anything under or over it, or stacking onto
      it), and the plan without the earlier action is still valid and costs no more,
      so nothing in between depended on the intermediate place.

    ``rep`` is the plan's own replay; each merge candidate is checked by a replay of the
    plan without it, so a warning is never wrong."""
    out = [
        PlanWarning(k, f"no-op: {actions[k].object!r} is put back where it already stands")
        for k in rep.noops
    ]
    bases_at = [{o.id: o.start.on for o in scene.objects}] + rep.bases  # before action t

    def root_at(t: int, oid: str) -> str:
        b = bases_at[t]
        under = b[oid]
        while under is not None:
            oid, under = under, b[under]
        return oid

    noops = set(rep.noops)
    for k, a in enumerate(actions):
        if k in noops:
            continue
        # the object's next real action (a no-op in between is reported on its own)
        nxt = next(
            (
                t
                for t in range(k + 1, len(actions))
                if actions[t].object == a.object and t not in noops
            ),
            None,
        )
        if nxt is None:
            continue
        touched = False
        for t in range(k + 1, nxt):  # same root before action t: the same stack
            mine = root_at(t, a.object)
            b = actions[t]
            if root_at(t, b.object) == mine or (b.on is not None and root_at(t, b.on) == mine):
                touched = True
                break
        if touched:
            continue
        rest = actions[:k] + actions[k + 1 :]
        try:
            without = replay(scene, rest, stacking, paper_metric, catalogue).cost
        except PlanError:
            continue
        if without <= rep.cost + 1e-9:
            out.append(
                PlanWarning(
                    k,
                    f"wasted: {a.object!r} moves again at action {nxt + 1} with nothing in "
                    f"between depending on this place; without it the plan costs "
                    f"{rep.cost - without:.6f} less",
                )
            )
    return sorted(out, key=lambda w: w.step)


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
