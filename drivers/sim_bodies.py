"""PyBullet bodies for the catalogue's shapes, built from primitives.

Every body's frame sits at the centre of its footprint, halfway up its height (the
centre of mass), so ``bottom = z - height / 2``. Containers (cups, bowls, trays) get a
floor of the class's ``rest`` thickness and walls of :data:`drivers.heights.WALL`, so a
child that fits lands on the floor at ``rest`` and one that does not lies on the rim at
the full height, as ``drivers.heights`` predicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet as p

from drivers.heights import WALL
from planning.catalogue import ObjectClass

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


@dataclass
class Part:
    kind: str  # "box" | "sphere" | "cylinder" | "capsule"
    pos: tuple[float, float, float]
    half: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    orn: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    colour: tuple[float, float, float, float] | None = None  # None: the class colour


def hex_rgba(colour: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    c = colour.lstrip("#")
    if len(c) != 6:
        return (0.5, 0.5, 0.5, alpha)
    return (int(c[0:2], 16) / 255.0, int(c[2:4], 16) / 255.0, int(c[4:6], 16) / 255.0, alpha)


def _shade(rgba, f: float):
    return (min(1.0, rgba[0] * f), min(1.0, rgba[1] * f), min(1.0, rgba[2] * f), rgba[3])


def _ring(rx: float, ry: float, z0: float, z1: float, hz: float, n: int = 12) -> list[Part]:
    """A round wall of ``n`` boxes (outer semi-axes ``rx``, ``ry``) between heights z0..z1
    measured from the body's centre."""
    parts = []
    r_mid = min(rx, ry) - WALL / 2
    seg = 2 * r_mid * math.tan(math.pi / n) * 1.08
    for k in range(n):
        a = 2 * math.pi * k / n
        x, y = (rx - WALL / 2) * math.cos(a), (ry - WALL / 2) * math.sin(a)
        orn = p.getQuaternionFromEuler((0, 0, a))
        parts.append(
            Part("box", (x, y, (z0 + z1) / 2), (WALL / 2, seg / 2, (z1 - z0) / 2), orn=orn)
        )
    return parts


def _square_walls(hx: float, hy: float, z0: float, z1: float) -> list[Part]:
    zc, hz = (z0 + z1) / 2, (z1 - z0) / 2
    return [
        Part("box", (hx - WALL / 2, 0, zc), (WALL / 2, hy, hz)),
        Part("box", (-hx + WALL / 2, 0, zc), (WALL / 2, hy, hz)),
        Part("box", (0, hy - WALL / 2, zc), (hx - WALL, WALL / 2, hz)),
        Part("box", (0, -hy + WALL / 2, zc), (hx - WALL, WALL / 2, hz)),
    ]


def parts_for(cls: ObjectClass, size: tuple[float, float]) -> list[Part]:
    """Primitive parts for a class at a footprint ``size`` (m) and the catalogue height."""
    sx, sy = size
    hx, hy, h = sx / 2, sy / 2, cls.height
    hz = h / 2
    base = hex_rgba(cls.colour)
    shape = cls.shape
    if shape == "box":
        return [Part("box", (0, 0, 0), (hx, hy, hz))]
    if shape == "tray":
        floor = max(cls.rest, 0.004)
        return [
            Part("box", (0, 0, -hz + floor / 2), (hx, hy, floor / 2), colour=_shade(base, 0.8)),
            *_square_walls(hx, hy, -hz + floor, hz),
        ]
    if shape in ("bowl", "cup"):
        floor = max(cls.rest, 0.004)
        inner = max(min(hx, hy) - WALL, 0.005)
        parts = [
            Part(
                "cylinder",
                (0, 0, -hz + floor / 2),
                radius=inner + WALL / 2,
                length=floor,
                colour=_shade(base, 0.8),
            )
        ]
        parts += _ring(
            hx if shape == "bowl" else hx * 0.85,
            hy if shape == "bowl" else hy * 0.85,
            -hz + floor,
            hz,
            hz,
        )
        if shape == "cup" and cls.name == "mug":
            parts.append(Part("box", (hx * 0.92, 0, 0.1 * h), (hx * 0.08, 0.008, 0.3 * h)))
        return parts
    if shape == "sphere":
        r = min(hx, hy)
        foot = Part(
            "cylinder", (0, 0, -hz + 0.004), radius=0.45 * r, length=0.008, colour=_shade(base, 0.7)
        )
        if h > 2 * r + 1e-6:  # pear: a smaller sphere on top of a larger one
            r2 = 0.7 * r
            return [
                Part("sphere", (0, 0, -hz + r), radius=r),
                Part("sphere", (0, 0, hz - r2), radius=r2),
                foot,
                Part(
                    "cylinder",
                    (0, 0, hz - 0.004),
                    radius=0.004,
                    length=0.01,
                    colour=(0.35, 0.25, 0.1, 1),
                ),
            ]
        return [Part("sphere", (0, 0, -hz + r), radius=min(r, hz)), foot]
    if shape == "capsule":
        r = min(min(hx, hy), hz)
        along_y = sy >= sx
        length = max((sy if along_y else sx) - 2 * r, 0.001)
        orn = p.getQuaternionFromEuler((math.pi / 2, 0, 0) if along_y else (0, math.pi / 2, 0))
        return [
            Part("capsule", (0, 0, -hz + r), radius=r, length=length, orn=orn),
            Part(
                "box",
                (0, 0, -hz + 0.003),
                (0.4 * r if along_y else length / 2, length / 2 if along_y else 0.4 * r, 0.003),
                colour=_shade(base, 0.8),
            ),
        ]
    if shape == "utensil":
        along_y = sy >= sx
        long_h, short_h = (hy, hx) if along_y else (hx, hy)
        t = min(hz, 0.006)
        head_len = 0.35 * long_h * 2
        handle_len = 2 * long_h - head_len

        def box(c_long, half_long, half_short):
            if along_y:
                return Part("box", (0, c_long, -hz + t), (half_short, half_long, t))
            return Part("box", (c_long, 0, -hz + t), (half_long, half_short, t))

        return [
            box(-long_h + handle_len / 2, handle_len / 2, 0.35 * short_h),
            box(long_h - head_len / 2, head_len / 2, short_h),
        ]
    return [Part("box", (0, 0, 0), (hx, hy, hz))]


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
) -> int:
    """A dynamic compound body for ``cls`` with its frame at ``centre`` (table metres).
    The first part is the base link (offset inside its shape frame), the others are
    fixed links, so each part keeps its own colour."""
    parts = parts_for(cls, size)
    base = hex_rgba(cls.colour)
    col_ids, vis_ids = [], []
    for k, part in enumerate(parts):
        args = _shape_args(part)
        vis = dict(args)
        if "height" in vis:
            vis["length"] = vis.pop("height")
        frame_c, frame_v = {}, {}
        if k == 0:
            frame_c = {"collisionFramePosition": part.pos, "collisionFrameOrientation": part.orn}
            frame_v = {"visualFramePosition": part.pos, "visualFrameOrientation": part.orn}
        col_ids.append(p.createCollisionShape(**args, **frame_c, physicsClientId=client))
        vis_ids.append(
            p.createVisualShape(
                **vis, **frame_v, rgbaColor=part.colour or base, physicsClientId=client
            )
        )
    m = MASS.get(cls.shape, 0.2) if mass is None else mass
    n = len(parts)
    body = p.createMultiBody(
        baseMass=m / n,
        baseCollisionShapeIndex=col_ids[0],
        baseVisualShapeIndex=vis_ids[0],
        basePosition=centre,
        baseInertialFramePosition=(0, 0, 0),
        linkMasses=[m / n] * (n - 1),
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
