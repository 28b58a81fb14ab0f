"""The benchmark campaign: what each scene is (its setting in the tables), what one run is
and when two runs are the same (for resuming), and which runs a campaign still needs.
See docs/architecture.md, "Benchmarks".
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

from planning.api import PLANNERS
from planning.bench.runs_io import BenchError
from planning.scene import Scene
from planning.scene_io import iter_scene_files, load_scene, scene_to_dict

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

    def setup(self) -> tuple[str, str]:
        """The options a campaign folder holds one value of (``buffers``, ``refine``)."""
        return (str(self.buffers), "1" if self.refine else "0")


def run_key(scene: str, planner: str, seed, time_limit, budget, mode: str) -> tuple:
    """What makes two runs the same run (for resuming)."""
    b = "" if budget in (None, "") else str(int(budget))
    return (str(scene), str(planner), int(seed), fmt_num(float(time_limit), 6), b, str(mode))


def row_key(row: dict) -> tuple:
    return run_key(
        row["scene"], row["planner"], row["seed"], row["time_limit"], row["budget"], row["mode"]
    )


def row_setup(row: dict) -> tuple[str, str | None]:
    """A row's :meth:`RunSpec.setup`; an older runs.csv has no ``refine`` column, so that
    half is unknown (None) and not compared."""
    return (row.get("buffers") or "4", row.get("refine") or None)


def scene_digest(scene: Scene) -> str:
    """The start of a sha256 of the scene's content: a scene file rewritten under the same
    name (``dbrp scenes generate`` again) is not the scene its recorded runs planned. The
    robot mode is left out (``--mode`` overrides it, and it is in the run key already), and
    so is a home the file does not give (its default follows the mode)."""
    data = scene_to_dict(scene)
    robot = data.get("robot", {})
    robot.pop("mode", None)
    if not scene.metadata.get("explicit_home"):
        robot.pop("home", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_resume(existing: list[dict], setup: tuple[str, str], digests: dict[str, str]) -> None:
    """Refuse to add runs to a folder whose rows were made with other options or of scenes
    whose files have changed since: one report would mix them. ``digests``: scene spec to
    :func:`scene_digest`."""
    for row in existing:
        have = row_setup(row)
        if have[0] != setup[0] or (have[1] is not None and have[1] != setup[1]):
            raise BenchError(
                f"runs.csv holds runs made with --buffers {have[0]}"
                f"{' --no-refine' if have[1] == '0' else ''}; this campaign asks --buffers "
                f"{setup[0]}{'' if setup[1] == '1' else ' --no-refine'}: give the same "
                "options or another --out folder"
            )
        sha = row.get("scene_sha") or ""
        now = digests.get(row["scene"])
        if sha and now and sha != now:
            raise BenchError(
                f"{row['scene']}: the scene file has changed since runs.csv recorded it: "
                "give another --out folder (or restore the file)"
            )


@dataclass
class Campaign:
    specs: list[RunSpec]  # still to run
    done: int  # already in runs.csv
    infos: dict[str, SceneInfo]
    done_failed: int = 0  # of those, invalid plans and planner errors (not run again)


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
    digests: dict[str, str] = {}
    for spec in specs_all:
        scene = load_scene(spec, mode=mode)
        infos[spec] = scene_info(spec, scene)
        digests[spec] = scene_digest(scene)
    existing = list(existing)
    check_resume(existing, (str(buffers), "1" if refine else "0"), digests)
    status = {row_key(r): r.get("status", "") for r in existing}
    todo, done, done_failed = [], 0, 0
    for spec in specs_all:
        for planner in planners:
            for seed in seeds:
                rs = RunSpec(spec, planner, seed, time_limit, budget, buffers, mode, refine)
                key = rs.key(infos[spec].mode)
                if key in status:
                    done += 1
                    done_failed += status[key] in ("invalid", "error")
                else:
                    todo.append(rs)
    return Campaign(todo, done, infos, done_failed)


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
