"""The closed loop's comparison: the table the camera sees against the arrangement the
session believes is there (docs/architecture.md, "Closed loop").

Plain data in, plain data out. Objects are matched within their class by position
(Hungarian, ``scipy.optimize.linear_sum_assignment``); a seen object of another class at
a believed object's place is a class difference; matched objects are compared by where
their stack stands and by what they stand on. A look's misses of objects it saw there
before are not serious (:func:`as_misses`). The console's executor and the pipeline
benchmark (``dbrp_console/pipeline/verify.py``, which adds its second look) both use it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from dbrp_console.wording import article
from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Placement, Scene, resolve_positions

POSITION_TOLERANCE = 0.015  # m: perception's own error stays well inside this
MATCH_RADIUS = 0.06  # m: further apart than this, two objects are not the same one
KINDS = ("missing", "unexpected", "class", "moved", "stacking")
CLASS_RATIO = 0.5  # a seen class scored this share of the best still counts as that class


@dataclass(frozen=True)
class TableObject:
    """One object on the table: class, where its stack stands (m), what it stands on
    (another id in the same list, or None) and its footprint (m)."""

    id: str
    cls: str
    xy: tuple[float, float]
    on: str | None = None
    size: tuple[float, float] = (0.0, 0.0)
    scores: dict[str, float] | None = None  # a detector's class scores, where it gave them
    # a believed object whose class the operator corrected: the class(es) the capture's
    # detector gave it, by which a look (the same detector) still knows it
    also: frozenset[str] = frozenset()

    def could_be(self, cls: str) -> bool:
        """Its class, or one its detector scored at least half as high (a spoon the look
        calls a fork at 0.49 against 0.46 is still the spoon the plan put there)."""
        if cls == self.cls:
            return True
        if not self.scores:
            return False
        return self.scores.get(cls, 0.0) >= CLASS_RATIO * max(self.scores.values())


def known_as(believed: TableObject, seen: TableObject) -> bool:
    """Whether ``seen`` may be ``believed`` by class: the look could call it the believed
    class (:meth:`TableObject.could_be`), or the operator corrected the believed object's
    class and the look's class, or any class it scored, is the corrected one or the one
    the detector gave at capture (a pear the detector called an apple is still called
    an apple by the look; the correction must not make it a stranger)."""
    if seen.could_be(believed.cls):
        return True
    if not believed.also:
        return False
    names = {believed.cls, *believed.also}
    return seen.cls in names or bool(names & set(seen.scores or ()))


@dataclass(frozen=True)
class Difference:
    """One way the seen table differs from the believed one; ``believed`` / ``seen``
    name the objects involved (None where there is none)."""

    kind: str
    message: str
    believed: str | None = None
    seen: str | None = None
    serious: bool = True  # False: a class read otherwise within one stacking group, or a
    # miss of an object sighted at that place before (:func:`as_misses`)
    cls: str | None = None  # an unexpected object's class, and where it is seen (m)
    at: tuple[float, float] | None = None


def believed_table(
    scene: Scene, also: Mapping[str, AbstractSet[str]] | None = None
) -> list[TableObject]:
    """A scene's start arrangement as table objects; ``also``: per id, the classes the
    capture's detector gave an object whose class the operator corrected."""
    cells = resolve_positions(scene, "start")
    res = scene.resolution
    also = also or {}
    return [
        TableObject(
            o.id,
            o.cls,
            scene.cell_to_m(cells[o.id]),
            o.start.on,
            (o.size[0] * res, o.size[1] * res),
            also=frozenset(also.get(o.id, ())) - {o.cls},
        )
        for o in scene.objects
    ]


def match_objects(
    a: list[TableObject], b: list[TableObject], same_class: bool, radius: float
) -> list[tuple[int, int]]:
    """Index pairs ``(i, j)`` of ``a`` and ``b`` matched by position (Hungarian), no pair
    further apart than ``radius`` m; with ``same_class`` only where ``b[j]`` may be
    ``a[i]`` by class (:func:`known_as`)."""
    if not a or not b:
        return []
    big = 1e6
    cost = np.full((len(a), len(b)), big)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            if same_class and not known_as(x, y):
                continue
            d = math.dist(x.xy, y.xy)
            if d <= radius:
                cost[i, j] = d
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if cost[i, j] < big]


def at_m(xy: tuple[float, float]) -> str:
    """A table point as the differences name it, ``(x, y)`` in metres."""
    return f"({xy[0]:.3f}, {xy[1]:.3f})"


def compare(
    seen: list[TableObject],
    believed: list[TableObject],
    tolerance: float = POSITION_TOLERANCE,
    radius: float = MATCH_RADIUS,
    catalogue: Catalogue | None = None,
) -> list[Difference]:
    """Every difference between the ``seen`` table and the ``believed`` one; empty when
    they agree (classes, stack positions within ``tolerance`` m, stacking). A class read
    otherwise within one stacking group (an apple seen as a pear where the apple stands)
    is not ``serious``: a robot cannot turn one into the other, the object is where it
    should be and the stacking rules are the same, so it is one of the two readings that
    is wrong, not the table."""
    cat = catalogue or default_catalogue()
    pairs = match_objects(believed, seen, True, radius)
    left_b = [i for i in range(len(believed)) if i not in {i for i, _ in pairs}]
    left_s = [j for j in range(len(seen)) if j not in {j for _, j in pairs}]
    out: list[Difference] = []
    # a seen object of another class where a believed one should be
    for bi, sj in match_objects(
        [believed[i] for i in left_b], [seen[j] for j in left_s], False, radius
    ):
        b, s = believed[left_b[bi]], seen[left_s[sj]]
        msg = (
            f"{b.id}: {article(b.cls)} was expected at {at_m(b.xy)}; {article(s.cls)} is seen there"
        )
        out.append(Difference("class", msg, b.id, s.id, serious=not _one_group(cat, b, s)))
    classed_b = {d.believed for d in out}
    classed_s = {d.seen for d in out}
    for i in left_b:
        b = believed[i]
        if b.id not in classed_b:
            msg = f"{b.id}: not seen near {at_m(b.xy)} where it should be"
            out.append(Difference("missing", msg, b.id))
    for j in left_s:
        s = seen[j]
        if s.id not in classed_s:
            msg = f"{article(s.cls)} is seen at {at_m(s.xy)} where nothing should be"
            out.append(Difference("unexpected", msg, None, s.id, cls=s.cls, at=s.xy))
    to_seen = {believed[i].id: seen[j].id for i, j in pairs}
    to_believed = {seen[j].id: believed[i].id for i, j in pairs}
    for i, j in pairs:
        b, s = believed[i], seen[j]
        d = math.dist(b.xy, s.xy)
        if d > tolerance:
            msg = (
                f"{b.id}: seen at {at_m(s.xy)}, {d * 100:.1f} cm from {at_m(b.xy)} "
                "where it should be"
            )
            out.append(Difference("moved", msg, b.id, s.id))
        want = to_seen.get(b.on, "?") if b.on is not None else None
        if s.on != want:
            where = f"on {b.on}" if b.on else "on the table"
            got = f"on {to_believed.get(s.on, s.on)}" if s.on else "on the table"
            out.append(
                Difference("stacking", f"{b.id}: should stand {where}, is seen {got}", b.id, s.id)
            )
    return out


def _one_group(cat: Catalogue, a: TableObject, b: TableObject) -> bool:
    """Whether two objects' classes are in one stacking group (False for an unknown one)."""
    try:
        return cat.get(a.cls).group == cat.get(b.cls).group
    except ValueError:
        return False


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
    found: list[Difference],
    believed: list[TableObject],
    sighted: set[Sighting],
    faint: AbstractSet[Sighting] = frozenset(),
) -> list[Difference]:
    """``found`` with every ``missing`` difference made not serious where an earlier look
    saw that object at this very place on this base (a :func:`sightings` entry), or the
    robot has just set it there (the caller adds the sighting of a step reported done):
    nothing has moved it since, so it is this look that misses it. A spoon set beside a
    basket was seen there after one step and missed after the next (pipeline task 18 of
    10 objects, seed 12); the replan then took it for a phantom, dropped it, and the spoon
    never reached its goal. A phantom is never seen by a look, so its miss stays serious;
    an object truly gone elsewhere is seen there (an unexpected object, serious), and the
    read-back shows any that vanished. Sightings are forgotten at a replan from the seen
    table (its objects are new readings).

    ``faint`` holds the objects that the reading behind the plan found only faintly in
    the image of this table (below a look's own threshold), kept there on the other
    image's clear detection: a look cannot be expected to see them either, so missing
    one at that very place is not serious. A fork two-thirds hidden behind a basket's
    wall was read so by a replan, missed by the next look, dropped by the replan after,
    and found when the basket moved, with no replan left (pipeline task 16 of 10
    objects, seed 12). A phantom read so is found out when the robot grips at its place
    (the stand-in and the robot report what they picked)."""
    where = {b.id: sighting(b) for b in believed}
    out = []
    for d in found:
        at = where.get(d.believed) if d.believed is not None else None
        if d.kind == "missing" and at in sighted:
            note = " (seen there before, or just set there by the robot: this look's miss)"
            d = replace(d, serious=False, message=d.message + note)
        elif d.kind == "missing" and at in faint:
            note = " (read there only faintly in this view before: this look's miss)"
            d = replace(d, serious=False, message=d.message + note)
        out.append(d)
    return out


def faint_sightings(
    believed: list[TableObject], scores: dict[str, float], keep: float
) -> set[Sighting]:
    """The believed objects whose detection in the image of this table scored below
    ``keep`` (the reading kept them on the other image's word), at their places; for
    :func:`as_misses`. ``scores``: detection score per believed id in that image."""
    return {sighting(b) for b in believed if scores.get(b.id, 1.0) < keep}


def far_matches(
    seen: list[TableObject], believed: list[TableObject]
) -> dict[str, TableObject] | None:
    """Each believed object's seen counterpart, matched by class (as :func:`known_as`
    allows) and position at any distance (for a replan from the seen table); None when
    the objects differ (a replan cannot say which is which)."""
    if len(seen) != len(believed):
        return None
    pairs = match_objects(believed, seen, True, math.inf)
    if len(pairs) != len(believed):
        return None
    return {believed[i].id: seen[j] for i, j in pairs}


def unmatched(seen: list[TableObject], believed: list[TableObject]) -> str:
    """Which objects a replan cannot pair up, by name: the believed ones with no seen
    counterpart of their class, and the seen ones no believed object accounts for."""
    pairs = match_objects(believed, seen, True, math.inf)
    got_b, got_s = {i for i, _ in pairs}, {j for _, j in pairs}
    lost = [f"{b.id} ({b.cls})" for i, b in enumerate(believed) if i not in got_b]
    extra = [f"{article(s.cls)} at {at_m(s.xy)}" for j, s in enumerate(seen) if j not in got_s]
    parts = []
    if lost:
        parts.append("not seen: " + ", ".join(lost))
    if extra:
        parts.append("seen but not in the plan: " + ", ".join(extra))
    return "; ".join(parts)


def scene_from_seen(
    scene: Scene, seen: list[TableObject], also: Mapping[str, AbstractSet[str]] | None = None
) -> Scene:
    """``scene`` (the believed one) with its start moved to the seen table, goals kept;
    :class:`ValueError` naming the objects that differ when the seen objects are not the
    believed ones. ``also`` as for :func:`believed_table` (corrected classes)."""
    believed = believed_table(scene, also)
    match = far_matches(seen, believed)
    if match is None:
        raise ValueError(
            f"the camera sees other objects than the plan's ({unmatched(seen, believed)}): "
            "correct the scene by hand (capture again)"
        )
    seen_to_id = {s.id: oid for oid, s in match.items()}
    res = scene.resolution
    objs = []
    for o in scene.objects:
        s = match[o.id]
        if s.on is not None:
            start = Placement(on=seen_to_id.get(s.on, s.on))
        else:
            start = Placement(at=(int(round(s.xy[0] / res)), int(round(s.xy[1] / res))))
        objs.append(replace(o, start=start))
    return replace(scene, objects=tuple(objs))
