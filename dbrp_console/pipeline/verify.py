"""The pipeline benchmark's closed loop (docs/architecture.md, "Pipeline benchmark"):
the believed arrangement after a plan's first steps, a single view as table objects,
a second look that must confirm a difference, and a replan's reading less what two
looks could not find. The comparison itself, and the sightings that make a look's own
misses not serious, are the console's (:mod:`dbrp_console.lookcheck`), so that both
loops judge a look alike.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import replace

from dbrp_console.lookcheck import (  # the console's closed loop: the same comparison
    MATCH_RADIUS,
    Difference,
    Sighting,
    TableObject,
    as_misses,
    compare,
    faint_sightings,
    sighting,
    sightings,
)
from planning.plan import Action
from planning.scene import Scene
from planning.validate import replay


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


__all__ = [
    "Difference",
    "Sighting",
    "TableObject",
    "as_misses",
    "believed_after",
    "compare",
    "confirmed",
    "faint_sightings",
    "seen_table",
    "sighting",
    "sightings",
    "without_unseen",
]
