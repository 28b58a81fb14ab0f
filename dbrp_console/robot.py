"""Opening a robot driver by name, and capturing from the stand-in.

The drivers package owns the drivers; this module only chooses one from a
:class:`~dbrp_console.session.ConnectConfig` and says clearly what is missing.
"""

from __future__ import annotations

from dbrp_console.camera import CameraError, StandInCamera
from dbrp_console.draft import Draft, DraftObject
from dbrp_console.session import ConnectConfig, Session, SessionError
from planning.scene import Scene

DRIVERS = ("sim", "serial", "emulator")
DRIVER_LABELS = {
    "sim": "PyBullet stand-in",
    "serial": "delta robot (serial URL)",
    "emulator": "firmware emulator",
}


def open_robot(config: ConnectConfig, scene: Scene | None):
    """Build (not connect) the driver the config names."""
    if config.driver not in DRIVERS:
        raise SessionError(
            f"driver: unknown driver {config.driver!r} (expected {', '.join(DRIVERS)})"
        )
    if config.driver == "sim" and scene is None:
        raise SessionError("driver sim: the stand-in needs a task scene to lay out (--scene FILE)")
    if config.driver == "serial" and not config.port:
        raise SessionError(
            "driver serial: give the port URL (--port, e.g. /dev/ttyUSB0 or socket://host:port)"
        )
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

            return SimDriver(scene, profile=config.profile)
        if config.driver == "serial":
            from drivers.delta import DeltaSerialDriver

            return DeltaSerialDriver(config.port, config.profile)
        raise SessionError(
            "driver emulator: this build opens the emulator only through "
            "drivers.open_driver; start it with `dbrp emulator` and connect as serial "
            "to the URL it prints"
        )
    except ImportError as exc:
        raise SessionError(f"driver {config.driver}: not available in this build ({exc})") from None
    except (ValueError, OSError, RuntimeError) as exc:
        if isinstance(exc, SessionError):
            raise
        raise SessionError(f"driver {config.driver}: {exc}") from None


def draft_from_detections(scene: Scene, initial: list, target: list) -> Draft:
    """The objects to correct from the stand-in's ground-truth detections of both
    arrangements (ids, classes, table positions, who stands on whom); sizes from the
    task scene where it knows the object, else the catalogue's footprint."""
    from planning.catalogue import default_catalogue

    cat = default_catalogue()
    d = Draft.from_scene(scene, source="stand-in ground truth", confidence=1.0)
    known = {o.id: o for o in d.initial}
    for which, dets in (("initial", initial), ("target", target)):
        objs = []
        for det in dets:
            ref = known.get(det.id)
            w, h = (ref.w, ref.h) if ref is not None else cat.get(det.cls).footprint
            objs.append(
                DraftObject(
                    det.id,
                    det.cls,
                    round(det.table_xy[0], 3),
                    round(det.table_xy[1], 3),
                    w,
                    h,
                    det.on,
                    det.confidence,
                    "stand-in ground truth",
                )
            )
        setattr(d, which, objs)
    tgt = {o.id for o in d.target}
    d.pairs = {o.id: o.id for o in d.initial if o.id in tgt}
    return d


def capture_standin(session: Session, scene: Scene) -> None:
    """Lay out the goal, then the start, on the stand-in; grab both images; take the
    stand-in's own ground-truth detections (named as such: there is no detector yet)
    as the objects to correct. The table is left in the start arrangement."""
    drv = session.driver
    try:
        cam = StandInCamera(drv)
    except CameraError as exc:
        raise SessionError(str(exc)) from None
    layout = getattr(drv, "layout", None)
    dets = {}
    for which, arrangement in (("target", "goal"), ("initial", "start")):
        if layout is not None:
            layout(arrangement)
        session.capture_image(which, cam.grab(), cam.boxes())
        dets[which] = cam.detections()
    if dets["initial"] is None or dets["target"] is None:
        draft = Draft.from_scene(scene, source="stand-in ground truth", confidence=1.0)
    else:
        draft = draft_from_detections(scene, dets["initial"], dets["target"])
    session.load_draft(draft, "the stand-in's ground-truth detections (no detector yet)")
