"""Opening a robot driver by name, and capturing from the stand-in.

The drivers package owns the drivers; this module only chooses one from a
:class:`~dbrp_console.session.ConnectConfig` and says clearly what is missing.
"""

from __future__ import annotations

from dbrp_console.camera import CameraError, StandInCamera
from dbrp_console.draft import Draft
from dbrp_console.session import ConnectConfig, Session, SessionError
from planning.scene import Scene

DRIVERS = ("sim", "serial", "emulator")
DRIVER_LABELS = {"sim": "PyBullet stand-in", "serial": "delta robot (serial URL)",
                 "emulator": "firmware emulator"}


def open_robot(config: ConnectConfig, scene: Scene | None):
    """Build (not connect) the driver the config names."""
    if config.driver not in DRIVERS:
        raise SessionError(f"driver: unknown driver {config.driver!r} (expected {', '.join(DRIVERS)})")
    if config.driver == "sim" and scene is None:
        raise SessionError("driver sim: the stand-in needs a task scene to lay out (--scene FILE)")
    if config.driver == "serial" and not config.port:
        raise SessionError("driver serial: give the port URL (--port, e.g. /dev/ttyUSB0 or socket://host:port)")
    import drivers

    opener = getattr(drivers, "open_driver", None)
    kw: dict = {}
    if config.driver == "sim":
        kw["scene"] = scene
    else:
        kw["port_url"] = config.port
    if config.profile:
        kw["profile"] = config.profile
    try:
        if opener is not None:
            return opener(config.driver, **kw)
        if config.driver == "sim":
            from drivers.sim import SimDriver

            return SimDriver(scene)
        from drivers.serial_driver import DeltaSerialDriver  # pragma: no cover - layout of drivers/

        return DeltaSerialDriver(config.port, config.profile)
    except ImportError as exc:
        raise SessionError(f"driver {config.driver}: not available in this build ({exc})") from None
    except (ValueError, OSError, RuntimeError) as exc:
        raise SessionError(f"driver {config.driver}: {exc}") from None


def capture_standin(session: Session, scene: Scene) -> None:
    """Lay out the start and the goal on the stand-in, grab both images, and take the
    stand-in's ground truth (the scene it laid out) as the objects to correct."""
    drv = session.driver
    try:
        cam = StandInCamera(drv)
    except CameraError as exc:
        raise SessionError(str(exc)) from None
    layout = getattr(drv, "layout", None)
    for which, arrangement in (("target", "goal"), ("initial", "start")):
        if layout is not None:
            layout(arrangement)
        session.capture_image(which, cam.grab(), cam.boxes())
    session.load_draft(Draft.from_scene(scene, source="stand-in ground truth", confidence=1.0),
                       "the stand-in's ground truth (no detector yet)")
