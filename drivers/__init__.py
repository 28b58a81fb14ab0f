"""Robot drivers: the protocol (``drivers.base``), the delta robot over serial
(``drivers.delta``), its firmware emulator (``drivers.emulator``) and the PyBullet
stand-in (``drivers.sim``). The console picks one by name with :func:`open_driver`.
"""

from __future__ import annotations

from drivers.base import Driver, DriverError, Step, StepReport, StepStatus

DRIVER_NAMES = ("sim", "serial", "emulator")

__all__ = [
    "DRIVER_NAMES",
    "Driver",
    "DriverError",
    "Step",
    "StepReport",
    "StepStatus",
    "open_driver",
]


def open_driver(name: str, **kwargs) -> Driver:
    """Build (not connect) a driver by name.

    - ``"sim"``: ``SimDriver(scene, gui=False, catalogue=None, profile=None)``;
    - ``"serial"``: ``DeltaSerialDriver(port_url, profile)`` (``profile``: a path or a
      :class:`~drivers.profile.RobotProfile`; the port defaults to the profile's);
    - ``"emulator"``: a firmware emulator started in-process on a pseudo-terminal and a
      ``DeltaSerialDriver`` on it; options ``faults``, ``time_scale`` (default 0.2),
      ``busy_interval``; closing the driver stops the emulator.
    """
    from drivers.profile import ProfileError

    try:
        if name == "sim":
            from drivers.sim import SimDriver

            if kwargs.get("scene") is None:
                raise DriverError("driver sim: the stand-in needs a scene (scene=...)")
            allowed = {"scene", "gui", "catalogue", "profile", "real_time"}
            _only(name, kwargs, allowed)
            return SimDriver(**kwargs)
        if name == "serial":
            from drivers.delta import DeltaSerialDriver

            _only(name, kwargs, {"port_url", "profile", "on_line"})
            return DeltaSerialDriver(
                kwargs.get("port_url"), kwargs.get("profile"), kwargs.get("on_line")
            )
        if name == "emulator":
            from drivers.delta import EmulatedDeltaDriver

            _only(
                name,
                kwargs,
                {"port_url", "profile", "on_line", "faults", "time_scale", "busy_interval"},
            )
            kwargs.pop("port_url", None)  # the emulator makes its own port
            return EmulatedDeltaDriver(**kwargs)
    except ProfileError as exc:
        raise DriverError(f"driver {name}: {exc}") from None
    raise DriverError(f"unknown driver {name!r} (expected one of {', '.join(DRIVER_NAMES)})")


def _only(name: str, kwargs: dict, allowed: set[str]) -> None:
    extra = sorted(set(kwargs) - allowed)
    if extra:
        raise DriverError(
            f"driver {name}: unknown option(s) {', '.join(extra)} (allowed: {', '.join(sorted(allowed))})"
        )
