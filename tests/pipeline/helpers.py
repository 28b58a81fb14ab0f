"""Test data and doubles for the pipeline benchmark, reusable by the console's tests
(``dbrp run --perception vision`` on the same tasks).

- :func:`task_scene` / :func:`write_task_scenes`: the true scene of benchmark task
  ``k`` (a valid ``dbrp-scene/1`` file for ``dbrp run --scene``);
- :class:`DroppingEyes`: oracle perception that misses one object in its first reading
  (a count error a closed loop can see and recover from);
- :func:`small_options`: a run that plans with an expansion budget, not wall time.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from dbrp_console.pipeline.oracle import OracleEyes
from dbrp_console.pipeline.runner import RunOptions
from dbrp_console.pipeline.tasks import TaskSpec, draw_task_scene
from planning.scene import Scene
from planning.scene_io import save_scene

BUDGET = 300  # A* expansions per plan: repeatable, a few seconds at most


def small_options(**kw) -> RunOptions:
    """Tasks of 5 objects planned with a budget (the tests' standard run), the stand-in's
    physics at 120 Hz as in the benchmark's reports (its 240 Hz default: tests/drivers)."""
    base = RunOptions(objects=5, seed=0, budget=BUDGET, time_limit=60.0, sim_hz=120)
    return replace(base, **kw)


def task_scene(seed: int, index: int, objects: int = 5) -> Scene:
    """The true scene of task ``index`` as the benchmark draws it (first attempt: the
    stand-in keeps nearly every layout)."""
    return draw_task_scene(TaskSpec(seed, index, objects), 0)


def write_task_scenes(folder: Path, seed: int = 0, count: int = 2, objects: int = 5) -> list[Path]:
    """``count`` benchmark tasks as scene files in ``folder`` (for ``dbrp run --scene``)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for k in range(count):
        path = folder / f"task-{k:04d}.scene.json"
        save_scene(task_scene(seed, k, objects), path)
        out.append(path)
    return out


class DroppingEyes(OracleEyes):
    """The oracle, except that its first image-pair reading misses one object that has
    to move (the first in the scene's order); later readings and every single view see
    the table as it is."""

    source = "oracle with one object missed in the first reading (a test double)"

    def __init__(self) -> None:
        super().__init__()
        self.pairs = 0
        self.dropped: str | None = None

    def pair(self, initial, target, camera_initial, camera_target):
        got = super().pair(initial, target, camera_initial, camera_target)
        self.pairs += 1
        if self.pairs > 1:
            return got
        scene = self.sim.scene
        bases = {o.start.on for o in scene.objects} | {o.goal.on for o in scene.objects}
        movers = [
            o.id
            for o in scene.objects
            if o.start != o.goal and o.id not in bases  # nothing stands on it, ever
        ]
        self.dropped = movers[0]
        got.objects = [o for o in got.objects if o.id != self.dropped]
        return got
