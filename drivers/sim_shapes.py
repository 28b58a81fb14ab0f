"""Which parts a catalogue class is made of (``parts_for``): containers with a floor of the
class's ``rest`` and walls of :data:`drivers.heights.WALL`, items from ``drivers.sim_items``;
``inner_half`` is a container's inside, which the renderer needs to nest children.
"""

from __future__ import annotations

from drivers.heights import WALL
from drivers.sim_items import banana_parts, fruit_parts, utensil_parts
from drivers.sim_parts import Part, ring, square_walls
from planning.catalogue import ObjectClass

POT_RADIUS = 1.0  # a pot's wall ring sits at the full footprint (children that fit must fit)


def inner_half(cls: ObjectClass, size: tuple[float, float]) -> tuple[str, float, float]:
    """The free room inside a container, for placing a child off-centre:
    ``("round", r, r)`` or ``("square", hx, hy)`` (half sizes, m)."""
    hx, hy = size[0] / 2, size[1] / 2
    if cls.name in ("pot", "bowl", "mug", "paper-cup") or cls.shape in ("bowl", "cup"):
        r = min(hx, hy) * _ring_factor(cls) - WALL
        return ("round", r, r)
    return ("square", hx - WALL, hy - WALL)


def _ring_factor(cls: ObjectClass) -> float:
    if cls.name == "mug":
        return 0.78
    if cls.name == "paper-cup":
        return 0.9
    if cls.shape == "cup":
        return 0.85
    return POT_RADIUS if cls.name == "pot" else 1.0


def parts_for(cls: ObjectClass, size: tuple[float, float]) -> list[Part]:
    """Primitive parts for a class at a footprint ``size`` (m) and the catalogue height."""
    sx, sy = size
    hx, hy, h = sx / 2, sy / 2, cls.height
    hz = h / 2
    shape, name = cls.shape, cls.name
    if shape == "box":
        lid = 0.012
        zt = hz + 0.0006
        return [
            Part("box", (0, 0, 0), (hx, hy, hz)),
            # the lid's edge: a darker band just above the top (visual only, so a child
            # still rests on the box's top at the catalogue height)
            Part("box", (hx - lid / 2, 0, zt), (lid / 2, hy, 0.0006), shade=0.7, collide=False),
            Part("box", (-hx + lid / 2, 0, zt), (lid / 2, hy, 0.0006), shade=0.7, collide=False),
            Part(
                "box", (0, hy - lid / 2, zt), (hx - lid, lid / 2, 0.0006), shade=0.7, collide=False
            ),
            Part(
                "box", (0, -hy + lid / 2, zt), (hx - lid, lid / 2, 0.0006), shade=0.7, collide=False
            ),
        ]
    if shape == "tray" and name == "pot":
        floor = max(cls.rest, 0.004)
        r = min(hx, hy) * POT_RADIUS
        parts = [
            Part("cylinder", (0, 0, -hz + floor / 2), radius=r - WALL / 2, length=floor, shade=0.75)
        ]
        parts += ring(r, r, -hz + floor, hz, n=16)
        parts += ring(
            r, r, hz - 0.004, hz + 0.0005, n=16, shade=1.25, collide=False, wall=WALL + 0.001
        )
        for s in (-1, 1):  # dark handles on the rim, visual only
            parts.append(
                Part(
                    "box",
                    (s * (r - 0.011), 0, hz + 0.002),
                    (0.011, 0.028, 0.003),
                    colour=(0.08, 0.08, 0.08, 1),
                    collide=False,
                )
            )
        return parts
    if shape == "tray":
        floor = max(cls.rest, 0.004)
        slats = 5
        parts = [
            Part(
                "box",
                (-hx + hx / slats, 0, -hz + floor / 2),
                (hx / slats, hy, floor / 2),
                shade=0.8,
            )
        ]
        for k in range(1, slats):  # the floor in slats of alternating shade
            cx = -hx + (2 * k + 1) * hx / slats
            f = 0.8 if k % 2 == 0 else 0.66
            parts.append(
                Part("box", (cx, 0, -hz + floor / 2), (hx / slats, hy, floor / 2), shade=f)
            )
        parts += square_walls(hx, hy, -hz + floor, hz, segments=6, shades=(1.0, 0.78))
        if name == "basket":
            for s in (-1, 1):  # handle lugs over two walls, visual only
                parts.append(
                    Part(
                        "box",
                        (0, s * (hy - 0.012), hz + 0.003),
                        (0.045, 0.012, 0.003),
                        shade=0.55,
                        collide=False,
                    )
                )
        return parts
    if shape in ("bowl", "cup"):
        floor = max(cls.rest, 0.004)
        f = _ring_factor(cls)
        rx, ry = hx * f, hy * f
        inner = max(min(rx, ry) - WALL, 0.005)
        parts = [
            Part(
                "cylinder",
                (0, 0, -hz + floor / 2),
                radius=inner + WALL / 2,
                length=floor,
                shade=0.8 if shape == "cup" else 0.9,
            )
        ]
        n = 16 if shape == "bowl" else 12
        parts += ring(rx, ry, -hz + floor, hz, n=n)
        if shape == "bowl":  # the sloping inside: a lower, inner ring of a lighter shade
            parts += ring(
                rx - WALL, ry - WALL, -hz + floor, -hz + 0.45 * h, n=n, shade=1.12, collide=False
            )
            parts += ring(
                rx, ry, hz - 0.004, hz + 0.0005, n=n, shade=0.75, collide=False, wall=0.008
            )
        elif name == "paper-cup":  # a rolled lip, lighter
            parts += ring(
                hx, hy, hz - 0.005, hz, n=n, shade=1.2, collide=False, wall=hx - rx + WALL
            )
        elif name == "mug":  # a handle on the +x side: two arms and a grip
            arm = hx - rx + 0.004
            parts += [
                Part("box", (rx + arm / 2 - 0.004, 0.013, 0.1 * h), (arm / 2, 0.004, 0.006)),
                Part("box", (rx + arm / 2 - 0.004, -0.013, 0.1 * h), (arm / 2, 0.004, 0.006)),
                Part("box", (hx - 0.004, 0, 0.1 * h), (0.004, 0.017, 0.2 * h)),
            ]
        return parts
    if shape == "sphere":
        return fruit_parts(name, hx, hy, hz)
    if shape == "capsule":
        return banana_parts(sx, sy, hz)
    if shape == "utensil":
        return utensil_parts(name, sx, sy, hz)
    return [Part("box", (0, 0, 0), (hx, hy, hz))]
