"""Per-scene lower bounds beside a benchmark's runs (issue 14, item 2: "a column in every
benchmark report"): computed once per scene and robot mode, cached in the run folder's
``bounds.jsonl`` (one JSON object a line, appended and flushed per scene), so a resumed
campaign or a second report reads them instead of computing them again. Run folders
written before the cache existed still load: their bounds are computed when first asked
for. See docs/architecture.md, "Benchmarks".

The bound is :func:`planning.bound_groups.bound_over_assignments` under dynamic stacking
in the scene's own metric (the ``cost`` column's): a plan without stacking, or with static
stacking only, is also a dynamic-stacking plan, so one bound serves every planner. Its
``method`` says how tight it may be: ``dp`` (exact relaxation, up to
:data:`planning.bound.MAX_EXACT` objects to move), ``assignment`` (the MILP, up to 20),
``heuristic`` (the admissible heuristic at the start, beyond that).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

from planning.bench.runs_io import _end_with_newline
from planning.bound_groups import bound_over_assignments
from planning.scene import SceneError
from planning.scene_io import load_scene

BOUNDS_FILE = "bounds.jsonl"
# the scene model and bound the bounds were computed under; a cached line of another
# model is stale and computed again. "bodies-1": a scene of bodies counts an even
# footprint one cell wider (planning.scene.model_size); lines before it carry no model at
# all. "/buffers-1": the bound prices one never-carried object's buffer legs at a time
# (planning.bound._dp_tracked), so it is higher than the lines before it; "/load-1": it
# also takes the load bound (planning.bound_load) with the DP per branch set, higher again;
# "/all-buffers-1": in the plane, up to 6 objects to move, every never-carried buffer is
# priced at once (planning.bound_buffers); "/finals-1": the load bound counts a stack
# goal's final cell as visited too
MODEL = "bodies-1/buffers-1/load-1/all-buffers-1/finals-1/rides-2"

BoundKey = tuple[str, str]  # (scene spec as in runs.csv, mode)


@dataclass(frozen=True)
class SceneBound:
    """One scene's lower bound (``None`` when it could not be computed: ``method`` says why)."""

    scene: str
    mode: str
    bound: float | None
    method: str
    seconds: float = 0.0
    model: str = MODEL

    @property
    def key(self) -> BoundKey:
        return (self.scene, self.mode)


def compute_bound(scene: str, mode: str) -> SceneBound:
    """The bound of the scene file ``scene`` under robot ``mode``; a scene that cannot be
    loaded or bounded gets ``bound=None`` and the reason, never an exception."""
    t0 = time.perf_counter()
    try:
        b = bound_over_assignments(load_scene(scene, mode=mode), "ds")
    except (SceneError, ValueError, OSError) as exc:
        return SceneBound(scene, mode, None, f"error: {exc}", time.perf_counter() - t0)
    return SceneBound(scene, mode, float(b.value), b.method, time.perf_counter() - t0)


def read_bounds(run_dir: str | os.PathLike) -> dict[BoundKey, SceneBound]:
    """The cached bounds of a run folder (none when it has no ``bounds.jsonl``); a torn
    or foreign line, or one of another scene model (:data:`MODEL`), is skipped; the last
    line of a key wins."""
    p = Path(run_dir) / BOUNDS_FILE
    out: dict[BoundKey, SceneBound] = {}
    if not p.exists():
        return out
    for line in p.read_text().splitlines():
        try:
            d = json.loads(line)
            if d.get("model") != MODEL:
                continue
            b = d.get("bound")
            sb = SceneBound(
                str(d["scene"]),
                str(d["mode"]),
                None if b is None else float(b),
                str(d["method"]),
                float(d.get("seconds", 0.0)),
            )
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError):
            continue
        out[sb.key] = sb
    return out


def ensure_bounds(
    run_dir: str | os.PathLike,
    keys: Iterable[BoundKey],
    compute: Callable[[str, str], SceneBound] | None = None,
    on_bound: Callable[[SceneBound, int, int], None] | None = None,
) -> dict[BoundKey, SceneBound]:
    """The bounds of ``keys``: the cached ones read, the missing ones computed (each once)
    and appended to the cache. A folder that cannot be written to (read-only results)
    still gets its bounds, just not cached; so does a failed one (the scene file may only
    be elsewhere from this working directory). ``compute`` defaults to
    :func:`compute_bound`; ``on_bound(bound, done, missing)`` hears of each one computed."""
    compute = compute or compute_bound
    have = read_bounds(run_dir)
    want = list(dict.fromkeys(keys))
    missing = [k for k in want if k not in have]
    path = Path(run_dir) / BOUNDS_FILE
    fh = None
    if missing:
        try:
            _end_with_newline(path)
            fh = path.open("a")
        except OSError:
            fh = None
    try:
        for done, (scene, mode) in enumerate(missing, start=1):
            sb = compute(scene, mode)
            have[sb.key] = sb
            if fh is not None and sb.bound is not None:  # a failure may be the cwd's: retry
                fh.write(json.dumps(asdict(sb)) + "\n")
                fh.flush()
            if on_bound is not None:
                on_bound(sb, done, len(missing))
    finally:
        if fh is not None:
            fh.close()
    return {k: have[k] for k in want}
