"""What the stand-in's table looks like, read back from the physics (positions and
contacts, never from the plan), and how it compares with a scene's goal: by class,
position and stacking, object by object (docs/architecture.md, "Drivers").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import pybullet as p

from drivers.base import GoalCheck
from planning.scene import Scene, resolve_positions

Xyz = tuple[float, float, float]


@dataclass
class Arrangement:
    """The physical table: positions (table m: footprint centre x, y and bottom z) and
    which object each one stands on (None: the table; "?" when it touches nothing)."""

    positions: dict[str, Xyz]
    on: dict[str, str | None]

    def riders(self, base: str) -> list[str]:
        """The objects standing on ``base``, directly or on one another."""
        out = []
        for oid in self.on:
            seen: set[str] = set()
            cur = self.on[oid]
            while cur is not None and cur not in seen and cur != base:
                seen.add(cur)
                cur = self.on.get(cur)
            if cur == base and oid != base:
                out.append(oid)
        return out


@dataclass
class ObjectCheck:
    """One goal object's verdict: how far its matched body is from the goal position and
    what that body stands on (``expected_on``: the goal's base)."""

    id: str
    ok: bool
    error: float  # m, horizontal distance from the goal position
    expected_on: str | None
    actual_on: str | None
    message: str


@dataclass
class GoalReport(GoalCheck):
    """The stand-in's goal check, object by object."""

    objects: list[ObjectCheck] = field(default_factory=list)

    @property
    def max_error(self) -> float:
        return max((o.error for o in self.objects), default=0.0)

    @property
    def message(self) -> str:
        bad = [o.message for o in self.objects if not o.ok]
        if not bad:
            return (
                f"all {len(self.objects)} objects at their goals "
                f"(max error {self.max_error * 1000:.1f} mm)"
            )
        return "; ".join(bad)


def read_arrangement(
    client: int,
    bodies: Mapping[str, int],
    table: int,
    poses: Mapping[str, Xyz],
    holding: str | None,
) -> Arrangement:
    """Positions (``poses``, rounded to 10 µm) and support relations from the physics: an
    object stands on the body that pushes it up hardest (contact normal pointing up); the
    held object touching nothing stands on nothing (None), any other such one on "?"."""
    ids = {b: oid for oid, b in bodies.items()}
    positions: dict[str, Xyz] = {}
    on: dict[str, str | None] = {}
    for oid, body in bodies.items():
        x, y, z = poses[oid]
        positions[oid] = (round(x, 5), round(y, 5), round(z, 5))
        push: dict[int, float] = {}
        for c in p.getContactPoints(bodyA=body, physicsClientId=client):
            other, normal_on_b, force = c[2], c[7], c[9]
            if other == body:
                continue
            if normal_on_b[2] > 0.5:  # B is below A, pushing it up
                push[other] = push.get(other, 0.0) + force
        if not push:
            on[oid] = "?" if holding != oid else None
            continue
        best = max(push, key=push.__getitem__)
        on[oid] = ids.get(best) if best != table else None
    return Arrangement(positions, on)


def check_goal(
    arr: Arrangement, scene: Scene, body_cls: Mapping[str, str], tolerance: float
) -> GoalReport:
    """The table ``arr`` (its bodies of classes ``body_cls``) against ``scene``'s goal by
    class, position and stacking, not by id: each goal object is matched to a body of its
    class (nearest pairs first), then needs that body within ``tolerance`` of its goal
    position (stacked objects: their stack's) standing on the body matched to its goal
    base. Two identical forks swapped still count as reached; a missing or extra object
    does not."""
    goal = resolve_positions(scene, "goal")
    goal_xy = {o.id: scene.cell_to_m(goal[o.id]) for o in scene.objects}
    match: dict[str, str] = {}  # goal id -> stand-in object id
    for cls in sorted({o.cls for o in scene.objects}):
        pairs = sorted(
            (math.dist(goal_xy[o.id], arr.positions[b][:2]), o.id, b)
            for o in scene.objects
            if o.cls == cls
            for b in body_cls
            if body_cls[b] == cls
        )
        for _, gid, b in pairs:
            if gid not in match and b not in match.values():
                match[gid] = b
    named = {b: gid for gid, b in match.items()}
    checks = []
    for o in scene.objects:
        mine = match.get(o.id)
        if mine is None:
            msg = f"{o.id}: no {o.cls} on the stand-in is left for it"
            checks.append(ObjectCheck(o.id, False, math.inf, o.goal.on, None, msg))
            continue
        x, y, _ = arr.positions[mine]
        err = math.dist((x, y), goal_xy[o.id])
        below = arr.on[mine]
        got = named.get(below, below) if below is not None else None
        want_below = match.get(o.goal.on) if o.goal.on is not None else None
        ok = err <= tolerance and below == want_below and below != "?"
        if o.goal.on is not None and want_below is None:
            ok = False
        where = f"on {got}" if got else "on the table"
        want = f"on {o.goal.on}" if o.goal.on else "on the table"
        alias = "" if mine == o.id else f" (the stand-in's {mine})"
        msg = f"{o.id}{alias}: {err * 1000:.1f} mm from its goal, {where}"
        if not ok:
            msg += f" (wanted within {tolerance * 1000:.0f} mm, {want})"
        checks.append(ObjectCheck(o.id, ok, err, o.goal.on, got, msg))
    for b in sorted(set(body_cls) - set(match.values())):
        x, y, _ = arr.positions[b]
        msg = f"{b}: a {body_cls[b]} at ({x:.3f}, {y:.3f}) that the goal does not have"
        checks.append(ObjectCheck(b, False, math.inf, None, arr.on[b], msg))
    return GoalReport(ok=all(c.ok for c in checks), objects=checks)
