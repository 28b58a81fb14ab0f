"""Top-down map of one arrangement, drawn in terminal cells (no Textual here).

Each object gets a one-letter key; its footprint is filled with the key in its
class colour, an object standing on another shows as ``key/base`` at the base's
centre, and cells claimed twice (overlap) or off the table show ``!`` in red.
``x`` runs left to right, ``y`` bottom to top.
"""

from __future__ import annotations

import string
from dataclasses import dataclass

from rich.text import Text

from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Scene

KEYS = string.ascii_uppercase + string.ascii_lowercase + string.digits


@dataclass(frozen=True)
class MapItem:
    id: str
    cls: str
    x: float  # footprint centre, metres
    y: float
    w: float
    h: float
    on: str | None = None


def keys_for(ids: list[str]) -> dict[str, str]:
    return {oid: KEYS[i % len(KEYS)] for i, oid in enumerate(ids)}


def render_map(
    items: list[MapItem],
    table: tuple[float, float],
    cols: int,
    rows: int,
    keys: dict[str, str] | None = None,
    highlight: frozenset[str] = frozenset(),
    catalogue: Catalogue | None = None,
) -> Text:
    """The map as ``rows`` lines of ``cols`` characters plus a frame."""
    catalogue = catalogue or default_catalogue()
    keys = keys or keys_for([i.id for i in items])
    cols, rows = max(4, cols), max(3, rows)
    sx, sy = table[0] / cols, table[1] / rows
    grid: list[list[tuple[str, str]]] = [
        [("·", "grey30") for _ in range(cols)] for _ in range(rows)
    ]
    owner: dict[tuple[int, int], str] = {}

    def colour(cls: str) -> str:
        try:
            return catalogue.get(cls).colour
        except ValueError:
            return "magenta"

    by_id = {i.id: i for i in items}

    def overlap(a: MapItem, b: MapItem) -> bool:
        """True overlap in metres (a shared terminal cell alone is only coarse drawing)."""
        return (abs(a.x - b.x) * 2 < a.w + b.w - 1e-9) and (abs(a.y - b.y) * 2 < a.h + b.h - 1e-9)

    for it in items:
        if it.on is not None and it.on in by_id:
            continue
        c0 = int((it.x - it.w / 2) / sx + 1e-9)
        c1 = int((it.x + it.w / 2) / sx - 1e-9)
        r0 = int((it.y - it.h / 2) / sy + 1e-9)
        r1 = int((it.y + it.h / 2) / sy - 1e-9)
        off = c0 < 0 or r0 < 0 or c1 >= cols or r1 >= rows
        style = f"bold {colour(it.cls)}" + (" reverse" if it.id in highlight else "")
        for r in range(max(0, r0), min(rows, r1 + 1)):
            for c in range(max(0, c0), min(cols, c1 + 1)):
                rr = rows - 1 - r
                if off or ((rr, c) in owner and overlap(by_id[owner[(rr, c)]], it)):
                    grid[rr][c] = ("!", "bold red reverse")
                else:
                    grid[rr][c] = (keys.get(it.id, "?"), style)
                owner[(rr, c)] = it.id
    # stacked objects: write "child/base" chains at the base's centre
    for it in items:
        if it.on is None or it.on not in by_id:
            continue
        base = by_id[it.on]
        while base.on is not None and base.on in by_id:
            base = by_id[base.on]
        c = min(cols - 1, max(0, int(base.x / sx)))
        rr = rows - 1 - min(rows - 1, max(0, int(base.y / sy)))
        depth = 0
        cur = it
        while cur.on is not None and cur.on in by_id and depth < len(items):
            cur = by_id[cur.on]
            depth += 1
        col = c + depth
        if 0 <= col < cols:
            style = f"bold {colour(it.cls)} on grey15" + (" reverse" if it.id in highlight else "")
            grid[rr][col] = (keys.get(it.id, "?"), style)
    out = Text()
    out.append("┌" + "─" * cols + "┐\n", style="grey50")
    for line in grid:
        out.append("│", style="grey50")
        for ch, st in line:
            out.append(ch, style=st)
        out.append("│\n", style="grey50")
    out.append("└" + "─" * cols + "┘", style="grey50")
    return out


def legend(items: list[MapItem], keys: dict[str, str], width: int = 80) -> Text:
    out = Text()
    line = 0
    for it in items:
        part = (
            f"{keys.get(it.id, '?')} {it.id}"
            + (f" on {keys.get(it.on, '?')}" if it.on else "")
            + " "
        )
        if line and line + len(part) > width:
            out.append("\n")
            line = 0
        out.append(part)
        line += len(part)
    return out


def items_from_scene(
    scene: Scene, positions: dict[str, tuple[int, int]], bases: dict[str, str | None]
) -> list[MapItem]:
    """Map items for a planner state: cells of every object and who stands on whom."""
    res = scene.resolution
    return [
        MapItem(
            o.id,
            o.cls,
            positions[o.id][0] * res,
            positions[o.id][1] * res,
            o.size[0] * res,
            o.size[1] * res,
            bases.get(o.id),
        )
        for o in scene.objects
    ]


def before_after(
    scene: Scene,
    actions: list,
    k: int,
    cols: int = 16,
    rows: int = 5,
    title: str = "",
    skipped: frozenset[int] = frozenset(),
) -> Text:
    """The arrangement before and after action ``k`` of ``actions`` from ``scene``'s
    start, the moved object highlighted: the one drawing the Plan and Execute screens
    share (``title`` names the action, e.g. ``step 3``; default ``k + 1``). ``skipped``:
    the indices of steps skipped on Execute: their actions are left out, as the belief
    (the look, the goal check) leaves them out; where the rest no longer replays without
    them, the plan's own arrangement is drawn and the title says so."""
    from planning.scene import resolve_positions
    from planning.validate import PlanError, replay

    k = max(0, min(k, len(actions) - 1))
    kept = [i for i in range(k + 1) if i not in skipped]
    note = ""
    try:
        rp = replay(scene, [actions[i] for i in kept], require_goal=False)
        states = {i: j for j, i in enumerate(kept)}
    except PlanError:
        rp = replay(scene, actions[: k + 1], require_goal=False)
        states, note = {i: i for i in range(k + 1)}, " (as planned: the skip breaks the rest)"
    start = (resolve_positions(scene, "start"), {o.id: o.start.on for o in scene.objects})

    def after_step(i: int) -> tuple[dict, dict]:
        """The arrangement once steps 0..i are through (skipped ones left out)."""
        done = [j for j in range(i + 1) if j in states]
        if not done:
            return start
        j = states[done[-1]]
        return rp.positions[j], rp.bases[j]

    pos_b, bas_b = after_step(k - 1) if k > 0 else start
    pos_a, bas_a = (pos_b, bas_b) if k in skipped else after_step(k)  # skipped: as before
    keys = keys_for(scene.ids)
    table = (scene.grid[0] * scene.resolution, scene.grid[1] * scene.resolution)
    mover = frozenset([actions[k].object])
    name = title or f"{k + 1}"
    before = render_map(items_from_scene(scene, pos_b, bas_b), table, cols, rows, keys, mover)
    after = render_map(items_from_scene(scene, pos_a, bas_a), table, cols, rows, keys, mover)
    out = Text(f"before {name}{note}", style="bold")
    out.append("\n").append_text(before).append("\n")
    label = f"after {name}" + (" (skipped: not done, the belief as before)" if k in skipped else "")
    out.append(label, style="bold").append("\n").append_text(after)
    return out
