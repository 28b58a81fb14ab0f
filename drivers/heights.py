"""Heights of objects in an arrangement, from the catalogue.

A child stands on its base at the base's ``rest`` height when its footprint fits
inside the base (a fork in a basket, an apple in a bowl); when it does not fit (a
spoon on a mug) it lies across the rim, at the base's full height. The simulator
builds containers with walls of :data:`WALL` so the two agree.
"""

from __future__ import annotations

from planning.catalogue import Catalogue
from planning.scene import Scene

WALL = 0.006  # m, wall thickness of containers (cups, bowls, trays) in the simulator
FIT_MARGIN = 0.004  # m of play a child needs to drop inside a container


def is_container(cat: Catalogue, cls: str) -> bool:
    c = cat.get(cls)
    return c.rest < c.height - 1e-9


def fits_inside(
    cat: Catalogue, child_size: tuple[float, float], base_cls: str, base_size: tuple[float, float]
) -> bool:
    if not is_container(cat, base_cls):
        return False
    return all(
        cs <= bs - 2 * WALL - FIT_MARGIN for cs, bs in zip(child_size, base_size, strict=True)
    )


def support_height(
    cat: Catalogue, child_size: tuple[float, float], base_cls: str, base_size: tuple[float, float]
) -> float:
    """Height above the base's bottom at which a child of ``child_size`` (m) rests."""
    base = cat.get(base_cls)
    return base.rest if fits_inside(cat, child_size, base_cls, base_size) else base.height


def size_m(scene: Scene, oid: str) -> tuple[float, float]:
    s = scene.obj(oid).size
    return (s[0] * scene.resolution, s[1] * scene.resolution)


def bottoms(scene: Scene, bases: dict[str, str | None], cat: Catalogue) -> dict[str, float]:
    """Bottom height (m above the table) of every object, given who stands on whom."""
    out: dict[str, float] = {}

    def bottom(oid: str) -> float:
        if oid not in out:
            b = bases[oid]
            out[oid] = (
                0.0
                if b is None
                else bottom(b)
                + support_height(cat, size_m(scene, oid), scene.obj(b).cls, size_m(scene, b))
            )
        return out[oid]

    for oid in bases:
        bottom(oid)
    return out


def tops(scene: Scene, bases: dict[str, str | None], cat: Catalogue) -> dict[str, float]:
    """Top height of every object (bottom plus the class height)."""
    return {
        oid: z + cat.get(scene.obj(oid).cls).height for oid, z in bottoms(scene, bases, cat).items()
    }
