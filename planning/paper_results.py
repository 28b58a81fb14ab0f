"""The authors' published per-scene results (``results.csv``): rows, plan decoding, names.

Columns: ``phi,mode,grid,n,scene_id,alg,solved,cost,seconds,expansions,actions,plan``;
``grid`` is ``H.W``; ``plan`` is space-separated action codes. For a scene with ``n``
objects on an ``H x W`` grid, a code ``c < n(n-1)`` stacks object ``i`` on base ``j``
(``i, jj = divmod(c, n-1)``; ``j = jj if jj < i else jj + 1``); otherwise
``c - n(n-1) = obj * H*W + x * W + y`` moves ``obj`` to cell ``(x, y)``. Objects are
indexed in ``object_id`` order, which is ``scene.objects`` order after ``load_scene``.
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from planning.plan import Action
from planning.scene import Scene

COLUMNS = (
    "phi",
    "mode",
    "grid",
    "n",
    "scene_id",
    "alg",
    "solved",
    "cost",
    "seconds",
    "expansions",
    "actions",
    "plan",
)

# The authors' names (N_buf = 4, no sorting) of the planners we compare against.
ALG_TO_OURS = {
    "Labbe": "mcts",
    "Labbe+S": "mcts+ds",
    "Labbe+SS": "mcts+ss",
    "StrapGA_4b": "strap",
    "StrapGA+SS_4b": "strap+ss",
    "StrapGA+S_4b": "strap+ds",
}
OURS_TO_ALG = {v: k for k, v in ALG_TO_OURS.items()}

_ALG_RE = re.compile(
    r"^(?P<base>Labbe|StrapGA)(?P<stack>\+SS|\+S)?(?P<sort>_sort)?(?:_(?P<nbuf>\d+)b)?$"
)


class PaperResultsError(ValueError):
    """``results.csv`` is malformed; the message names the file, line and column."""


@dataclass(frozen=True)
class PaperRun:
    """One row of the authors' ``results.csv``."""

    phi: float
    mode: str
    grid: tuple[int, int]
    n: int
    scene_id: int
    alg: str
    solved: bool
    cost: float | None
    seconds: float
    expansions: int | None
    actions: int | None
    codes: tuple[int, ...]
    line: int = 0

    @property
    def planner(self) -> str | None:
        """Our planner name for this row's algorithm (None for their variants we do not run)."""
        return ALG_TO_OURS.get(self.alg)

    @property
    def stacking(self) -> str:
        """``ds``, ``ss`` or ``ns``: the stacking rules the row's algorithm plans under."""
        return alg_info(self.alg).stacking

    @property
    def setting(self) -> tuple[float, str, tuple[int, int]]:
        return (self.phi, self.mode, self.grid)


@dataclass(frozen=True)
class AlgInfo:
    family: str  # "mcts" or "strap"
    stacking: str  # "ds", "ss", "ns"
    sort: bool
    buffers: int | None


def alg_info(alg: str) -> AlgInfo:
    """Parse an authors' algorithm name such as ``StrapGA+S_4b`` or ``Labbe+SS``."""
    m = _ALG_RE.match(alg)
    if not m:
        raise PaperResultsError(f"unknown algorithm name {alg!r}")
    stacking = {"+S": "ds", "+SS": "ss", None: "ns"}[m.group("stack")]
    family = "mcts" if m.group("base") == "Labbe" else "strap"
    nbuf = int(m.group("nbuf")) if m.group("nbuf") else None
    return AlgInfo(family=family, stacking=stacking, sort=bool(m.group("sort")), buffers=nbuf)


def parse_grid(text: str) -> tuple[int, int]:
    """``"101.201"`` -> ``(101, 201)``."""
    parts = str(text).split(".")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise ValueError(f"expected H.W, got {text!r}")
    return int(parts[0]), int(parts[1])


def _opt_float(v: str) -> float | None:
    return float(v) if v.strip() else None


def _opt_int(v: str) -> int | None:
    return int(float(v)) if v.strip() else None


def parse_row(row: dict, where: str) -> PaperRun:
    """One CSV dict row to a :class:`PaperRun`; raise naming the column on faults."""

    def get(col: str) -> str:
        v = row.get(col)
        if v is None:
            raise PaperResultsError(f"{where}: missing column {col!r}")
        return v

    col = ""
    try:
        col = "phi"
        phi = float(get("phi"))
        col = "mode"
        mode = get("mode").strip()
        if mode not in ("stationary", "mobile"):
            raise ValueError(f"expected stationary or mobile, got {mode!r}")
        col = "grid"
        grid = parse_grid(get("grid"))
        col = "n"
        n = int(get("n"))
        col = "scene_id"
        sid = int(get("scene_id"))
        col = "alg"
        alg = get("alg").strip()
        alg_info(alg)
        col = "solved"
        solved = get("solved").strip() in ("1", "True", "true")
        col = "cost"
        cost = _opt_float(get("cost"))
        if cost is not None and not math.isfinite(cost):
            cost = None
        col = "seconds"
        seconds = float(get("seconds") or 0.0)
        col = "expansions"
        exps = _opt_int(get("expansions"))
        col = "actions"
        acts = _opt_int(get("actions"))
        col = "plan"
        codes = tuple(int(c) for c in get("plan").split())
    except PaperResultsError:
        raise
    except (ValueError, TypeError) as exc:
        raise PaperResultsError(f"{where}: column {col!r}: {exc}") from None
    if solved and cost is None:
        raise PaperResultsError(f"{where}: column 'cost': a solved row needs a cost")
    return PaperRun(
        phi=phi,
        mode=mode,
        grid=grid,
        n=n,
        scene_id=sid,
        alg=alg,
        solved=solved,
        cost=cost,
        seconds=seconds,
        expansions=exps,
        actions=acts,
        codes=codes,
    )


def iter_paper_runs(path: str | os.PathLike) -> Iterator[PaperRun]:
    """Every row of a ``results.csv`` file, in file order."""
    p = Path(path)
    try:
        fh = p.open(newline="")
    except OSError as exc:
        raise PaperResultsError(f"{p}: cannot read file: {exc.strerror}") from None
    with fh:
        reader = csv.DictReader(fh)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise PaperResultsError(
                f"{p}: not the authors' results.csv (missing columns: {', '.join(missing)})"
            )
        for k, row in enumerate(reader, start=2):
            run = parse_row(row, f"{p}: line {k}")
            yield PaperRun(**{**run.__dict__, "line": k})


def load_paper_runs(path: str | os.PathLike) -> list[PaperRun]:
    return list(iter_paper_runs(path))


def decode_code(code: int, scene: Scene) -> Action:
    """One authors' action code to an :class:`Action` on ``scene``'s object ids."""
    n = len(scene.objects)
    H, W = scene.grid
    ids = scene.ids
    n_stack = n * (n - 1)
    if code < 0:
        raise ValueError(f"negative action code {code}")
    if code < n_stack:
        i, jj = divmod(code, n - 1)
        j = jj if jj < i else jj + 1
        return Action("stack", ids[i], on=ids[j])
    obj, cell = divmod(code - n_stack, H * W)
    if obj >= n:
        raise ValueError(f"action code {code} names object {obj} but the scene has {n}")
    x, y = divmod(cell, W)
    return Action("move", ids[obj], to=(x, y))


def decode_plan(codes: Iterable[int], scene: Scene) -> list[Action]:
    return [decode_code(int(c), scene) for c in codes]


def encode_action(action: Action, scene: Scene) -> int:
    """Inverse of :func:`decode_code`."""
    n = len(scene.objects)
    H, W = scene.grid
    i = scene.index(action.object)
    if action.kind == "stack":
        assert action.on is not None  # a stack always has its base
        j = scene.index(action.on)
        jj = j if j < i else j - 1
        return i * (n - 1) + jj
    assert action.to is not None  # a move always has its cell
    x, y = action.to
    return n * (n - 1) + i * H * W + x * W + y


def scene_key(phi: float, grid: tuple[int, int], n: int, scene_id: int) -> str:
    """The key a scene has in both the authors' folders and their CSV."""
    return f"phi_{phi:g}/g{grid[0]}.{grid[1]}/n{n}#{scene_id}"


def scene_spec(scenes_dir: str | os.PathLike, run: PaperRun) -> str:
    """``load_scene`` spec of the scene a row was run on, under the authors' scenes folder."""
    return f"{Path(scenes_dir) / f'phi_{run.phi:g}' / f'g{run.grid[0]}.{run.grid[1]}' / f'n{run.n}.jsonl'}#{run.scene_id}"
