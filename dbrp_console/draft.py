"""The editable pair of arrangements the operator corrects before planning.

Detections (or a scene file) give two object lists, *initial* and *target*,
each in table metres. The operator fixes classes, positions and sizes, adds and
deletes objects, re-pairs initial with target objects and edits stack
relations. :meth:`Draft.problems` says, after every change, why the pair is not
yet a valid :class:`planning.scene.Scene`; :meth:`Draft.to_scene` builds it.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import asdict, dataclass, field, replace

from dbrp_console.wording import article
from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Placement, Scene, SceneObject, check_scene, resolve_positions
from planning.separate import separate

WHICH = ("initial", "target")
EDITABLE = ("cls", "x", "y", "w", "h")
LOW_CONFIDENCE = 0.8  # below this, the Correct screen lists an object first and flags it


class DraftError(ValueError):
    """An edit was refused; the message names the arrangement, object and field."""


@dataclass
class DraftObject:
    """One object as seen in one arrangement. ``x, y`` are the footprint centre in
    metres (for a stacked object: its base's); ``w, h`` the footprint."""

    id: str
    cls: str
    x: float
    y: float
    w: float
    h: float
    on: str | None = None
    confidence: float | None = None  # None: given directly (scene file, operator)
    source: str = "file"
    # what perception said about it (None where it did not come from a detector)
    class_scores: dict[str, float] | None = None
    match_confidence: float | None = None  # how sure the initial-target match is
    relation_confidence: float | None = None  # how sure what it stands on is
    detected: dict | None = None  # the detector's own values (cls, x, y, on), never edited

    def flags(self, low: float) -> list[str]:
        """Why the operator should check this object first (empty: nothing below ``low``)."""
        out = []
        if self.class_scores:
            top = sorted(self.class_scores.items(), key=lambda kv: -kv[1])
            if top[0][1] < low:
                alt = f" (or {top[1][0]} {top[1][1]:.2f})" if len(top) > 1 else ""
                out.append(f"class {top[0][1]:.2f}{alt}")
        if self.match_confidence is not None and self.match_confidence < low:
            out.append(f"match {self.match_confidence:.2f}")
        if self.relation_confidence is not None and self.relation_confidence < low:
            what = f"on {self.on}" if self.on else "on the table"
            out.append(f"relation {what} {self.relation_confidence:.2f}")
        score = (self.detected or {}).get("score")
        if score is not None and score < low:
            out.append(f"detection {score:.2f}")
        elif not out and self.confidence is not None and self.confidence < low:
            out.append(f"confidence {self.confidence:.2f}")
        return out


@dataclass
class Draft:
    name: str
    table: tuple[float, float]
    resolution: float
    mode: str
    home: tuple[float, float] | None
    pick_place_cost: float
    initial: list[DraftObject] = field(default_factory=list)
    target: list[DraftObject] = field(default_factory=list)
    pairs: dict[str, str] = field(default_factory=dict)  # initial id -> target id
    # the objects are bodies centred on their cells (planning.scene.Scene.bodies): true
    # for every table the console sees; a "cells" scene file opened here keeps its model
    bodies: bool = True

    # ------------------------------------------------------------------ building

    @classmethod
    def from_scene(
        cls, scene: Scene, source: str = "file", confidence: float | None = None
    ) -> Draft:
        """Both arrangements of a scene; ids pair with themselves."""
        res = scene.resolution
        home = scene.home if scene.metadata.get("explicit_home") else None
        d = cls(
            name=scene.name,
            table=(scene.grid[0] * res, scene.grid[1] * res),
            resolution=res,
            mode=scene.mode,
            home=None if home is None else scene.cell_to_m(home),
            pick_place_cost=scene.pick_place_cost,
            bodies=scene.bodies,
        )
        for which, attr in (("initial", "start"), ("target", "goal")):
            cells = resolve_positions(scene, attr)
            objs = getattr(d, which)
            for o in scene.objects:
                x, y = scene.cell_to_m(cells[o.id])
                objs.append(
                    DraftObject(
                        o.id,
                        o.cls,
                        x,
                        y,
                        round(o.size[0] * res, 6),
                        round(o.size[1] * res, 6),
                        getattr(o, attr).on,
                        confidence,
                        source,
                    )
                )
        d.pairs = {o.id: o.id for o in scene.objects}
        return d

    def flagged(self, which: str, low: float = LOW_CONFIDENCE) -> list[tuple[DraftObject, list]]:
        """Each object of one arrangement with its flags, flagged ones first (least
        confident first), then the rest in their order: what the operator checks first."""
        objs = self.arrangement(which)
        rows = [(o, o.flags(low)) for o in objs]
        flagged = sorted(
            (r for r in rows if r[1]),
            key=lambda r: r[0].confidence if r[0].confidence is not None else 1.0,
        )
        return flagged + [r for r in rows if not r[1]]

    def arrangement(self, which: str) -> list[DraftObject]:
        if which not in WHICH:
            raise DraftError(f"unknown arrangement {which!r} (expected initial or target)")
        return getattr(self, which)

    def find(self, which: str, oid: str) -> DraftObject:
        for o in self.arrangement(which):
            if o.id == oid:
                return o
        raise DraftError(f"{which}: no object {oid!r}")

    # ------------------------------------------------------------------ checks

    def problems(self, catalogue: Catalogue | None = None) -> list[str]:
        """Every reason the draft is not a valid scene yet, one message each."""
        catalogue = catalogue or default_catalogue()
        out = self._pairing_problems()
        if out:
            return out
        scene = self._build(catalogue)
        return [_rename(p) for p in check_scene(scene, catalogue)]

    def separate_overlaps(self, catalogue: Catalogue | None = None) -> list[str]:
        """Move apart table-level stacks that a reading put a cell or two into each other
        (``planning.separate``, the same mending the closed loop and the pipeline
        benchmark apply), and say what moved, a sentence per move. A moved root lands on
        its new cell's centre and what stands on it comes along. Nothing is done while
        the pairing itself is broken or stacks form a cycle; deeper overlaps are left
        for :meth:`problems`."""
        if self._pairing_problems():
            return []
        catalogue = catalogue or default_catalogue()
        notes: list[str] = []
        for which, arrangement in (("start", "initial"), ("goal", "target")):
            scene = self._build(catalogue)
            mended, said = separate(scene, which)
            if not said:
                continue
            before = {o.id: getattr(o, which) for o in scene.objects}
            # the scene names objects by their initial ids; the target's may differ
            name = {i: i if which == "start" else self.pairs.get(i, i) for i in before}
            for o in mended.objects:
                old, new = before[o.id], getattr(o, which)
                if new.at is None or new.at == old.at:
                    continue
                d = self.find(arrangement, name[o.id])
                d.x = round(new.at[0] * self.resolution, 6)
                d.y = round(new.at[1] * self.resolution, 6)
                self._carry(arrangement, d.id)
            ids = re.compile(
                r"(?<![\w-])("
                + "|".join(re.escape(i) for i in sorted(before, key=len, reverse=True))
                + r")(?![\w-])"
            )
            notes += [_rename(ids.sub(lambda m, n=name: n[m.group(1)], t)) for t in said]
        return notes

    def _pairing_problems(self) -> list[str]:
        """What keeps the draft from being built into a scene at all: pairs and bases."""
        out: list[str] = []
        tgt = {o.id: o for o in self.target}
        paired_targets = set(self.pairs.values())
        for o in self.initial:
            t = self.pairs.get(o.id)
            if t is None:
                out.append(f"initial object {o.id!r}: unpaired (no target object)")
            elif t not in tgt:
                out.append(f"initial object {o.id!r}: paired with unknown target object {t!r}")
            elif tgt[t].cls != o.cls:
                out.append(
                    f"initial object {o.id!r}: class {o.cls} but its target {t!r} is "
                    f"{article(tgt[t].cls)}"
                )
        for o in self.target:
            if o.id not in paired_targets:
                out.append(f"target object {o.id!r}: unpaired (no initial object)")
        for which in WHICH:
            ids = {o.id for o in self.arrangement(which)}
            for o in self.arrangement(which):
                if o.on is not None and o.on not in ids:
                    out.append(f"{which} object {o.id!r}: stands on unknown object {o.on!r}")
        return out

    def to_scene(self, catalogue: Catalogue | None = None) -> Scene:
        """The validated scene; :class:`DraftError` listing every problem otherwise."""
        problems = self.problems(catalogue)
        if problems:
            raise DraftError("; ".join(problems))
        return self._build(catalogue or default_catalogue())

    def _build(self, catalogue: Catalogue) -> Scene:
        res = self.resolution
        back = {t: i for i, t in self.pairs.items()}
        tgt = {o.id: o for o in self.target}

        def cell(x: float, y: float) -> tuple[int, int]:
            return (int(round(x / res)), int(round(y / res)))

        objects = []
        for o in self.initial:
            t = tgt[self.pairs[o.id]]
            start = Placement(on=o.on) if o.on else Placement(at=cell(o.x, o.y))
            goal = Placement(on=back.get(t.on, t.on)) if t.on else Placement(at=cell(t.x, t.y))
            size = (max(1, int(round(o.w / res))), max(1, int(round(o.h / res))))
            objects.append(SceneObject(o.id, o.cls, size, start, goal))
        grid = (int(round(self.table[0] / res)), int(round(self.table[1] / res)))
        home = cell(*self.home) if self.home is not None else None
        return Scene(
            name=self.name,
            grid=grid,
            objects=tuple(objects),
            resolution=res,
            mode=self.mode,
            home=home,
            pick_place_cost=self.pick_place_cost,
            metadata={"explicit_home": home is not None},
            bodies=self.bodies,
        )

    # ------------------------------------------------------------------ edits
    # Each edit either applies and returns a one-line description for the log,
    # or raises DraftError and leaves the draft as it was.

    def set_field(
        self, which: str, oid: str, name: str, value: str, catalogue: Catalogue | None = None
    ) -> str:
        catalogue = catalogue or default_catalogue()
        o = self.find(which, oid)
        if name == "cls":
            value = value.strip()
            if value not in catalogue.classes:
                raise DraftError(
                    f"{which} object {oid!r}: class: unknown class {value!r} "
                    f"(known: {', '.join(catalogue.names)})"
                )
            old = o.cls
            o.cls = value
            return f"{which} {oid}: class {old} -> {value}"
        if name in ("x", "y", "w", "h"):
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise DraftError(
                    f"{which} object {oid!r}: {name}: expected a number in metres, got {value!r}"
                ) from None
            if not math.isfinite(v) or (name in ("w", "h") and v <= 0):
                raise DraftError(
                    f"{which} object {oid!r}: {name}: must be a finite "
                    f"{'positive ' if name in ('w', 'h') else ''}number, got {value!r}"
                )
            if name in ("x", "y") and o.on is not None:
                raise DraftError(
                    f"{which} object {oid!r}: {name}: it stands on {o.on!r}; "
                    "remove the stack relation to place it on the table"
                )
            old = getattr(o, name)
            setattr(o, name, round(v, 6))
            if name in ("x", "y"):
                self._carry(which, oid)
            return f"{which} {oid}: {name} {old:g} -> {v:g}"
        raise DraftError(
            f"{which} object {oid!r}: field {name!r} cannot be edited (editable: class, x, y, w, h)"
        )

    def _carry(self, which: str, base: str) -> None:
        """Objects stacked on a moved base take its position."""
        b = self.find(which, base)
        for o in self.arrangement(which):
            if o.on == base:
                o.x, o.y = b.x, b.y
                self._carry(which, o.id)

    def add(self, which: str, obj: DraftObject, catalogue: Catalogue | None = None) -> str:
        catalogue = catalogue or default_catalogue()
        objs = self.arrangement(which)
        if not obj.id or any(o.id == obj.id for o in objs):
            raise DraftError(f"{which}: id {obj.id!r} is empty or already used")
        if obj.cls not in catalogue.classes:
            raise DraftError(
                f"{which} object {obj.id!r}: class: unknown class {obj.cls!r} "
                f"(known: {', '.join(catalogue.names)})"
            )
        _check_numbers(which, obj)
        objs.append(obj)
        return f"{which}: added {obj.cls} {obj.id} at ({obj.x:g}, {obj.y:g})"

    def new_id(self, which: str, cls: str) -> str:
        used = {o.id for o in self.arrangement(which)}
        k = 1
        while f"{cls}-{k}" in used:
            k += 1
        return f"{cls}-{k}"

    def delete(self, which: str, oid: str) -> str:
        o = self.find(which, oid)
        self.arrangement(which).remove(o)
        for other in self.arrangement(which):
            if other.on == oid:
                other.on = None
        if which == "initial":
            self.pairs.pop(oid, None)
        else:
            self.pairs = {i: t for i, t in self.pairs.items() if t != oid}
        return f"{which}: deleted {o.cls} {oid}"

    def pair(self, initial_id: str, target_id: str | None) -> str:
        """Pair an initial object with a target one (None: unpair); a target paired
        elsewhere is moved to this initial object."""
        self.find("initial", initial_id)
        if target_id is None:
            self.pairs.pop(initial_id, None)
            return f"unpaired {initial_id}"
        self.find("target", target_id)
        self.pairs = {i: t for i, t in self.pairs.items() if t != target_id}
        self.pairs[initial_id] = target_id
        return f"paired {initial_id} -> {target_id}"

    def set_on(self, which: str, child: str, base: str | None) -> str:
        """Add (``base`` set) or remove (None) the relation "child on base"."""
        c = self.find(which, child)
        if base is None:
            if c.on is None:
                raise DraftError(f"{which} object {child!r}: stands on nothing already")
            old, c.on = c.on, None
            return (
                f"{which}: {child} no longer on {old}; it is still drawn where {old} stands: "
                f"move {child} X Y puts it where it is"
            )
        if base == child:
            raise DraftError(f"{which} object {child!r}: cannot stand on itself")
        b = self.find(which, base)
        c.on = base
        c.x, c.y = b.x, b.y
        self._carry(which, child)
        return f"{which}: {child} on {base}"

    # ------------------------------------------------------------------ files

    def to_dict(self) -> dict:
        return {
            "format": "dbrp-draft/1",
            "name": self.name,
            "table": list(self.table),
            "resolution": self.resolution,
            "mode": self.mode,
            "home": list(self.home) if self.home else None,
            "pick_place_cost": self.pick_place_cost,
            "initial": [asdict(o) for o in self.initial],
            "target": [asdict(o) for o in self.target],
            "pairs": dict(self.pairs),
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "<draft>") -> Draft:
        try:
            d = cls(
                name=str(data["name"]),
                table=tuple(data["table"]),
                resolution=float(data["resolution"]),
                mode=str(data["mode"]),
                home=tuple(data["home"]) if data.get("home") else None,
                pick_place_cost=float(data["pick_place_cost"]),
                initial=[DraftObject(**o) for o in data["initial"]],
                target=[DraftObject(**o) for o in data["target"]],
                pairs=dict(data["pairs"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DraftError(f"{source}: not a valid draft ({exc})") from None
        for which in WHICH:
            for o in d.arrangement(which):
                try:
                    _check_numbers(which, o)
                except DraftError as exc:
                    raise DraftError(f"{source}: {exc}") from None
        return d

    def copy(self) -> Draft:
        return replace(
            self,
            initial=[replace(o) for o in self.initial],
            target=[replace(o) for o in self.target],
            pairs=dict(self.pairs),
        )


def _check_numbers(which: str, obj: DraftObject) -> None:
    """Position and footprint must be finite numbers (the footprint positive)."""
    for name in ("x", "y", "w", "h"):
        v = getattr(obj, name)
        ok = isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or (name in ("w", "h") and v <= 0):
            raise DraftError(
                f"{which} object {obj.id!r}: {name}: must be a finite "
                f"{'positive ' if name in ('w', 'h') else ''}number, got {v!r}"
            )


def _rename(problem: str) -> str:
    """The planner's words for the two arrangements are start/goal; the console's initial/target."""
    return (
        problem.replace(" in start", " in initial")
        .replace(" in goal", " in target")
        .replace(": start ", ": initial ")
        .replace(": goal ", ": target ")
    )
