"""Opening a robot driver by name, and capturing from the stand-in.

The drivers package owns the drivers and their registry; this module only opens one
from a :class:`~dbrp_console.session.ConnectConfig` and says clearly what is missing.
"""

from __future__ import annotations

from dbrp_console.camera import CameraError, StandInCamera
from dbrp_console.draft import Draft, DraftObject
from dbrp_console.session import ConnectConfig, Session, SessionError
from drivers.base import Driver, DriverError, NotSupportedError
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
    if drv is None:
        raise SessionError("no robot connected: connect the stand-in first")
    try:
        cam = StandInCamera(drv)
    except CameraError as exc:
        raise SessionError(str(exc)) from None
    dets = {}
    for which, arrangement in (("target", "goal"), ("initial", "start")):
        try:
            drv.layout(arrangement)
        except NotSupportedError as exc:
            raise SessionError(f"{exc}: capture from image files instead") from None
        session.capture_image(which, cam.grab(), cam.boxes())
        dets[which] = cam.detections()
    draft = draft_from_detections(scene, dets["initial"], dets["target"])
    session.load_draft(draft, "the stand-in's ground-truth detections (no detector yet)")
