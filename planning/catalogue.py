"""Object catalogue: the 12 classes, their stacking groups and geometry.

The catalogue is data (``scenes/catalogue.json``, bundled as package data, see
:mod:`planning.resources`) so that a lab can override
footprints, heights or even the stacking table without touching code. Every
other module asks the catalogue, never a hard-coded class list.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from planning.numbers import is_number, is_whole
from planning.resources import bundled_file


class CatalogueError(ValueError):
    """A catalogue file is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class ObjectClass:
    """One object class: group, footprint and heights in metres."""

    name: str
    label: int
    group: str
    footprint: tuple[float, float]
    height: float
    rest: float
    colour: str
    shape: str


@dataclass(frozen=True)
class Catalogue:
    """All classes plus the group-level stacking table."""

    classes: dict[str, ObjectClass]
    may_stand_on: dict[str, frozenset[str]]
    source: str = "<memory>"

    def get(self, name: str) -> ObjectClass:
        try:
            return self.classes[name]
        except KeyError:
            known = ", ".join(sorted(self.classes))
            raise CatalogueError(f"unknown class {name!r} (known: {known})") from None

    def can_stack(self, child: str, base: str) -> bool:
        """True when an object of class ``child`` may stand on one of class ``base``."""
        return self.get(base).group in self.may_stand_on[self.get(child).group]

    def by_label(self, label: int) -> ObjectClass:
        for cls in self.classes.values():
            if cls.label == label:
                return cls
        raise CatalogueError(f"unknown paper label {label!r} (expected 0..{len(self.classes) - 1})")

    @property
    def names(self) -> list[str]:
        return sorted(self.classes, key=lambda n: self.classes[n].label)


def _parse(data: dict, source: str) -> Catalogue:
    try:
        groups = data["groups"]
        raw_classes = data["classes"]
    except (KeyError, TypeError) as exc:
        raise CatalogueError(f"{source}: missing top-level field {exc}") from None
    may_stand_on: dict[str, frozenset[str]] = {}
    for gname, g in groups.items():
        bases = g.get("may_stand_on", [])
        for b in bases:
            if b not in groups:
                raise CatalogueError(f"{source}: group {gname!r} may stand on unknown group {b!r}")
        may_stand_on[gname] = frozenset(bases)
    classes: dict[str, ObjectClass] = {}
    for i, c in enumerate(raw_classes):
        where = f"{source}: classes[{i}]"
        if not isinstance(c, dict):
            raise CatalogueError(f"{where}: expected an object, got {c!r}")
        name = str(c.get("name", f"#{i}"))
        here = f"{where} ({name})"

        def field(key: str, conv, default=None, _c=c, _here=here):
            if key not in _c and default is None:
                raise CatalogueError(f"{_here}: missing field {key!r}")
            value = _c.get(key, default)
            try:
                return conv(value)
            except (TypeError, ValueError, IndexError):
                raise CatalogueError(f"{_here}: field {key!r}: bad value {value!r}") from None

        if "name" not in c:
            raise CatalogueError(f"{where}: missing field 'name'")
        group = field("group", str)
        height = field("height", float)
        cls = ObjectClass(
            name=name,
            label=field("label", _whole, i),
            group=group,
            footprint=field("footprint", _pair),
            height=height,
            rest=field("rest", float, height),
            colour=field("colour", str, "#888888"),
            shape=field("shape", str, "box"),
        )
        if group not in groups:
            raise CatalogueError(f"{where} ({name}): unknown group {group!r}")
        if min(cls.footprint) <= 0 or cls.height <= 0:
            raise CatalogueError(f"{where} ({name}): footprint and height must be positive")
        if name in classes:
            raise CatalogueError(f"{where}: duplicate class {name!r}")
        same = [o.name for o in classes.values() if o.label == cls.label]
        if same:  # the paper's files name classes by label: two would be one
            raise CatalogueError(f"{here}: label {cls.label} is {same[0]!r}'s already")
        classes[name] = cls
    return Catalogue(classes=classes, may_stand_on=may_stand_on, source=source)


def _pair(value) -> tuple[float, float]:
    """A footprint ``[x, y]`` in metres (finite numbers, not strings)."""
    if not isinstance(value, list | tuple) or len(value) != 2 or not all(map(is_number, value)):
        raise ValueError(value)
    return float(value[0]), float(value[1])


def _whole(value) -> int:
    if not is_whole(value):
        raise ValueError(value)
    return int(value)


def load_catalogue(path: str | os.PathLike | None = None) -> Catalogue:
    """Load a catalogue file; default: ``$DBRP_CATALOGUE`` or the bundled one."""
    if path is None:
        path = os.environ.get("DBRP_CATALOGUE") or default_catalogue_path()
    p = Path(path).resolve()
    try:
        st = p.stat()
        stamp = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = (0, 0)
    return _load_cached(str(p), stamp)


def default_catalogue_path() -> Path:
    """The bundled ``catalogue.json`` (see :mod:`planning.resources`)."""
    try:
        return bundled_file("catalogue.json")
    except FileNotFoundError as exc:
        raise CatalogueError(str(exc)) from None


@lru_cache(maxsize=8)
def _load_cached(path: str, stamp: tuple[int, int]) -> Catalogue:
    """Parsed catalogue, cached per file version (``stamp``: mtime and size)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise CatalogueError(f"cannot read catalogue {path}: {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CatalogueError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    return _parse(data, path)


def default_catalogue() -> Catalogue:
    return load_catalogue()
