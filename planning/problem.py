"""A scene compiled for search: integer indices, arrays and the metric.

Planners work on object indices ``0..n-1`` and grid cells; this module turns a
validated :class:`~planning.scene.Scene` into that form once per run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planning.catalogue import Catalogue, default_catalogue
from planning.cost import Metric, make_metric, normaliser
from planning.scene import Scene, resolve_positions

STACKING_MODES = ("ds", "ss", "ns")


@dataclass(frozen=True, eq=False)
class Problem:
    scene: Scene
    n: int
    grid: tuple[int, int]
    sizes: np.ndarray  # (n, 2) cells
    can_stack: np.ndarray  # (n, n) bool: [child, base]
    start_pos: tuple[tuple[int, int], ...]
    start_below: tuple[int, ...]  # -1: on the table
    goal_below: tuple[int, ...]
    goal_pos: tuple[tuple[int, int] | None, ...]  # table goals only
    final_pos: tuple[tuple[int, int], ...]  # where every object ends (its goal root's cell)
    home: tuple[int, int]
    c_pp: float
    nu: float
    metric: Metric
    stacking: str
    separation: np.ndarray  # (n,) min centre distance to any other footprint it cannot overlap
    wide_children: bool = False  # some object is wider than another on an axis: stacks may grow
    # stack footprints per ``below`` tuple (planning.state.extents_of), read-only arrays;
    # not an init field, so ``dataclasses.replace`` starts an empty one
    extents_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def mode(self) -> str:
        return self.scene.mode

    def __post_init__(self) -> None:
        # ``p.d`` runs on every transition: bind the metric's own method once, instead of
        # a call through this class per distance
        object.__setattr__(self, "d", self.metric.d)

    def d(self, a: tuple[int, int], b: tuple[int, int]) -> float:
        return self.metric.d(a, b)


def _pair(cell: tuple[int, int] | list[int]) -> tuple[int, int]:
    """A cell as a plain pair (scene files may hold lists)."""
    return (cell[0], cell[1])


def _min_separation(sizes: np.ndarray) -> np.ndarray:
    """Smallest Euclidean centre distance between object i and any other object whose
    footprint does not overlap it (see :func:`planning.heuristic` proof)."""
    n = len(sizes)
    out = np.zeros(n)
    for i in range(n):
        best = np.inf
        for j in range(n):
            if i == j:
                continue
            axis = []
            for k in range(2):
                si, sj = int(sizes[i, k]), int(sizes[j, k])
                axis.append(min(si // 2 + (sj - sj // 2), sj // 2 + (si - si // 2)))
            best = min(best, min(axis))
        out[i] = 0.0 if not np.isfinite(best) else best
    return out


def compile_problem(
    scene: Scene,
    stacking: str = "ds",
    catalogue: Catalogue | None = None,
    paper_metric: bool = False,
) -> Problem:
    if stacking not in STACKING_MODES:
        raise ValueError(f"unknown stacking mode {stacking!r}")
    catalogue = catalogue or default_catalogue()
    ids = scene.ids
    idx = {oid: i for i, oid in enumerate(ids)}
    n = len(ids)
    sizes = np.array([scene.model_size(o) for o in scene.objects], dtype=int).reshape(n, 2)
    can = np.zeros((n, n), dtype=bool)
    for i, a in enumerate(scene.objects):
        for j, b in enumerate(scene.objects):
            if i != j and catalogue.can_stack(a.cls, b.cls):
                can[i, j] = True
    sp = resolve_positions(scene, "start")
    gp = resolve_positions(scene, "goal")
    start_pos = tuple(_pair(sp[o]) for o in ids)
    start_below = tuple(idx[o.start.on] if o.start.on else -1 for o in scene.objects)
    goal_below = tuple(idx[o.goal.on] if o.goal.on else -1 for o in scene.objects)
    goal_pos = tuple(
        _pair(o.goal.at) if o.goal.on is None and o.goal.at is not None else None
        for o in scene.objects
    )
    final_pos = tuple(_pair(gp[o]) for o in ids)
    return Problem(
        scene=scene,
        n=n,
        grid=scene.grid,
        sizes=sizes,
        can_stack=can,
        start_pos=start_pos,
        start_below=start_below,
        goal_below=goal_below,
        goal_pos=goal_pos,
        final_pos=final_pos,
        home=scene.home_cell,
        c_pp=scene.pick_place_cost,
        nu=normaliser(scene.grid),
        metric=make_metric(scene.mode, scene.grid, paper=paper_metric),
        stacking=stacking,
        separation=_min_separation(sizes),
        wide_children=bool(n and not (sizes == sizes[0]).all()),
    )
