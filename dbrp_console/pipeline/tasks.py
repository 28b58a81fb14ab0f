"""Benchmark tasks: task ``k`` of a run with seed ``S`` is drawn from ``(S, k)`` alone.

The derived seed is salted, so a task never coincides with a vision training pair drawn
from the same seed (those use ``drivers.vision_data.pair_seed``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.catalogue import Catalogue, default_catalogue
from planning.kitchen import KitchenConfig, draw_kitchen_scene
from planning.scene import Scene

TASK_SALT = 0x9E12  # keeps task seeds apart from vision_data.pair_seed's
JITTERS = ("none", "camera", "light", "both")


def task_seed(seed: int, index: int, attempt: int = 0) -> int:
    """The seed of task ``index``'s ``attempt``-th draw (a layout the physics rejected
    is drawn again with the next attempt)."""
    ss = np.random.SeedSequence([seed & 0xFFFFFFFF, index, attempt, TASK_SALT])
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> 1)


@dataclass(frozen=True)
class TaskSpec:
    """What task ``index`` is, besides the run's options."""

    seed: int
    index: int
    objects: int
    jitter: str = "none"

    def __post_init__(self) -> None:
        if self.objects < 1:
            raise ValueError(f"objects: need at least 1, got {self.objects}")
        if self.jitter not in JITTERS:
            raise ValueError(f"jitter must be one of {', '.join(JITTERS)}, got {self.jitter!r}")

    @property
    def name(self) -> str:
        return f"task-{self.index:04d}"


def draw_task_scene(spec: TaskSpec, attempt: int, catalogue: Catalogue | None = None) -> Scene:
    """The true start/goal scene of a task: exactly ``spec.objects`` objects by the
    catalogue's rules (duplicates, stacks in both, hard negatives)."""
    cat = catalogue or default_catalogue()
    cfg = KitchenConfig(objects=(spec.objects, spec.objects))
    return draw_kitchen_scene(task_seed(spec.seed, spec.index, attempt), cfg, cat, name=spec.name)
