"""Random scenes by the paper's benchmark protocol.

Flat start and goal (no stacks), labels uniform over the catalogue's classes, every
object one odd square size ``d`` chosen so that ``n*d*d/(H*W)`` is nearest the density
``phi``, integer centres rejection-sampled so that footprints stay inside the table and
never overlap, and a goal arrangement that differs from the start. Options add stacks
(valid per the catalogue's rules) to start and goal, and per-class footprints from the
catalogue instead of the common square. Every scene is drawn from its own generator
``default_rng([seed, index])``, so the same seed gives the same files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.catalogue import Catalogue, default_catalogue
from planning.scene import (
    Placement,
    Scene,
    SceneError,
    SceneObject,
    footprint_bounds,
    validate_scene,
)


class GenerateError(ValueError):
    """The requested scenes cannot be generated; the message names the parameter."""


@dataclass(frozen=True)
class GenerateConfig:
    """What to generate. ``grid`` is ``(H, W)`` cells of ``resolution`` metres."""

    phi: float
    n: int
    grid: tuple[int, int] = (100, 100)
    mode: str = "stationary"
    stacks: bool = False
    stack_prob: float = 0.3
    class_sizes: bool = False
    max_tries: int = 2000
    max_restarts: int = 200
    resolution: float = 0.01


def paper_side(n: int, phi: float, grid: tuple[int, int]) -> int:
    """The odd square side ``d`` (cells) with ``n*d^2/(H*W)`` nearest ``phi`` (ties: smaller
    ``d``)."""
    if n < 1:
        raise GenerateError(f"n: need at least one object, got {n}")
    if not 0 < phi < 1:
        raise GenerateError(f"phi: density must lie in (0, 1), got {phi}")
    area = grid[0] * grid[1]
    limit = min(grid)
    sides = np.arange(1, limit + 1, 2)
    dens = n * sides.astype(float) ** 2 / area
    best = int(np.argmin(np.abs(dens - phi)))
    if not 0.5 * phi <= dens[best] <= min(2.0 * phi, 0.95):
        raise GenerateError(
            f"phi: {n} square objects on a {grid[0]}x{grid[1]} grid cannot come near density "
            f"{phi} (the nearest is {dens[best]:.3g}, with {int(sides[best])}-cell sides): "
            "give fewer objects or a larger grid"
        )
    return int(sides[best])


def class_footprint(catalogue: Catalogue, cls: str, resolution: float) -> tuple[int, int]:
    """A class's catalogue footprint in whole cells (at least one)."""
    fp = catalogue.get(cls).footprint
    return (max(1, int(round(fp[0] / resolution))), max(1, int(round(fp[1] / resolution))))


def _overlaps(box: tuple[int, int, int, int], boxes: list[tuple[int, int, int, int]]) -> bool:
    x0, x1, y0, y1 = box
    return any(not (x1 < b0 or b1 < x0 or y1 < c0 or c1 < y0) for b0, b1, c0, c1 in boxes)


def sample_centres(
    sizes: list[tuple[int, int]],
    grid: tuple[int, int],
    rng: np.random.Generator,
    max_tries: int = 2000,
) -> list[tuple[int, int]] | None:
    """Rejection-sample non-overlapping integer centres inside the table, one object at a
    time (``max_tries`` draws each); None when some object found no room."""
    H, W = grid
    out: list[tuple[int, int]] = []
    boxes: list[tuple[int, int, int, int]] = []
    for sx, sy in sizes:
        lo_x, hi_x = sx // 2, H - 1 - (sx - 1 - sx // 2)
        lo_y, hi_y = sy // 2, W - 1 - (sy - 1 - sy // 2)
        if hi_x < lo_x or hi_y < lo_y:
            return None
        for _ in range(max_tries):
            c = (int(rng.integers(lo_x, hi_x + 1)), int(rng.integers(lo_y, hi_y + 1)))
            box = footprint_bounds(c, (sx, sy))
            if not _overlaps(box, boxes):
                out.append(c)
                boxes.append(box)
                break
        else:
            return None
    return out


def sample_stacks(
    classes: list[str], catalogue: Catalogue, rng: np.random.Generator, prob: float
) -> list[int | None]:
    """A random valid stacking: ``below[i]`` is the index ``i`` stands on (None: table).
    Objects are visited in random order; each stands, with probability ``prob``, on a random
    earlier object that may carry it and still has a clear top."""
    n = len(classes)
    below: list[int | None] = [None] * n
    carrying: set[int] = set()
    seen: list[int] = []
    for i in rng.permutation(n).tolist():
        if rng.random() < prob:
            cands = [
                j for j in seen if j not in carrying and catalogue.can_stack(classes[i], classes[j])
            ]
            if cands:
                j = cands[int(rng.integers(len(cands)))]
                below[i] = j
                carrying.add(j)
        seen.append(i)
    return below


def _arrangement(
    cfg: GenerateConfig,
    classes: list[str],
    sizes: list[tuple[int, int]],
    catalogue: Catalogue,
    rng: np.random.Generator,
) -> tuple[dict[int, tuple[int, int]], list[int | None]] | None:
    """Table cells of the table-level objects and who stands on whom; None if no room."""
    n = len(classes)
    below: list[int | None] = (
        sample_stacks(classes, catalogue, rng, cfg.stack_prob) if cfg.stacks else [None] * n
    )
    on_table = [i for i, b in enumerate(below) if b is None]
    centres = sample_centres([sizes[i] for i in on_table], cfg.grid, rng, cfg.max_tries)
    if centres is None:
        return None
    return dict(zip(on_table, centres)), below


def _placement(
    cells: dict[int, tuple[int, int]], below: list[int | None], ids: list[str], i: int
) -> Placement:
    b = below[i]
    return Placement(at=cells[i]) if b is None else Placement(on=ids[b])


def generate_scene(
    cfg: GenerateConfig,
    seed: int,
    index: int = 0,
    catalogue: Catalogue | None = None,
    name: str | None = None,
) -> Scene:
    """Scene ``index`` of the set drawn with ``seed`` (independent of how many are drawn)."""
    catalogue = catalogue or default_catalogue()
    if cfg.mode not in ("stationary", "mobile"):
        raise GenerateError(f"mode: expected stationary or mobile, got {cfg.mode!r}")
    if cfg.grid[0] < 1 or cfg.grid[1] < 1:
        raise GenerateError(f"grid: must be positive, got {cfg.grid}")
    rng = np.random.default_rng([int(seed), int(index)])
    names = catalogue.names
    d = paper_side(cfg.n, cfg.phi, cfg.grid)
    for _ in range(cfg.max_restarts):
        classes = [names[int(k)] for k in rng.integers(len(names), size=cfg.n)]
        sizes = (
            [class_footprint(catalogue, c, cfg.resolution) for c in classes]
            if cfg.class_sizes
            else [(d, d)] * cfg.n
        )
        ids = [f"{c}-{i}" for i, c in enumerate(classes)]
        start = _arrangement(cfg, classes, sizes, catalogue, rng)
        goal = _arrangement(cfg, classes, sizes, catalogue, rng)
        if start is None or goal is None:
            continue
        (sp, sb), (gp, gb) = start, goal
        if sp == gp and sb == gb:
            continue  # the goal must differ from the start

        objects = tuple(
            SceneObject(
                id=ids[i],
                cls=classes[i],
                size=sizes[i],
                start=_placement(sp, sb, ids, i),
                goal=_placement(gp, gb, ids, i),
            )
            for i in range(cfg.n)
        )
        area = sum(s[0] * s[1] for s in sizes)
        scene = Scene(
            name=name or f"scene_{index:04d}",
            grid=(cfg.grid[0], cfg.grid[1]),
            objects=objects,
            resolution=cfg.resolution,
            mode=cfg.mode,
            metadata={
                "phi": area / (cfg.grid[0] * cfg.grid[1]),
                "phi_target": cfg.phi,
                "seed": seed,
                "index": index,
                "scene_id": index,
                "explicit_home": False,
            },
            # catalogue footprints are bodies' (so they load back from a scene file)
            bodies=cfg.class_sizes,
        )
        try:
            return validate_scene(scene, catalogue)
        except SceneError:
            # a child wider than its base widens the stack (the wide-stack rule), which the
            # placement sampler does not foresee: reject the draw, as for any other misfit
            continue
    what = "catalogue sizes" if cfg.class_sizes else f"{d}x{d} cells"
    raise GenerateError(
        f"no room: could not place {cfg.n} objects of {what} "
        f"on a {cfg.grid[0]}x{cfg.grid[1]} table after {cfg.max_restarts} restarts "
        f"(phi={cfg.phi}); "
        "lower --phi or --n, or enlarge --grid"
    )


def generate_scenes(
    cfg: GenerateConfig, count: int, seed: int, catalogue: Catalogue | None = None
) -> list[Scene]:
    """``count`` scenes, indices ``0..count-1``."""
    if count < 1:
        raise GenerateError(f"count: need at least one scene, got {count}")
    return [generate_scene(cfg, seed, k, catalogue) for k in range(count)]
