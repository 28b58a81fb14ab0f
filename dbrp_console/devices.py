"""What the Connect step finds and checks before anything moves (docs/architecture.md,
"A session from the robot alone"): the serial ports pyserial lists, the cameras OpenCV
can open, and the connection's inputs (robot profile, port, camera, camera file), each
fault one message naming what is wrong. Plain Python: the Connect screen and ``dbrp run``
share it."""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path

from dbrp_console.model import ConnectConfig, SessionError

CAMERA_PROBE = range(4)  # device indices the Connect screen tries


@dataclass(frozen=True)
class PortInfo:
    device: str
    description: str


def serial_ports() -> list[PortInfo]:
    """Every serial port pyserial lists (``serial.tools.list_ports``), sorted by name."""
    from serial.tools import list_ports

    ports = [PortInfo(p.device, p.description or "") for p in list_ports.comports()]
    return sorted(ports, key=lambda p: p.device)


@contextlib.contextmanager
def _quiet_opencv():
    """OpenCV prints a warning for every index it cannot open; the probe expects some."""
    import cv2

    log = cv2.utils.logging
    level = log.getLogLevel()
    log.setLogLevel(log.LOG_LEVEL_SILENT)
    try:
        yield cv2
    finally:
        log.setLogLevel(level)


def opencv_cameras(indices: range = CAMERA_PROBE) -> list[int]:
    """The device indices OpenCV can open and read a frame from."""
    found = []
    with _quiet_opencv() as cv2:
        for i in indices:
            cap = cv2.VideoCapture(i)
            try:
                if cap.isOpened() and cap.read()[0]:
                    found.append(i)
            finally:
                cap.release()
    return found


def camera_device(device: str | None) -> int | str:
    """A device as OpenCV takes it: an index, else the URL or file path as given."""
    d = (device or "").strip()
    if not d:
        raise SessionError("camera: give a device index, stream URL or video file (--camera)")
    return int(d) if d.isdigit() else d


def check_camera(device: str | None) -> None:
    """:class:`SessionError` naming the camera when OpenCV cannot read a frame from it."""
    dev = camera_device(device)
    if isinstance(dev, str) and "://" not in dev and not Path(dev).is_file():
        raise SessionError(f"camera {dev}: no such video file (and not a device index or URL)")
    with _quiet_opencv() as cv2:
        cap = cv2.VideoCapture(dev)
        try:
            ok = cap.isOpened() and cap.read()[0]
        finally:
            cap.release()
    if not ok:
        what = "video file" if isinstance(dev, str) and os.path.isfile(dev) else "camera"
        raise SessionError(f"{what} {dev!r}: OpenCV cannot open it or read a frame from it")


def check_profile(path: str | None):
    """The robot profile the config names (default: the bundled one), or a
    :class:`SessionError` naming the file, the field and the reason."""
    from drivers.profile import ProfileError, load_profile

    try:
        return load_profile(path)
    except ProfileError as exc:
        raise SessionError(f"robot profile: {exc}") from None


def preflight(config: ConnectConfig) -> list[str]:
    """Check what the connection needs before connecting; returns one line per thing
    checked, raises :class:`SessionError` at the first fault."""
    from dbrp_console.perception import PerceptionError, read_camera_file

    said = []
    prof = check_profile(config.profile)
    t = prof.table
    said.append(
        f"profile {prof.source}: {prof.name}, table {t.size[0]:g} x {t.size[1]:g} m, "
        f"{t.mode}, pick-and-place {t.pick_place_cost:g}"
    )
    if config.driver == "serial" and not (config.port or "").strip():
        raise SessionError(
            "driver serial: give the port URL (--port, e.g. /dev/ttyUSB0 or socket://host:port);"
            " serial ports here: " + (", ".join(p.device for p in serial_ports()) or "none found")
        )
    if config.camera == "opencv":
        check_camera(config.device)
        said.append(f"camera {config.device}: reads")
    if config.camera in ("opencv", "files") and config.camera_file:
        try:
            cam = read_camera_file(config.camera_file)
        except PerceptionError as exc:
            raise SessionError(str(exc)) from None
        said.append(f"camera file {config.camera_file}: {cam.size[0]}x{cam.size[1]}")
    return said
