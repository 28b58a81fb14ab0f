"""Scene files: the project's ``dbrp-scene/1`` and the paper's benchmark format.

Accepted inputs (everything that takes a scene takes all of them):

- ``*.scene.json`` in ``dbrp-scene/1`` (metres);
- one paper scene per ``.json`` file (the authors' ``scene_XXXX.json`` layout);
- the paper's ``.jsonl`` files, one scene per line; ``FILE.jsonl#K`` picks the
  scene whose ``scene_id`` is K (or line K when no scene has that id);
- a directory, read recursively in sorted order.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path

from planning.atomic import write_json_atomic as write_json_atomic  # re-exported
from planning.catalogue import Catalogue, CatalogueError, default_catalogue
from planning.paper_format import PAPER_MOBILE_GRIDS as PAPER_MOBILE_GRIDS  # re-exported
from planning.paper_format import paper_default_mode as paper_default_mode  # re-exported
from planning.paper_format import paper_to_scene
from planning.paper_format import scene_to_paper as scene_to_paper  # re-exported
from planning.scene import MODES, Placement, Scene, SceneError, SceneObject, validate_scene

SCENE_FORMAT = "dbrp-scene/1"
# what an object's cells are: "bodies" (the default) centred on their cells, so an even
# footprint counts one cell wider in the model (planning.scene.model_size); "cells", an
# abstract footprint of exactly those cells (the paper's model)
FOOTPRINTS = ("bodies", "cells")


def _num_pair(value, where: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise SceneError(f"{where}: expected a pair of numbers, got {value!r}")
    try:
        a, b = float(value[0]), float(value[1])
    except (TypeError, ValueError):
        raise SceneError(f"{where}: expected a pair of numbers, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise SceneError(f"{where}: numbers must be finite, got {value!r}")
    return a, b


def _cells(xy: tuple[float, float], res: float) -> tuple[int, int]:
    return int(round(xy[0] / res)), int(round(xy[1] / res))


def scene_from_dict(
    data: dict,
    catalogue: Catalogue | None = None,
    source: str = "<scene>",
    mode: str | None = None,
    validate: bool = True,
) -> Scene:
    """Build a scene from either format's parsed JSON; raise :class:`SceneError` on faults."""
    catalogue = catalogue or default_catalogue()
    if not isinstance(data, dict):
        raise SceneError("expected a JSON object", source=source)
    if data.get("format") == SCENE_FORMAT:
        scene = _from_dbrp(data, catalogue, source)
    elif "grid_size" in data and "objects" in data:
        scene = paper_to_scene(data, catalogue, source)
    elif "format" in data:
        raise SceneError(
            f"unknown format {data['format']!r} (expected {SCENE_FORMAT!r})", source=source
        )
    else:
        raise SceneError(
            f'not a scene: expected "format": "{SCENE_FORMAT}" or the paper\'s keys '
            "(scene_id, grid_size, objects)",
            source=source,
        )
    if mode is not None:
        scene = scene.with_mode(mode)
    if validate:
        validate_scene(scene, catalogue, source=source)
    return scene


def _from_dbrp(data: dict, catalogue: Catalogue, source: str) -> Scene:
    problems: list[str] = []
    table = data.get("table")
    if not isinstance(table, dict):
        raise SceneError("table: missing or not an object", source=source)
    try:
        size = _num_pair(table.get("size"), "table.size")
        res = float(table.get("resolution", 0.01))
        if res <= 0:
            raise SceneError("table.resolution: must be positive")
    except (SceneError, TypeError, ValueError) as exc:
        raise SceneError(str(exc), source=source) from None
    grid = (int(round(size[0] / res)), int(round(size[1] / res)))
    footprints = table.get("footprints", "bodies")
    if footprints not in FOOTPRINTS:
        raise SceneError(
            f"table.footprints: expected one of {', '.join(FOOTPRINTS)}, got {footprints!r}",
            source=source,
        )
    robot = data.get("robot") or {}
    if not isinstance(robot, dict):
        raise SceneError("robot: expected an object", source=source)
    mode = robot.get("mode", "stationary")
    if mode not in MODES:
        raise SceneError(
            f"robot.mode: unknown mode {mode!r} (expected stationary or mobile)", source=source
        )
    home = None
    if robot.get("home") is not None:
        try:
            home = _cells(_num_pair(robot["home"], "robot.home"), res)
        except SceneError as exc:
            raise SceneError(str(exc), source=source) from None
    try:
        cpp = float(robot.get("pick_place_cost", 0.2))
    except (TypeError, ValueError):
        raise SceneError("robot.pick_place_cost: expected a number", source=source) from None
    raw = data.get("objects")
    if not isinstance(raw, list) or not raw:
        raise SceneError("objects: expected a non-empty list", source=source)
    objects = []
    for k, o in enumerate(raw):
        where = f"objects[{k}]"
        if not isinstance(o, dict):
            problems.append(f"{where}: expected an object")
            continue
        oid = o.get("id")
        if not isinstance(oid, str) or not oid:
            problems.append(f'{where}: missing or empty "id"')
            continue
        where = f"object {oid!r}"
        cls = o.get("class")
        if not isinstance(cls, str):
            problems.append(
                f'{where}: missing "class"'
                if cls is None
                else f'{where}: "class" must be a class name, got {cls!r}'
            )
            continue
        try:
            if o.get("size") is not None:
                sz = _num_pair(o["size"], f"{where}.size")
                if min(sz) <= 0:
                    raise SceneError(f"{where}.size: must be positive (metres), got {o['size']!r}")
            else:
                sz = catalogue.get(cls).footprint
            size = (max(1, int(round(sz[0] / res))), max(1, int(round(sz[1] / res))))
            start = _placement(o.get("start"), f"{where}.start", res)
            goal = _placement(o.get("goal"), f"{where}.goal", res)
        except SceneError as exc:
            problems.append(str(exc))
            continue
        except CatalogueError as exc:
            problems.append(f"{where}: {exc}")
            continue
        objects.append(SceneObject(id=oid, cls=cls, size=size, start=start, goal=goal))
    if problems:
        raise SceneError(problems, source=source)
    groups = _groups(data.get("interchangeable"), source)
    meta = {"explicit_home": home is not None}
    return Scene(
        name=str(data.get("name", Path(source).stem)),
        grid=grid,
        objects=tuple(objects),
        resolution=res,
        mode=mode,
        home=home,
        pick_place_cost=cpp,
        metadata=meta,
        interchangeable=groups,
        bodies=footprints == "bodies",
    )


def _groups(raw: object, source: str) -> tuple[tuple[str, ...], ...]:
    """The optional ``"interchangeable": [[ID, ID, ...], ...]`` field (absent: none);
    what the ids must be is checked with the scene (:func:`planning.scene.group_faults`)."""
    if raw is None:
        return ()
    shape = 'interchangeable: expected a list of groups of object ids, e.g. [["fork-1", "fork-2"]]'
    if not isinstance(raw, list):
        raise SceneError(f"{shape}, got {type(raw).__name__}", source=source)
    out = []
    for g, group in enumerate(raw):
        if not isinstance(group, list) or not all(isinstance(i, str) for i in group):
            raise SceneError(
                f"interchangeable[{g}]: expected a list of object ids, got {group!r}", source=source
            )
        out.append(tuple(group))
    return tuple(out)


def _placement(p, where: str, res: float) -> Placement:
    if not isinstance(p, dict):
        raise SceneError(f'{where}: expected {{"at": [x, y]}} or {{"on": ID}}')
    if "on" in p and p["on"] is not None:
        if not isinstance(p["on"], str):
            raise SceneError(f"{where}.on: expected an object id")
        return Placement(on=p["on"])
    if "at" in p:
        return Placement(at=_cells(_num_pair(p["at"], f"{where}.at"), res))
    raise SceneError(f'{where}: expected "at" or "on"')


def _read_json(path: Path) -> object:
    try:
        text = path.read_text()
    except OSError as exc:
        raise SceneError(f"cannot read file: {exc.strerror}", source=str(path)) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(
            f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})", source=str(path)
        ) from None


def _jsonl_entries(path: Path) -> list[tuple[int, dict]]:
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise SceneError(f"cannot read file: {exc.strerror}", source=str(path)) from None
    out = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            out.append((i, json.loads(line)))
        except json.JSONDecodeError as exc:
            raise SceneError(
                f"line {i + 1} is not valid JSON ({exc.msg})", source=str(path)
            ) from None
    return out


def load_scene(
    path: str | os.PathLike, catalogue: Catalogue | None = None, mode: str | None = None
) -> Scene:
    """Load one scene. ``FILE.jsonl#K`` selects a scene of a paper ``.jsonl`` file."""
    spec = str(path)
    selector = None
    if "#" in spec and not Path(spec).exists():
        spec, selector = spec.rsplit("#", 1)
    p = Path(spec)
    if not p.exists():
        raise SceneError("no such file", source=spec)
    if p.is_dir():
        raise SceneError(
            "is a directory; give one scene file (commands that take many accept folders)",
            source=spec,
        )
    if p.suffix == ".jsonl":
        entries = _jsonl_entries(p)
        if selector is None:
            if len(entries) != 1:
                raise SceneError(
                    f"holds {len(entries)} scenes; pick one with {spec}#K", source=spec
                )
            return scene_from_dict(
                entries[0][1], catalogue, f"{spec}#{entries[0][1].get('scene_id', 0)}", mode
            )
        try:
            k = int(selector)
        except ValueError:
            raise SceneError(f"scene selector {selector!r} is not a number", source=spec) from None
        for _, d in entries:
            if isinstance(d, dict) and d.get("scene_id") == k:
                return scene_from_dict(d, catalogue, f"{spec}#{k}", mode)
        if 0 <= k < len(entries):
            return scene_from_dict(entries[k][1], catalogue, f"{spec}#{k}", mode)
        raise SceneError(f"no scene {k} (file has {len(entries)})", source=spec)
    data = _read_json(p)
    if not isinstance(data, dict):
        raise SceneError("expected a JSON object (a scene)", source=spec)
    return scene_from_dict(data, catalogue, spec, mode)


def iter_scene_files(paths: list[str | os.PathLike]) -> Iterator[str]:
    """Every scene spec under the given paths (files, ``.jsonl`` lines, folders)."""
    for raw in paths:
        p = Path(raw)
        if "#" in str(raw) and not p.exists():
            yield str(raw)
        elif p.is_dir():
            for f in sorted(p.rglob("*")):
                if (
                    f.is_file()
                    and (f.suffix == ".jsonl" or f.name.endswith(".json"))
                    and not f.name.endswith(".plan.json")
                ):
                    yield from iter_scene_files([f])
        elif p.suffix == ".jsonl":
            for i, d in _jsonl_entries(p):
                sid = d.get("scene_id", i) if isinstance(d, dict) else i
                yield f"{p}#{sid}"
        else:
            yield str(p)


def iter_scenes(
    paths: list[str | os.PathLike], catalogue: Catalogue | None = None, mode: str | None = None
) -> Iterator[tuple[str, Scene]]:
    for spec in iter_scene_files(paths):
        yield spec, load_scene(spec, catalogue, mode)


# ----------------------------------------------------------------------------- writing


def scene_to_dict(scene: Scene) -> dict:
    """``dbrp-scene/1`` JSON for a scene (positions in metres)."""
    res = scene.resolution

    def m(v: float) -> float:
        return round(v * res, 6)

    def place(p: Placement) -> dict:
        if p.on is not None:
            return {"on": p.on}
        assert p.at is not None  # a placement is on an object or at a cell
        return {"at": [m(p.at[0]), m(p.at[1])]}

    table: dict[str, object] = {"size": [m(scene.grid[0]), m(scene.grid[1])], "resolution": res}
    if not scene.bodies:  # abstract cell footprints (a test's, the paper's): say so
        table["footprints"] = "cells"
    out: dict[str, object] = {
        "format": SCENE_FORMAT,
        "name": scene.name,
        "table": table,
        "robot": {
            "mode": scene.mode,
            "home": [m(scene.home_cell[0]), m(scene.home_cell[1])],
            "pick_place_cost": scene.pick_place_cost,
        },
        "objects": [
            {
                "id": o.id,
                "class": o.cls,
                "size": [m(o.size[0]), m(o.size[1])],
                "start": place(o.start),
                "goal": place(o.goal),
            }
            for o in scene.objects
        ],
    }
    if scene.interchangeable:  # optional: old readers and files are unchanged without it
        out["interchangeable"] = [list(g) for g in scene.interchangeable]
    return out


def save_scene(scene: Scene, path: str | os.PathLike) -> None:
    write_json_atomic(path, scene_to_dict(scene))
