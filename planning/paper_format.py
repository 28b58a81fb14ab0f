"""The paper's benchmark scene format (cells, integer labels, ``*_base_id`` stacks) to
and from :class:`~planning.scene.Scene`; ``planning.scene_io`` reads and writes the
files and re-exports these (``docs/architecture.md``, File formats)."""

from __future__ import annotations

from pathlib import Path

from planning.catalogue import Catalogue, CatalogueError, default_catalogue
from planning.numbers import is_whole
from planning.scene import Placement, Scene, SceneError, SceneObject

PAPER_MOBILE_GRIDS = {(101, 201), (100, 200)}


def paper_default_mode(grid: tuple[int, int]) -> str:
    """The paper's mobile sets are the 1 m x 2 m tables; everything else is stationary."""
    return "mobile" if tuple(grid) in PAPER_MOBILE_GRIDS else "stationary"


# ----------------------------------------------------------------------------- reading


def paper_to_scene(data: dict, catalogue: Catalogue, source: str) -> Scene:
    """A scene from one entry of the paper's benchmark JSON (``source`` names it in errors)."""
    try:
        grid = _int_pair(data.get("grid_size"), "grid_size", "[H, W] in cells")
    except SceneError as exc:
        raise SceneError(str(exc), source=source) from None
    raw = data.get("objects")
    if not isinstance(raw, list) or not raw:
        raise SceneError("objects: expected a non-empty list", source=source)
    problems: list[str] = []
    parsed = []
    for k, o in enumerate(raw):
        where = f"objects[{k}]"
        if not isinstance(o, dict):
            problems.append(f"{where}: expected an object, got {o!r}")
            continue
        try:
            oid = _whole(o.get("object_id", k), "object_id")
            label = _whole(o.get("label"), "label")
            cls = catalogue.by_label(label).name
            size = _int_pair(o.get("size"), "size", "[h, w] in cells")
            ip = _int_pair(o.get("initial_pos"), "initial_pos", "a cell [row, col]")
            tp = _int_pair(o.get("target_pos"), "target_pos", "a cell [row, col]")
            ib = _base(o.get("initial_base_id"), "initial_base_id")
            tb = _base(o.get("target_base_id"), "target_base_id")
            parsed.append((oid, cls, size, ip, tp, ib, tb))
        except CatalogueError as exc:
            problems.append(f"{where}: {exc}")
        except SceneError as exc:
            problems.append(f"{where}: {exc}")
    if problems:
        raise SceneError(problems, source=source)
    parsed.sort(key=lambda t: t[0])
    names = {p[0]: f"{p[1]}-{p[0]}" for p in parsed}

    def place(pos, base, field_name, oid) -> Placement:
        if base is None:
            return Placement(at=pos)
        if int(base) not in names:
            raise SceneError(
                f"object {names[oid]!r}: {field_name} names unknown object {base!r}", source=source
            )
        return Placement(on=names[int(base)])

    objects = tuple(
        SceneObject(
            id=names[oid],
            cls=cls,
            size=(size[0], size[1]),
            start=place(ip, ib, "initial_base_id", oid),
            goal=place(tp, tb, "target_base_id", oid),
        )
        for oid, cls, size, ip, tp, ib, tb in parsed
    )
    sid = data.get("scene_id")
    name = f"{Path(source.split('#')[0]).stem}#{sid}" if sid is not None else Path(source).stem
    meta = {"paper": True, "scene_id": sid, "phi": data.get("phi"), "explicit_home": False}
    return Scene(
        name=name,
        grid=grid,
        objects=objects,
        resolution=0.01,
        mode=paper_default_mode(grid),
        pick_place_cost=0.2,
        metadata=meta,
    )


def _whole(value, name: str) -> int:
    """A whole number field (``3`` or ``3.0``; not ``true``, ``"3"`` or ``3.5``)."""
    if not is_whole(value):
        raise SceneError(f"{name}: expected a whole number, got {value!r}")
    return int(value)


def _int_pair(value, name: str, what: str) -> tuple[int, int]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise SceneError(f"{name}: expected {what}, got {value!r}")
    if not (is_whole(value[0]) and is_whole(value[1])):
        raise SceneError(f"{name}: expected {what}, got {value!r}")
    return int(value[0]), int(value[1])


def _base(value, name: str) -> int | None:
    return None if value is None else _whole(value, name)


def scene_to_paper(scene: Scene, catalogue: Catalogue | None = None, scene_id: int = 0) -> dict:
    """The paper's benchmark JSON for a scene (cells; stacked objects carry their root's cell)."""
    from planning.scene import resolve_positions

    catalogue = catalogue or default_catalogue()
    idx = {o.id: i for i, o in enumerate(scene.objects)}
    sp, gp = resolve_positions(scene, "start"), resolve_positions(scene, "goal")
    objs = []
    for i, o in enumerate(scene.objects):
        objs.append(
            {
                "object_id": i,
                "label": catalogue.get(o.cls).label,
                "size": list(o.size),
                "initial_pos": list(sp[o.id]),
                "target_pos": list(gp[o.id]),
                "initial_base_id": idx[o.start.on] if o.start.on else None,
                "target_base_id": idx[o.goal.on] if o.goal.on else None,
            }
        )
    area = sum(o.size[0] * o.size[1] for o in scene.objects)
    return {
        "scene_id": scene_id,
        "phi": area / (scene.grid[0] * scene.grid[1]),
        "num_objects": len(objs),
        "grid_size": list(scene.grid),
        "objects": objs,
    }
