"""The closed loop's check: the table the camera sees against the arrangement the
executor believes is there (docs/architecture.md, "Pipeline benchmark").

:func:`compare` is plain data in, plain data out, so that both the benchmark and the
console's executor call it after a step: objects are matched within their class by
position (Hungarian, ``scipy.optimize.linear_sum_assignment``), a seen object of another
class at a believed object's place is a class difference, and matched objects are
compared by where their stack stands and by what they stand on.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

from dbrp_console.lookcheck import (  # the console's closed loop: the same objects and matching
    MATCH_RADIUS,
    POSITION_TOLERANCE,
    TableObject,
    at_m,
    match_objects,
)
from planning.plan import Action
from planning.scene import Scene
from planning.validate import replay


@dataclass(frozen=True)
class Difference:
    """One way the seen table differs from the believed one; ``believed`` / ``seen``
    name the objects involved (None where there is none)."""

    kind: str
    message: str
    believed: str | None = None
    seen: str | None = None
    serious: bool = True  # False: a class read differently within one stacking group
    cls: str | None = None  # an unexpected object's class, and where it is seen (m)
    at: tuple[float, float] | None = None


def believed_after(scene: Scene, actions: Iterable[Action], done: int) -> list[TableObject]:
    """The arrangement the plan's first ``done`` actions leave, from ``scene``'s start."""
    acts = list(actions)[:done]
    rep = replay(scene, acts, require_goal=False) if acts else None
    if rep is None:
        from planning.scene import resolve_positions

        cells = resolve_positions(scene, "start")
        bases = {o.id: o.start.on for o in scene.objects}
    else:
        cells, bases = rep.positions[-1], rep.bases[-1]
    res = scene.resolution
    return [
        TableObject(
            o.id,
            o.cls,
            scene.cell_to_m(cells[o.id]),
            bases[o.id],
            (o.size[0] * res, o.size[1] * res),
        )
        for o in scene.objects
    ]


def seen_table(seen) -> list[TableObject]:
    """Single-view objects (``eyes.SeenObject``) as :class:`TableObject`: a stacked
    object stands where its stack's bottom does."""
    return [TableObject(s.id, s.cls, tuple(s.scene_xy), s.on, tuple(s.size)) for s in seen]


def compare(
    perceived: list[TableObject],
    believed: list[TableObject],
    tolerance: float = POSITION_TOLERANCE,
    radius: float = MATCH_RADIUS,
    catalogue=None,
) -> list[Difference]:
    """Every difference between the ``perceived`` table and the ``believed`` one; empty
    when they agree (classes, stack positions within ``tolerance`` m, stacking). A
    class read differently within one stacking group (an apple seen as a pear where the
    apple stands) is not ``serious``: a robot cannot turn one into the other, the object
    is where it should be and the stacking rules are the same, so it is one of the two
    readings that is wrong, not the table."""
    from planning.catalogue import default_catalogue

    cat = catalogue or default_catalogue()
    pairs = match_objects(believed, perceived, True, radius)
    left_b = [i for i in range(len(believed)) if i not in {i for i, _ in pairs}]
    left_s = [j for j in range(len(perceived)) if j not in {j for _, j in pairs}]
    out: list[Difference] = []
    # a seen object of another class where a believed one should be
    for bi, sj in match_objects(
        [believed[i] for i in left_b], [perceived[j] for j in left_s], False, radius
    ):
        b, s = believed[left_b[bi]], perceived[left_s[sj]]
        try:
            same = cat.get(b.cls).group == cat.get(s.cls).group
        except ValueError:
            same = False
        out.append(
            Difference(
                "class",
                f"{b.id}: a {b.cls} was expected at {at_m(b.xy)}; a {s.cls} is seen there",
                b.id,
                s.id,
                serious=not same,
            )
        )
    classed_b = {d.believed for d in out}
    classed_s = {d.seen for d in out}
    for i in left_b:
        b = believed[i]
        if b.id not in classed_b:
            out.append(
                Difference(
                    "missing", f"{b.id}: not seen near {at_m(b.xy)} where it should be", b.id
                )
            )
    for j in left_s:
        s = perceived[j]
        if s.id not in classed_s:
            out.append(
                Difference(
                    "unexpected",
                    f"a {s.cls} is seen at {at_m(s.xy)} where nothing should be",
                    None,
                    s.id,
                    cls=s.cls,
                    at=s.xy,
                )
            )
    to_seen = {believed[i].id: perceived[j].id for i, j in pairs}
    for i, j in pairs:
        b, s = believed[i], perceived[j]
        d = math.dist(b.xy, s.xy)
        if d > tolerance:
            out.append(
                Difference(
                    "moved",
                    f"{b.id}: seen at {at_m(s.xy)}, {d * 100:.1f} cm from where it should be "
                    f"{at_m(b.xy)}",
                    b.id,
                    s.id,
                )
            )
        want = to_seen.get(b.on, "?") if b.on is not None else None
        if s.on != want:
            where = f"on {b.on}" if b.on else "on the table"
            seen_on = next((believed[k].id for k, m in pairs if perceived[m].id == s.on), s.on)
            got = f"on {seen_on}" if s.on else "on the table"
            out.append(
                Difference("stacking", f"{b.id}: should stand {where}, is seen {got}", b.id, s.id)
            )
    return out


Sighting = tuple[str, tuple[float, float], str | None]


def sighting(b: TableObject) -> Sighting:
    """A believed object at its believed place: id, stack position (mm), base."""
    return (b.id, (round(b.xy[0], 3), round(b.xy[1], 3)), b.on)


def sightings(believed: list[TableObject], found: list[Difference]) -> set[Sighting]:
    """The believed objects that a look found where the plan put them: those that no
    difference of the look names."""
    named = {d.believed for d in found if d.believed is not None}
    return {sighting(b) for b in believed if b.id not in named}


def as_misses(
    found: list[Difference], believed: list[TableObject], sighted: set[Sighting]
) -> list[Difference]:
    """``found`` with every ``missing`` difference made not serious where an earlier look
    saw that object at this very place on this base (a :func:`sightings` entry): nothing
    has moved it since, so it is this look that misses it. A spoon set beside a basket
    was seen there after one step and missed after the next (pipeline task 18 of 10
    objects, seed 12); the replan then took it for a phantom, dropped it, and the spoon
    never reached its goal. The benchmark also counts the object of a step the robot
    reports done as sighted at its new place (the robot held it and let go there). A
    phantom is never seen by a look, so its miss stays serious; an object truly gone
    elsewhere is seen there (an unexpected object, serious), and the read-back shows
    any that vanished."""
    where = {b.id: sighting(b) for b in believed}
    out = []
    for d in found:
        if d.kind == "missing" and d.believed is not None and where.get(d.believed) in sighted:
            note = " (seen there before, or just set there by the robot: this look's miss)"
            d = replace(d, serious=False, message=d.message + note)
        out.append(d)
    return out


def confirmed(
    first: list[Difference], second: list[Difference], radius: float = MATCH_RADIUS
) -> list[Difference]:
    """The differences of a first look that a second look finds again: the same kind
    for the same believed object, or an unexpected object of the same class within
    ``radius`` of the first. A single view misses a thin fork beside a pot now and then;
    stopping (or replanning from a reading as unsure) on that alone stops runs whose
    table is as planned (docs/architecture.md, "Pipeline benchmark")."""
    again = {(d.kind, d.believed) for d in second if d.kind != "unexpected"}
    extra = [d for d in second if d.kind == "unexpected"]
    out = []
    for d in first:
        if d.kind != "unexpected":
            if (d.kind, d.believed) in again:
                out.append(d)
        elif any(
            e.cls == d.cls
            and d.at is not None
            and e.at is not None
            and math.dist(d.at, e.at) <= radius
            for e in extra
        ):
            out.append(d)
    return out


def without_unseen(
    perceived, missing: list[Difference], believed: list[TableObject], radius: float = MATCH_RADIUS
):
    """A replan's perception (``vision.perceived.PerceivedScene``) less the objects that
    two looks in a row could not find where the plan put them (confirmed ``missing``
    differences): the nearest object of that class within ``radius`` of the believed
    place in the current image, when nothing stands on it. Without this a phantom that
    the detector saw in both images of the pair (a spoon in a bowl) comes back with the
    target image at every replan, and the closed loop stops on it again."""
    gone = {d.believed for d in missing if d.kind == "missing"}
    bases = {o.view(w).on for o in perceived.objects for w in ("initial", "target")}
    drop: list = []
    for b in (b for b in believed if b.id in gone):
        near = [
            o
            for o in perceived.objects
            if o.cls == b.cls
            and o not in drop
            and o.id not in bases
            and math.dist(o.initial.scene_xy, b.xy) <= radius
        ]
        if near:
            drop.append(min(near, key=lambda o: math.dist(o.initial.scene_xy, b.xy)))
    if not drop:
        return perceived
    return replace(
        perceived,
        objects=[o for o in perceived.objects if o not in drop],
        dropped=[*perceived.dropped, *[("initial", o.cls, o.initial.score) for o in drop]],
    )
