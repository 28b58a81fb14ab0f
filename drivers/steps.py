"""Plan actions to driver steps: where to pick, how high to grasp, where and how high
to place, how high to travel. Heights come from the catalogue (see ``heights``)."""

from __future__ import annotations

from dataclasses import replace

from drivers.base import Step
from drivers.heights import bottoms, size_m, support_height, tops
from planning.catalogue import Catalogue, default_catalogue
from planning.plan import Action
from planning.scene import Scene, resolve_positions
from planning.validate import replay

GRASP_FRACTION = 0.5  # grasp an object halfway up its side
CLEARANCE = 0.03  # m between the carried stack's bottom and the tallest thing below it


def _above(bases: dict[str, str | None], oid: str) -> tuple[str, ...]:
    """Objects standing on ``oid``, bottom to top."""
    out: list[str] = []
    cur = oid
    while True:
        nxt = next((k for k, b in bases.items() if b == cur), None)
        if nxt is None:
            return tuple(out)
        out.append(nxt)
        cur = nxt


def plan_to_steps(
    scene: Scene,
    actions: list[Action],
    catalogue: Catalogue | None = None,
    speed: float = 0.2,
    approach_speed: float = 0.05,
    clearance: float = CLEARANCE,
) -> list[Step]:
    """One :class:`Step` per action. The plan is replayed (``planning.validate.replay``,
    goal not required) so a rule-breaking plan raises ``PlanError`` naming the action."""
    cat = catalogue or default_catalogue()
    rep = replay(scene, list(actions), catalogue=cat, require_goal=False)
    start = resolve_positions(scene, "start")
    positions = {o: start[o] for o in scene.ids}
    bases: dict[str, str | None] = {o.id: o.start.on for o in scene.objects}
    steps: list[Step] = []
    for k, a in enumerate(actions):
        bottom = bottoms(scene, bases, cat)
        top = tops(scene, bases, cat)
        carried = _above(bases, a.object)
        moving = {a.object, *carried}
        cls = cat.get(scene.obj(a.object).cls)
        pick_base_z = bottom[a.object]
        pick_z = pick_base_z + GRASP_FRACTION * cls.height
        if a.kind == "stack":
            assert a.on is not None  # a stack always has its base
            place_cell = positions[a.on]
            place_z = bottom[a.on] + support_height(
                cat, size_m(scene, a.object), scene.obj(a.on).cls, size_m(scene, a.on)
            )
        else:
            assert a.to is not None  # a move always has its cell
            place_cell = a.to
            place_z = 0.0
        others = [t for o, t in top.items() if o not in moving]
        tallest = max([0.0, place_z, *others])
        travel_z = tallest + clearance + (pick_z - pick_base_z)
        steps.append(
            Step(
                index=k,
                object=a.object,
                kind=a.kind,
                pick=scene.cell_to_m(positions[a.object]),
                place=scene.cell_to_m(place_cell),
                pick_z=round(pick_z, 6),
                place_z=round(place_z, 6),
                travel_z=round(travel_z, 6),
                carried=carried,
                on=a.on,
                speed=speed,
                description=a.describe(scene),
                pick_base_z=round(pick_base_z, 6),
                grip_width=min(size_m(scene, a.object)),
                approach_speed=approach_speed,
            )
        )
        positions = dict(rep.positions[k])
        bases = dict(rep.bases[k])
    return steps


def shift_step(
    scene: Scene,
    actions: list[Action],
    oid: str,
    pick: tuple[float, float],
    shift: tuple[float, float],
    index: int,
    speed: float = 0.2,
) -> Step:
    """The pick-and-place that moves ``oid`` (with what stands on it) by ``shift`` (m)
    once ``actions`` have run: gripped at ``pick``, set down at ``pick + shift``, at the
    heights of a move to the cell where it stands (a gripper that keeps its grip's
    offset moves the object by exactly ``shift``; the settle pass,
    docs/architecture.md, "Settling to the target image")."""
    if actions:
        cell = replay(scene, list(actions), require_goal=False).positions[-1][oid]
    else:
        cell = resolve_positions(scene, "start")[oid]
    step = plan_to_steps(scene, [*actions, Action("move", oid, to=cell)], speed=speed)[-1]
    place = (pick[0] + shift[0], pick[1] + shift[1])
    return replace(
        step,
        index=index,
        pick=(float(pick[0]), float(pick[1])),
        place=(float(place[0]), float(place[1])),
        description=f"settle {oid} by ({shift[0] * 100:+.1f}, {shift[1] * 100:+.1f}) cm",
    )
