"""PyBullet bodies for the catalogue's classes, built from primitives.

Every body's frame sits at the centre of its footprint, halfway up its height (the
centre of mass), so ``bottom = z - height / 2``; every part stays inside the footprint.
Containers (cups, bowls, trays, pots) get a floor of the class's ``rest`` thickness and
walls of :data:`drivers.heights.WALL`, so a child that fits lands on the floor at
``rest`` and one that does not lies on the rim at the full height, as
``drivers.heights`` predicts.

The shapes tell the classes apart from a camera straight above (docs/architecture.md,
"Vision data"): fork tines, a spoon's oval bowl, a knife's pointed blade and dark
handle; a pear's narrower, leaning top; a curved banana; a mug's handle; a paper cup's
lip; a bowl's sloping inside; a square woven basket with handle lugs, a round pot with
dark handles, a box with a lid edge. Parts marked ``collide=False`` are visual only
(handles and lids that would otherwise change how children rest).

This module turns parts into a PyBullet body (masses, shapes, colours); the parts come
from ``drivers.sim_shapes`` (per class), ``drivers.sim_items`` (utensils, fruit) and
``drivers.sim_parts`` (primitives, walls).
"""

from __future__ import annotations

import math

import pybullet as p

from drivers.sim_parts import Part, Rgba, hex_rgba  # re-exported
from drivers.sim_shapes import inner_half, parts_for  # re-exported
from planning.catalogue import ObjectClass

__all__ = ["FRICTION", "MASS", "Part", "Rgba", "create_body", "hex_rgba", "inner_half", "parts_for"]

MASS = {
    "utensil": 0.05,
    "sphere": 0.15,
    "capsule": 0.12,
    "cup": 0.12,
    "bowl": 0.25,
    "tray": 0.4,
    "box": 0.5,
}
FRICTION = 1.0
# m: the collision shapes stop this far inside the footprint on every side (the looks do
# not): two objects the plan puts flush against each other then really stand apart,
# instead of touching within the physics' contact margin, so one lowered next to the
# other does not catch on its rim or handle and tip over
COLLISION_INSET = 0.002


def _shade(rgba: Rgba, f: float) -> Rgba:
    return (min(1.0, rgba[0] * f), min(1.0, rgba[1] * f), min(1.0, rgba[2] * f), rgba[3])


def _volume(part: Part) -> float:
    if part.kind == "box":
        return 8 * part.half[0] * part.half[1] * part.half[2]
    if part.kind == "sphere":
        return 4 / 3 * math.pi * part.radius**3
    if part.kind == "cylinder":
        return math.pi * part.radius**2 * part.length
    return math.pi * part.radius**2 * (part.length + 4 / 3 * part.radius)


def _masses(parts: list[Part], total: float, balance: bool) -> list[float]:
    """Mass per part, by volume (visual-only parts weigh next to nothing). With
    ``balance`` the two halves along the long axis are weighted so that the centre of
    mass is the footprint centre: a utensil across a rim balances where the plan puts
    it (a real one is held at its balance point, too)."""
    solid = [q.collide or k == 0 for k, q in enumerate(parts)]
    vol = [_volume(q) if s else 0.0 for q, s in zip(parts, solid, strict=True)]
    out = [total * v / sum(vol) if s else 1e-4 for v, s in zip(vol, solid, strict=True)]
    if not balance:
        return out
    xs = [abs(q.pos[0]) for q in parts]
    axis = 0 if max(xs) > max(abs(q.pos[1]) for q in parts) else 1
    neg = [k for k, q in enumerate(parts) if solid[k] and q.pos[axis] < 0]
    pos = [k for k, q in enumerate(parts) if solid[k] and q.pos[axis] >= 0]
    mn, mp = sum(out[k] for k in neg), sum(out[k] for k in pos)
    if not neg or not pos or mn <= 0 or mp <= 0:
        return out
    cn = sum(out[k] * parts[k].pos[axis] for k in neg) / mn
    cp = sum(out[k] * parts[k].pos[axis] for k in pos) / mp
    if cp - cn <= 1e-9:
        return out
    alpha = cp / (cp - cn)  # share of the mass on the negative side
    for k in neg:
        out[k] *= alpha * total / mn
    for k in pos:
        out[k] *= (1 - alpha) * total / mp
    return out


def _shape_args(part: Part) -> dict:
    if part.kind == "box":
        return {"shapeType": p.GEOM_BOX, "halfExtents": part.half}
    if part.kind == "sphere":
        return {"shapeType": p.GEOM_SPHERE, "radius": part.radius}
    if part.kind == "cylinder":
        return {"shapeType": p.GEOM_CYLINDER, "radius": part.radius, "height": part.length}
    return {"shapeType": p.GEOM_CAPSULE, "radius": part.radius, "height": part.length}


def create_body(
    client: int,
    cls: ObjectClass,
    size: tuple[float, float],
    centre: tuple[float, float, float],
    mass: float | None = None,
    yaw: float = 0.0,
    colour: Rgba | None = None,
) -> int:
    """A dynamic compound body for ``cls`` with its frame at ``centre`` (table metres),
    turned by ``yaw`` (radians) about ``z``, in ``colour`` (default: the class colour).
    ``size`` is the footprint before the turn. The first part is the base link (offset
    inside its shape frame), the others are fixed links, so each part keeps its own
    colour. Collision shapes are those of the footprint less :data:`COLLISION_INSET`."""
    parts = parts_for(cls, size)
    inner = parts_for(cls, (size[0] - 2 * COLLISION_INSET, size[1] - 2 * COLLISION_INSET))
    if [q.kind for q in inner] != [q.kind for q in parts]:
        inner = parts
    base = colour or hex_rgba(cls.colour)
    col_ids, vis_ids = [], []
    for k, (part, solid) in enumerate(zip(parts, inner, strict=True)):
        vis = _shape_args(part)
        if "height" in vis:
            vis["length"] = vis.pop("height")
        frame_v = {}
        if k == 0:
            frame_c = {"collisionFramePosition": solid.pos, "collisionFrameOrientation": solid.orn}
            frame_v = {"visualFramePosition": part.pos, "visualFrameOrientation": part.orn}
        else:  # a link sits at the visual part's frame: the solid one relative to it
            inv = p.invertTransform(part.pos, part.orn)
            at, turn = p.multiplyTransforms(inv[0], inv[1], solid.pos, solid.orn)
            frame_c = {"collisionFramePosition": at, "collisionFrameOrientation": turn}
        if part.collide or k == 0:
            col_ids.append(
                p.createCollisionShape(**_shape_args(solid), **frame_c, physicsClientId=client)
            )
        else:
            col_ids.append(-1)
        rgba = part.colour or _shade(base, part.shade)
        vis_ids.append(
            p.createVisualShape(**vis, **frame_v, rgbaColor=rgba, physicsClientId=client)
        )
    m = MASS.get(cls.shape, 0.2) if mass is None else mass
    n = len(parts)
    masses = _masses(parts, m, balance=cls.shape == "utensil")
    body = p.createMultiBody(
        baseMass=masses[0],
        baseCollisionShapeIndex=col_ids[0],
        baseVisualShapeIndex=vis_ids[0],
        basePosition=centre,
        baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)),
        baseInertialFramePosition=(0, 0, 0),
        linkMasses=masses[1:],
        linkCollisionShapeIndices=col_ids[1:],
        linkVisualShapeIndices=vis_ids[1:],
        linkPositions=[q.pos for q in parts[1:]],
        linkOrientations=[q.orn for q in parts[1:]],
        linkInertialFramePositions=[(0, 0, 0)] * (n - 1),
        linkInertialFrameOrientations=[(0, 0, 0, 1)] * (n - 1),
        linkParentIndices=[0] * (n - 1),
        linkJointTypes=[p.JOINT_FIXED] * (n - 1),
        linkJointAxis=[(0, 0, 0)] * (n - 1),
        physicsClientId=client,
    )
    for link in range(-1, n - 1):
        p.changeDynamics(
            body,
            link,
            lateralFriction=FRICTION,
            rollingFriction=0.002,
            spinningFriction=0.002,
            restitution=0.0,
            physicsClientId=client,
        )
    return body
