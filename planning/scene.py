"""Scene model: the table, the robot's cost settings, and every object's start and goal.

Positions live on the planner grid (cells of ``resolution`` metres, see
docs/architecture.md "Units and frames"). A placement is either on the table at a cell or
on top of another object; a stacked object's position is its base's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from planning.catalogue import Catalogue, CatalogueError, default_catalogue

MODES = ("stationary", "mobile")


class SceneError(ValueError):
    """A scene is invalid. ``problems`` holds one message per fault."""

    def __init__(self, problems: list[str] | str, source: str | None = None) -> None:
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(prefix + "; ".join(self.problems))


@dataclass(frozen=True)
class Placement:
    """On the table at cell ``at`` or on top of object ``on`` (exactly one is set)."""

    at: tuple[int, int] | None = None
    on: str | None = None

    @property
    def on_table(self) -> bool:
        return self.on is None

    def describe(self) -> str:
        return f"on {self.on}" if self.on is not None else f"at {self.at}"


@dataclass(frozen=True)
class SceneObject:
    id: str
    cls: str
    size: tuple[int, int]
    start: Placement
    goal: Placement


@dataclass(frozen=True)
class Scene:
    """A rearrangement task. Grid is ``(H, W)`` cells; ``home`` is a cell."""

    name: str
    grid: tuple[int, int]
    objects: tuple[SceneObject, ...]
    resolution: float = 0.01
    mode: str = "stationary"
    home: tuple[int, int] | None = None
    pick_place_cost: float = 0.2
    metadata: dict = field(default_factory=dict, compare=False)
    # groups of identical objects whose goals may be filled in any order
    # (planning/interchange.py; docs/architecture.md "Interchangeable objects")
    interchangeable: tuple[tuple[str, ...], ...] = ()
    # the objects are bodies centred on their cells (a scene in metres: a dbrp-scene/1
    # file, a kitchen draw, perception's reading), not abstract footprints of cells (the
    # paper's scenes): the model then counts an even footprint one cell wider
    # (:func:`model_size`; docs/architecture.md, "Units and frames")
    bodies: bool = False

    def model_size(self, obj: SceneObject) -> tuple[int, int]:
        """The cells ``obj`` covers in the planner's model (:func:`model_size`)."""
        return model_size(obj.size) if self.bodies else obj.size

    def __post_init__(self) -> None:
        if self.home is None:
            object.__setattr__(self, "home", default_home(self.grid, self.mode))

    @property
    def home_cell(self) -> tuple[int, int]:
        """The robot's home cell (``__post_init__`` always sets ``home``)."""
        assert self.home is not None
        return (self.home[0], self.home[1])

    @property
    def ids(self) -> list[str]:
        return [o.id for o in self.objects]

    def index(self, obj_id: str) -> int:
        for i, o in enumerate(self.objects):
            if o.id == obj_id:
                return i
        raise KeyError(obj_id)

    def obj(self, obj_id: str) -> SceneObject:
        return self.objects[self.index(obj_id)]

    def with_mode(self, mode: str) -> Scene:
        """The same scene under another robot mode (home moves to that mode's default
        unless the scene set one explicitly)."""
        if mode not in MODES:
            raise SceneError(f"unknown robot mode {mode!r} (expected one of {', '.join(MODES)})")
        explicit = self.metadata.get("explicit_home", False)
        home = self.home if explicit else default_home(self.grid, mode)
        return replace(self, mode=mode, home=home)

    def cell_to_m(self, cell: tuple[float, float]) -> tuple[float, float]:
        return (round(cell[0] * self.resolution, 6), round(cell[1] * self.resolution, 6))

    def m_to_cell(self, xy: tuple[float, float]) -> tuple[int, int]:
        return (int(round(xy[0] / self.resolution)), int(round(xy[1] / self.resolution)))


def default_home(grid: tuple[int, int], mode: str) -> tuple[int, int]:
    """Stationary home is the table centre, mobile home the middle of edge x = 0
    (docs/architecture.md "Cost")."""
    h, w = grid
    if mode == "mobile":
        return (0, (w - 1) // 2)
    return ((h - 1) // 2, (w - 1) // 2)


def model_size(size: tuple[int, int]) -> tuple[int, int]:
    """The cells a body of ``size`` cells covers in the planner's model: an even count
    grows by one. A footprint's cells run from ``centre - size // 2`` for ``size`` cells,
    so an even one is half a cell off a body centred on the cell: a 4-cell spoon at cell
    68 is counted on cells 66-69 while it reaches from 66 to 70 (cell centres), and a
    basket set right beside it in the model lands 5 mm on it. With the extra cell the
    model covers every cell the body reaches into."""
    return (size[0] + 1 - size[0] % 2, size[1] + 1 - size[1] % 2)


def footprint_bounds(centre: tuple[int, int], size: tuple[int, int]) -> tuple[int, int, int, int]:
    """Inclusive cell bounds ``(x0, x1, y0, y1)`` of a footprint centred on ``centre``."""
    x0 = centre[0] - size[0] // 2
    y0 = centre[1] - size[1] // 2
    return x0, x0 + size[0] - 1, y0, y0 + size[1] - 1


def _overlap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return not (a[1] < b[0] or b[1] < a[0] or a[3] < b[2] or b[3] < a[2])


def resolve_positions(scene: Scene, which: str) -> dict[str, tuple[int, int]]:
    """Cell of every object in the start or goal arrangement (stacked objects take their
    root's cell). Assumes the arrangement is acyclic and every ``on`` is known."""
    placements = {o.id: getattr(o, which) for o in scene.objects}
    out: dict[str, tuple[int, int]] = {}

    def root(oid: str, depth: int = 0) -> tuple[int, int]:
        if oid in out:
            return out[oid]
        p = placements[oid]
        if p.on is None:
            assert p.at is not None
            out[oid] = p.at
        else:
            if depth > len(placements):
                raise SceneError(f"object {oid!r}: stacking cycle in {which}")
            out[oid] = root(p.on, depth + 1)
        return out[oid]

    for oid in placements:
        root(oid)
    return out


def check_arrangement(scene: Scene, which: str, catalogue: Catalogue) -> list[str]:
    """All faults of the start or goal arrangement, one message each."""
    problems: list[str] = []
    ids = {o.id for o in scene.objects}
    h, w = scene.grid
    carriers: dict[str, str] = {}
    by_id = {o.id: o for o in scene.objects}
    for o in scene.objects:
        p: Placement = getattr(o, which)
        if p.on is not None:
            if p.on not in ids:
                problems.append(f"object {o.id!r}: {which} is on unknown object {p.on!r}")
                continue
            if p.on == o.id:
                problems.append(f"object {o.id!r}: {which} is on itself")
                continue
            base = by_id[p.on]
            try:
                if not catalogue.can_stack(o.cls, base.cls):
                    problems.append(
                        f"object {o.id!r}: unstable stack in {which}: a {o.cls} may not stand "
                        f"on a {base.cls} ({base.id!r})"
                    )
            except CatalogueError:
                pass  # reported as unknown class below
            if p.on in carriers:
                problems.append(
                    f"object {p.on!r}: two objects on one base in {which} "
                    f"({carriers[p.on]!r} and {o.id!r})"
                )
            else:
                carriers[p.on] = o.id
        elif p.at is None:
            problems.append(f"object {o.id!r}: {which} has neither a position nor a base")
        else:
            x0, x1, y0, y1 = footprint_bounds(p.at, scene.model_size(o))
            if x0 < 0 or y0 < 0 or x1 > h - 1 or y1 > w - 1:
                problems.append(
                    f"object {o.id!r}: footprint off the table in {which} "
                    f"(cells x {x0}..{x1}, y {y0}..{y1}; table is {h}x{w})"
                )
    # cycles
    for o in scene.objects:
        seen = [o.id]
        cur = getattr(o, which).on
        while cur is not None and cur in by_id:
            if cur in seen:
                if cur == o.id:
                    problems.append(
                        f"object {o.id!r}: stacking cycle in {which} ({' -> '.join(seen + [cur])})"
                    )
                break
            seen.append(cur)
            cur = getattr(by_id[cur], which).on
    # overlaps between table-level stacks (a stack is as wide as its widest member)
    if problems:
        return problems
    table = stack_bounds(scene, which)
    for rid, b in table:
        if b != footprint_bounds(getattr(by_id[rid], which).at, scene.model_size(by_id[rid])) and (
            b[0] < 0 or b[2] < 0 or b[1] > h - 1 or b[3] > w - 1
        ):
            problems.append(
                f"object {rid!r}: its stack in {which} reaches off the table "
                f"(a wider object stands on it)"
            )
    for i in range(len(table)):
        for j in range(i + 1, len(table)):
            if _overlap(table[i][1], table[j][1]):
                problems.append(
                    f"objects {table[i][0]!r} and {table[j][0]!r}: "
                    f"overlapping footprints in {which}"
                )
    return problems


def stack_bounds(scene: Scene, which: str) -> list[tuple[str, tuple[int, int, int, int]]]:
    """Each table-level stack of the ``start`` or ``goal`` arrangement: its root's id and
    its inclusive cell bounds (:func:`footprint_bounds`), a stack being as wide as its
    widest member. Assumes every ``on`` is known; :class:`SceneError` on a stacking
    cycle (as :func:`resolve_positions`)."""
    by_id = {o.id: o for o in scene.objects}
    roots: dict[str, list[SceneObject]] = {}
    for o in scene.objects:
        r, depth = o, 0
        while getattr(r, which).on is not None:
            depth += 1
            if depth > len(by_id):
                raise SceneError(f"object {o.id!r}: stacking cycle in {which}")
            r = by_id[getattr(r, which).on]
        roots.setdefault(r.id, []).append(o)
    out = []
    for rid, members in roots.items():
        sizes = [scene.model_size(m) for m in members]
        size = (max(z[0] for z in sizes), max(z[1] for z in sizes))
        out.append((rid, footprint_bounds(getattr(by_id[rid], which).at, size)))
    return out


def group_faults(scene: Scene) -> list[str]:
    """Every fault of ``scene.interchangeable``, each naming the group and the object."""
    problems: list[str] = []
    by_id = {o.id: o for o in scene.objects}
    owner: dict[str, int] = {}
    for g, group in enumerate(scene.interchangeable):
        where = f"interchangeable[{g}]"
        if len(group) < 2:
            problems.append(f"{where}: a group needs at least two object ids, got {list(group)}")
        first = None
        for oid in group:
            if oid not in by_id:
                problems.append(f"{where}: unknown object {oid!r}")
                continue
            if oid in owner:
                again = "twice in this group" if owner[oid] == g else f"also in [{owner[oid]}]"
                problems.append(f"{where}: object {oid!r} is {again}")
                continue
            owner[oid] = g
            o = by_id[oid]
            if first is None:
                first = o
            elif o.cls != first.cls:
                problems.append(
                    f"{where}: object {oid!r} is a {o.cls}, {first.id!r} a {first.cls} "
                    "(only objects of one class are interchangeable)"
                )
            elif o.size != first.size:
                problems.append(
                    f"{where}: object {oid!r} has footprint {o.size} cells, {first.id!r} "
                    f"{first.size} (a turned duplicate is not interchangeable)"
                )
    return problems


# cells a table may have: 2 m x 4 m at 2 mm (the planner keeps free-space maps of the grid
# per state; at 0.1 mm a 1.5 m table would need gigabytes)
MAX_GRID_CELLS = 2_000_000


def check_scene(scene: Scene, catalogue: Catalogue | None = None) -> list[str]:
    """Every fault in a scene, each named by object and field; empty when valid."""
    catalogue = catalogue or default_catalogue()
    problems: list[str] = []
    h, w = scene.grid
    if h < 1 or w < 1:
        problems.append(f"table: grid must be positive, got {h}x{w}")
    elif h * w > MAX_GRID_CELLS:
        problems.append(
            f"table.resolution: {scene.resolution:g} m makes a grid of {h} x {w} cells, more "
            f"than the {MAX_GRID_CELLS:,} the planner's free-space maps hold: use a coarser "
            "resolution (0.01 m is the catalogue's)"
        )
    if scene.mode not in MODES:
        problems.append(f"robot.mode: unknown mode {scene.mode!r} (expected stationary or mobile)")
    if scene.home is not None and h >= 1 and w >= 1:
        hx, hy = scene.home
        if not (-h / 2 <= hx <= 1.5 * h and -w / 2 <= hy <= 1.5 * w):  # a typo, not a robot
            x, y = scene.cell_to_m(scene.home)
            problems.append(
                f"robot.home: ({x:g}, {y:g}) m lies more than half a table away from the "
                f"{h * scene.resolution:g} x {w * scene.resolution:g} m table"
            )
    if scene.pick_place_cost < 0:
        problems.append("robot.pick_place_cost: must not be negative")
    seen: set[str] = set()
    for o in scene.objects:
        if o.id in seen:
            problems.append(f"object {o.id!r}: duplicate id")
        seen.add(o.id)
        if o.cls not in catalogue.classes:
            problems.append(
                f"object {o.id!r}: unknown class {o.cls!r} (known: {', '.join(catalogue.names)})"
            )
        if o.size[0] < 1 or o.size[1] < 1:
            problems.append(f"object {o.id!r}: size must be at least one cell, got {o.size}")
    if problems:
        return problems
    problems += check_arrangement(scene, "start", catalogue)
    problems += check_arrangement(scene, "goal", catalogue)
    problems += group_faults(scene)
    return problems


def validate_scene(
    scene: Scene, catalogue: Catalogue | None = None, source: str | None = None
) -> Scene:
    """Raise :class:`SceneError` listing every fault; return the scene when valid."""
    problems = check_scene(scene, catalogue)
    if problems:
        raise SceneError(problems, source=source or scene.name)
    return scene
