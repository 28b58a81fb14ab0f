"""Random kitchen scenes by the catalogue's rules: start and goal arrangements of 4 to
12 objects with duplicates, stacks in both, and objects placed right beside each other.

Pure drawing (``random`` only, no physics): the renderer in ``drivers`` turns a scene
into images for perception (docs/architecture.md, "Vision data"), and the full-pipeline
benchmark draws its start/goal tasks here. Every scene is checked with
:func:`planning.scene.check_scene` (one object per base, group rules, the wide-stack
rule: a stack takes the room of its widest member).

Objects may be turned by 90 degrees: the scene object's ``size`` is then the catalogue
footprint swapped (the same in start and goal: a delta robot does not turn what it
carries).
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Placement, Scene, SceneError, SceneObject, check_scene, footprint_bounds


@dataclass(frozen=True)
class KitchenConfig:
    """Knobs of the drawing. Gaps are empty grid cells between footprints."""

    objects: tuple[int, int] = (4, 12)
    grid: tuple[int, int] = (100, 100)
    resolution: float = 0.01
    stack_prob: float = 0.4  # chance an object stands on a valid free base
    touch_prob: float = 0.35  # chance a stack goes right beside another (a hard negative)
    rotate_prob: float = 0.5  # chance an object is turned by 90 degrees
    gap: int = 3  # empty cells between stacks normally
    touch_gap: int = 1  # empty cells beside a neighbour (hard negatives)
    edge: int = 2  # empty cells to the table's edge
    max_fill: float = 0.42  # most of the table the table-level footprints may cover
    tries: int = 200

    def __post_init__(self) -> None:
        lo, hi = self.objects
        if not 1 <= lo <= hi:
            raise ValueError(f"objects: need 1 <= LO <= HI, got {lo}-{hi}")


class KitchenError(RuntimeError):
    """No valid scene was found within the tries (the table is too small for the draw)."""


def cells_of(cat: Catalogue, cls: str, res: float) -> tuple[int, int]:
    fp = cat.get(cls).footprint
    return (max(1, int(round(fp[0] / res))), max(1, int(round(fp[1] / res))))


def _draw_stacks(
    rng: random.Random, classes: dict[str, str], cat: Catalogue, prob: float
) -> dict[str, str | None]:
    """Who stands on whom: each object, in random order, may take a free valid base
    (the group rules are a strict order, so no cycle can form)."""
    ids = list(classes)
    rng.shuffle(ids)
    on: dict[str, str | None] = {}
    carrying: set[str] = set()
    for oid in ids:
        on[oid] = None
        if rng.random() >= prob:
            continue
        bases = [
            b
            for b in classes
            if b != oid and b not in carrying and cat.can_stack(classes[oid], classes[b])
        ]
        if bases:
            b = rng.choice(sorted(bases))
            on[oid] = b
            carrying.add(b)
    return {oid: on[oid] for oid in classes}


def _roots(on: dict[str, str | None]) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for oid in on:
        r = oid
        while on[r] is not None:
            r = on[r]  # type: ignore[assignment]
        out.setdefault(r, []).append(oid)
    return out


def _separated(a: tuple[int, int, int, int], b: tuple[int, int, int, int], gap: int) -> bool:
    sx = max(b[0] - a[1], a[0] - b[1]) - 1
    sy = max(b[2] - a[3], a[2] - b[3]) - 1
    return sx >= gap or sy >= gap


def _place(
    rng: random.Random,
    roots: dict[str, list[str]],
    sizes: dict[str, tuple[int, int]],
    cfg: KitchenConfig,
) -> dict[str, tuple[int, int]] | None:
    """Cells of the table-level stacks (their widest member's room), largest first;
    some go right beside one already placed."""
    h, w = cfg.grid
    foot = {
        r: (max(sizes[m][0] for m in ms), max(sizes[m][1] for m in ms)) for r, ms in roots.items()
    }
    order = sorted(foot, key=lambda r: (-foot[r][0] * foot[r][1], r))
    placed: dict[str, tuple[int, int, int, int]] = {}
    at: dict[str, tuple[int, int]] = {}
    e = cfg.edge
    for r in order:
        sx, sy = foot[r]
        lo_x, hi_x = e + sx // 2, h - 1 - e - (sx - 1 - sx // 2)
        lo_y, hi_y = e + sy // 2, w - 1 - e - (sy - 1 - sy // 2)
        if lo_x > hi_x or lo_y > hi_y:
            return None
        touch = bool(placed) and rng.random() < cfg.touch_prob
        ok = False
        for _ in range(cfg.tries):
            if touch:
                nb = rng.choice(sorted(placed))
                b = placed[nb]
                side = rng.randrange(4)
                g = cfg.touch_gap
                if side == 0:
                    x, y = b[1] + 1 + g + sx // 2, rng.randint(b[2] - sy // 2, b[3] + sy // 2)
                elif side == 1:
                    x = b[0] - 1 - g - (sx - 1 - sx // 2)
                    y = rng.randint(b[2] - sy // 2, b[3] + sy // 2)
                elif side == 2:
                    x, y = rng.randint(b[0] - sx // 2, b[1] + sx // 2), b[3] + 1 + g + sy // 2
                else:
                    x = rng.randint(b[0] - sx // 2, b[1] + sx // 2)
                    y = b[2] - 1 - g - (sy - 1 - sy // 2)
                need = {nb: g}
            else:
                x, y = rng.randint(lo_x, hi_x), rng.randint(lo_y, hi_y)
                need = {}
            if not (lo_x <= x <= hi_x and lo_y <= y <= hi_y):
                continue
            bb = footprint_bounds((x, y), (sx, sy))
            if all(_separated(bb, ob, need.get(o, cfg.gap)) for o, ob in placed.items()):
                # beside its chosen neighbour, at least touch_gap from every other one
                if touch and not all(_separated(bb, ob, cfg.touch_gap) for o, ob in placed.items()):
                    continue
                placed[r], at[r] = bb, (x, y)
                ok = True
                break
        if not ok:
            return None
    return at


def _arrangement(
    rng: random.Random,
    classes: dict[str, str],
    sizes: dict[str, tuple[int, int]],
    cat: Catalogue,
    cfg: KitchenConfig,
) -> dict[str, Placement] | None:
    on = _draw_stacks(rng, classes, cat, cfg.stack_prob)
    at = _place(rng, _roots(on), sizes, cfg)
    if at is None:
        return None
    return {
        oid: Placement(on=on[oid]) if on[oid] is not None else Placement(at=at[oid])
        for oid in classes
    }


def draw_classes(rng: random.Random, n: int, cat: Catalogue, cfg: KitchenConfig) -> list[str]:
    """``n`` class names, uniform with duplicates, redrawn until their footprints fit
    the table's ``max_fill`` (so a layout exists)."""
    names = cat.names
    area = cfg.grid[0] * cfg.grid[1]
    for _ in range(cfg.tries):
        pick = [rng.choice(names) for _ in range(n)]
        if rng.random() < 0.3 and n >= 2:  # more duplicates than uniform draws give
            pick[-1] = pick[0]
        used = sum(
            cells_of(cat, c, cfg.resolution)[0] * cells_of(cat, c, cfg.resolution)[1] for c in pick
        )
        if used <= cfg.max_fill * area:
            return pick
    raise KitchenError(f"no {n} classes fit {cfg.max_fill:.0%} of a {cfg.grid} table")


def draw_kitchen_scene(
    seed: int,
    config: KitchenConfig | None = None,
    catalogue: Catalogue | None = None,
    name: str | None = None,
) -> Scene:
    """One valid ``dbrp-scene/1`` scene drawn from ``seed`` alone: start and goal are
    independent arrangements of the same objects (ids ``CLASS-K``)."""
    cfg = config or KitchenConfig()
    cat = catalogue or default_catalogue()
    rng = random.Random(seed)
    for _attempt in range(cfg.tries):
        n = rng.randint(*cfg.objects)
        classes_l = draw_classes(rng, n, cat, cfg)
        classes: dict[str, str] = {}
        count: dict[str, int] = {}
        for c in classes_l:
            count[c] = count.get(c, 0) + 1
            classes[f"{c}-{count[c]}"] = c
        sizes = {}
        for oid, c in classes.items():
            sx, sy = cells_of(cat, c, cfg.resolution)
            sizes[oid] = (sy, sx) if rng.random() < cfg.rotate_prob else (sx, sy)
        start = _arrangement(rng, classes, sizes, cat, cfg)
        goal = _arrangement(rng, classes, sizes, cat, cfg)
        if start is None or goal is None or start == goal:
            continue
        objs = tuple(
            SceneObject(oid, classes[oid], sizes[oid], start[oid], goal[oid]) for oid in classes
        )
        scene = Scene(
            name or f"kitchen-{seed}",
            cfg.grid,
            objs,
            resolution=cfg.resolution,
            metadata={"generator": "planning.kitchen", "seed": seed},
            bodies=True,
        )
        problems = check_scene(scene, cat)
        if problems:  # a drawing bug, not bad luck: say so
            raise SceneError(problems, source=scene.name)
        return scene
    raise KitchenError(f"seed {seed}: no layout found in {cfg.tries} tries")
