"""The benchmark campaign: what each scene is (its setting in the tables), what one run is
and when two runs are the same (for resuming), and which runs a campaign still needs.
See docs/architecture.md, "Benchmarks".
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from planning.api import PLANNERS
from planning.bench.runs_io import BenchError
from planning.scene import Scene
from planning.scene_io import iter_scene_files, load_scene

_PHI_RE = re.compile(r"phi_?([0-9]*\.?[0-9]+)")


def nominal_phi(spec: str, scene: Scene) -> float:
    """The setting's density: ``phi_X`` in the scene's path when present (the authors'
    folders, or generated sets named so), else the scene's own density to 2 decimals."""
    m = _PHI_RE.search(spec.replace("\\", "/"))
    if m:
        return float(m.group(1))
    phi = scene.metadata.get("phi")
    if phi is None:
        phi = sum(o.size[0] * o.size[1] for o in scene.objects) / (scene.grid[0] * scene.grid[1])
    return round(float(phi), 2)


def fmt_num(v: float | None, digits: int = 9) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    return f"{v:.{digits}g}"


@dataclass(frozen=True)
class SceneInfo:
    """Where a scene belongs in the tables."""

    spec: str
    name: str
    scene_id: int | None
    phi: float
    mode: str
    grid: tuple[int, int]
    n: int


def scene_info(spec: str, scene: Scene) -> SceneInfo:
    sid = scene.metadata.get("scene_id")
    return SceneInfo(
        spec=spec,
        name=scene.name,
        scene_id=int(sid) if sid is not None else None,
        phi=nominal_phi(spec, scene),
        mode=scene.mode,
        grid=(scene.grid[0], scene.grid[1]),
        n=len(scene.objects),
    )


@dataclass(frozen=True)
class RunSpec:
    """One run: a planner on a scene with a seed and a time limit."""

    scene: str
    planner: str
    seed: int
    time_limit: float
    budget: int | None = None
    buffers: int = 4
    mode: str | None = None  # override of the scene file's robot mode
    refine: bool = True

    def key(self, mode: str) -> tuple:
        return run_key(self.scene, self.planner, self.seed, self.time_limit, self.budget, mode)


def run_key(scene: str, planner: str, seed, time_limit, budget, mode: str) -> tuple:
    """What makes two runs the same run (for resuming)."""
    b = "" if budget in (None, "") else str(int(budget))
    return (str(scene), str(planner), int(seed), fmt_num(float(time_limit), 6), b, str(mode))


def row_key(row: dict) -> tuple:
    return run_key(
        row["scene"], row["planner"], row["seed"], row["time_limit"], row["budget"], row["mode"]
    )


@dataclass
class Campaign:
    specs: list[RunSpec]  # still to run
    done: int  # already in runs.csv
    infos: dict[str, SceneInfo]


def plan_campaign(
    scene_paths: Iterable[str],
    planners: list[str],
    seeds: list[int],
    time_limit: float,
    budget: int | None = None,
    buffers: int = 4,
    mode: str | None = None,
    refine: bool = True,
    existing: Iterable[dict] = (),
) -> Campaign:
    """Every (scene, planner, seed) run not already in ``existing``; scenes are loaded here
    so that a bad file stops the campaign before it starts, with its name."""
    specs_all = list(iter_scene_files(list(scene_paths)))
    if not specs_all:
        raise BenchError(f"no scene files under {', '.join(map(str, scene_paths))}")
    infos: dict[str, SceneInfo] = {}
    for spec in specs_all:
        infos[spec] = scene_info(spec, load_scene(spec, mode=mode))
    done_keys = {row_key(r) for r in existing}
    todo, done = [], 0
    for spec in specs_all:
        for planner in planners:
            for seed in seeds:
                rs = RunSpec(spec, planner, seed, time_limit, budget, buffers, mode, refine)
                if rs.key(infos[spec].mode) in done_keys:
                    done += 1
                else:
                    todo.append(rs)
    return Campaign(todo, done, infos)


def parse_planners(text: str, known: Iterable[str] | None = None) -> list[str]:
    """``"strap+ds,strap"`` -> list; unknown names are an error naming them."""
    if known is None:
        known = PLANNERS
    names = [p.strip().lower() for p in text.split(",") if p.strip()]
    if not names:
        raise BenchError("--planners: give at least one planner")
    bad = [p for p in names if p not in known]
    if bad:
        raise BenchError(
            f"--planners: unknown planner(s) {', '.join(bad)} (known: {', '.join(known)})"
        )
    return list(dict.fromkeys(names))
