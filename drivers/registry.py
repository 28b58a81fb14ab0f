"""The one registry of drivers: name -> class, with a one-line description.

The built-in drivers are listed here; a third-party package adds its own through the
entry-point group ``dbrp.drivers`` (``name = "package.module:DriverClass"``, the class a
subclass of :class:`drivers.base.Driver` with a one-line docstring or ``description``).
``open_driver``, ``dbrp run --driver`` and the console's Connect screen all read this
registry (``docs/architecture.md``, Interfaces). Classes are imported only when a driver
is opened, so listing the drivers does not start PyBullet.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from drivers.base import Driver, DriverError

ENTRY_POINT_GROUP = "dbrp.drivers"


@dataclass(frozen=True)
class DriverEntry:
    """One driver the console can open: ``target`` is ``"module:Class"``; ``needs`` are the
    options it cannot do without (the console asks the operator for them)."""

    name: str
    description: str
    target: str
    needs: tuple[str, ...] = ()

    def load(self) -> type[Driver]:
        """Import the driver class; a bad target or a non-driver is a :class:`DriverError`."""
        module, _, attr = self.target.partition(":")
        try:
            obj: Any = importlib.import_module(module)
            for part in attr.split(".") if attr else ():
                obj = getattr(obj, part)  # a dotted entry-point target, not a probe
        except (ImportError, AttributeError) as exc:
            raise DriverError(f"driver {self.name}: cannot load {self.target} ({exc})") from None
        if not (isinstance(obj, type) and issubclass(obj, Driver)):
            raise DriverError(
                f"driver {self.name}: {self.target} is not a drivers.base.Driver subclass"
            )
        return obj

    def options(self) -> dict[str, bool]:
        """The constructor's keyword options, each with whether it is required."""
        sig = inspect.signature(self.load())
        return {
            n: p.default is inspect.Parameter.empty
            for n, p in sig.parameters.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        }


BUILTIN: tuple[DriverEntry, ...] = (
    DriverEntry("sim", "PyBullet stand-in", "drivers.sim:SimDriver", needs=("scene",)),
    DriverEntry(
        "serial", "delta robot (serial URL)", "drivers.delta:DeltaSerialDriver", ("port_url",)
    ),
    DriverEntry("emulator", "firmware emulator", "drivers.delta:EmulatedDeltaDriver"),
)


def _from_entry_point(ep: Any) -> DriverEntry:
    entry = DriverEntry(ep.name, "", ep.value)
    cls = entry.load()
    doc = (cls.__doc__ or "").strip().splitlines()
    described = vars(cls).get("description") or (doc[0] if doc else ep.value)
    needs = tuple(n for n, req in entry.options().items() if req)
    return DriverEntry(ep.name, str(described), ep.value, needs)


def all_drivers() -> dict[str, DriverEntry]:
    """Every driver by name: the built-ins, then those registered under ``dbrp.drivers``
    (read afresh each call; a third-party name that clashes with a built-in is ignored,
    one that cannot be loaded is left out)."""
    out = {e.name: e for e in BUILTIN}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in out:
            continue
        try:
            out[ep.name] = _from_entry_point(ep)
        except DriverError:
            continue  # a broken plug-in must not hide the others; open_driver names it
    return out


def driver_names() -> tuple[str, ...]:
    return tuple(all_drivers())


def get_entry(name: str) -> DriverEntry:
    """The registry's entry for ``name``; an unknown name is a :class:`DriverError`."""
    reg = all_drivers()
    if name in reg:
        return reg[name]
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name:  # registered but broken: say why
            _from_entry_point(ep)
    raise DriverError(f"unknown driver {name!r} (expected one of {', '.join(reg)})")


def open_driver(name: str, **options: Any) -> Driver:
    """Build (not connect) a driver by name with the constructor options it accepts.

    - ``"sim"``: ``scene`` (required), ``gui``, ``catalogue``, ``profile``, ``real_time``;
    - ``"serial"``: ``port_url`` (default: the profile's), ``profile`` (a path or a
      :class:`~drivers.profile.RobotProfile`), ``on_line``;
    - ``"emulator"``: a firmware emulator started in-process on a pseudo-terminal and a
      serial driver on it; ``profile``, ``on_line``, ``faults``, ``time_scale`` (0.2),
      ``busy_interval``; ``port_url`` is ignored (it makes its own); closing the driver
      stops the emulator.
    """
    from drivers.profile import ProfileError

    entry = get_entry(name)
    accepted = entry.options()
    extra = sorted(set(options) - set(accepted))
    if extra:
        raise DriverError(
            f"driver {name}: unknown option(s) {', '.join(extra)} "
            f"(allowed: {', '.join(sorted(accepted))})"
        )
    missing = [n for n, req in accepted.items() if req and options.get(n) is None]
    if missing:
        raise DriverError(f"driver {name}: needs {', '.join(f'{n}=...' for n in missing)}")
    try:
        return entry.load()(**options)
    except ProfileError as exc:
        raise DriverError(f"driver {name}: {exc}") from None
