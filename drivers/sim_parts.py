"""The primitive parts a stand-in body is built from (boxes, spheres, cylinders, capsules
in the body's frame), the fixed colours of stems, leaves and steel, and the walls that
containers share (a round ring of boxes, four square walls). See ``drivers.sim_bodies``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet as p

from drivers.heights import WALL

Rgba = tuple[float, float, float, float]
STEM = (0.35, 0.25, 0.1, 1.0)
LEAF = (0.25, 0.55, 0.2, 1.0)
STEEL = (0.78, 0.78, 0.82, 1.0)


@dataclass
class Part:
    kind: str  # "box" | "sphere" | "cylinder" | "capsule"
    pos: tuple[float, float, float]
    half: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    orn: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    colour: Rgba | None = None  # a fixed colour; None: the body's colour times ``shade``
    shade: float = 1.0
    collide: bool = True


def hex_rgba(colour: str, alpha: float = 1.0) -> Rgba:
    c = colour.lstrip("#")
    if len(c) != 6:
        return (0.5, 0.5, 0.5, alpha)
    return (int(c[0:2], 16) / 255.0, int(c[2:4], 16) / 255.0, int(c[4:6], 16) / 255.0, alpha)


def ring(
    rx: float,
    ry: float,
    z0: float,
    z1: float,
    n: int = 12,
    shade: float = 1.0,
    collide: bool = True,
    wall: float = WALL,
    shades: tuple[float, ...] | None = None,
) -> list[Part]:
    """A round wall of ``n`` boxes (outer semi-axes ``rx``, ``ry``) between heights
    z0..z1 measured from the body's centre."""
    parts = []
    r_mid = min(rx, ry) - wall / 2
    seg = 2 * r_mid * math.tan(math.pi / n) * 1.08
    for k in range(n):
        a = 2 * math.pi * k / n
        x, y = (rx - wall / 2) * math.cos(a), (ry - wall / 2) * math.sin(a)
        orn = p.getQuaternionFromEuler((0, 0, a))
        s = shades[k % len(shades)] if shades else shade
        parts.append(
            Part(
                "box",
                (x, y, (z0 + z1) / 2),
                (wall / 2, seg / 2, (z1 - z0) / 2),
                orn=orn,
                shade=s,
                collide=collide,
            )
        )
    return parts


def square_walls(
    hx: float, hy: float, z0: float, z1: float, segments: int = 1, shades=(1.0,)
) -> list[Part]:
    """Four straight walls; ``segments`` > 1 splits each into alternating shades (weave)."""
    zc, hz = (z0 + z1) / 2, (z1 - z0) / 2
    out = []
    for k in range(segments):
        s = shades[k % len(shades)]
        fy0, fy1 = -hy + 2 * hy * k / segments, -hy + 2 * hy * (k + 1) / segments
        fx0 = -hx + WALL + 2 * (hx - WALL) * k / segments
        fx1 = -hx + WALL + 2 * (hx - WALL) * (k + 1) / segments
        cy, hh = (fy0 + fy1) / 2, (fy1 - fy0) / 2
        cx, hw = (fx0 + fx1) / 2, (fx1 - fx0) / 2
        out += [
            Part("box", (hx - WALL / 2, cy, zc), (WALL / 2, hh, hz), shade=s),
            Part("box", (-hx + WALL / 2, cy, zc), (WALL / 2, hh, hz), shade=s),
            Part("box", (cx, hy - WALL / 2, zc), (hw, WALL / 2, hz), shade=s),
            Part("box", (cx, -hy + WALL / 2, zc), (hw, WALL / 2, hz), shade=s),
        ]
    return out
