"""Opening a robot driver by name, and capturing from the stand-in.

The drivers package owns the drivers and their registry; this module only opens one
from a :class:`~dbrp_console.session.ConnectConfig` and says clearly what is missing.
"""

from __future__ import annotations

from dbrp_console.session import ConnectConfig, Session, SessionError
from drivers.base import Driver, DriverError
from drivers.registry import all_drivers, get_entry, open_driver
from planning.scene import Scene

# what the operator gives for each option a driver needs, by the option's name
_ASK = {
    "scene": "a task scene to lay out (--scene FILE)",
    "port_url": "the port URL (--port, e.g. /dev/ttyUSB0 or socket://host:port)",
}


def driver_labels() -> dict[str, str]:
    """Every registered driver's name and one-line description (the Connect screen)."""
    return {name: e.description for name, e in all_drivers().items()}


def open_robot(config: ConnectConfig, scene: Scene | None) -> Driver:
    """Build (not connect) the driver the config names, with the options (task scene,
    port, profile) it takes; a missing one the driver needs says what to give."""
    try:
        entry = get_entry(config.driver)
        accepted = entry.options()
    except DriverError as exc:
        raise SessionError(f"driver: {exc}") from None
    have = {"scene": scene, "port_url": config.port, "profile": config.profile}
    for need in entry.needs:
        if have.get(need) is None:
            what = _ASK.get(need, f"the option {need}")
            raise SessionError(f"driver {config.driver}: give {what}")
    kw = {k: v for k, v in have.items() if v is not None and k in accepted}
    try:
        return open_driver(config.driver, **kw)
    except DriverError as exc:
        raise SessionError(str(exc)) from None
    except (ValueError, OSError, RuntimeError) as exc:
        raise SessionError(f"driver {config.driver}: {exc}") from None


def capture_standin(session: Session, scene: Scene) -> str:
    """Both arrangements from the stand-in; the objects by the session's perception
    (or its explicitly named oracle). See :meth:`CaptureFlow.standin`."""
    return session.capture_standin(scene)
