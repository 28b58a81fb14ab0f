"""Camera sources the console captures from: the stand-in's rendered camera,
image files, or an OpenCV device. Every source gives a BGR ``np.ndarray``.

Sources give images only; the objects in them come from perception
(:mod:`dbrp_console.capture`). The stand-in's own ground-truth boxes are used only
by the explicitly named oracle and labelled ``ORACLE ground truth``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from drivers.base import Driver, DriverCamera

CAMERA_KINDS = ("stand-in", "files", "opencv")


class CameraError(RuntimeError):
    """A camera could not give an image; the message names the source."""


@dataclass(frozen=True)
class Box2D:
    """A 2-D box in image pixels with what it shows."""

    label: str
    x: float
    y: float
    w: float
    h: float
    confidence: float | None = None


class CameraSource(Protocol):
    name: str

    def grab(self) -> np.ndarray: ...

    def boxes(self) -> list[Box2D]: ...


class ImageFilesCamera:
    """Each ``grab`` reads the next file (cycling); no boxes."""

    def __init__(self, paths: list[str | Path]) -> None:
        if not paths:
            raise CameraError("image files: give at least one file")
        self.paths = [Path(p) for p in paths]
        self.name = f"files ({len(self.paths)})"
        self._k = 0

    def grab(self) -> np.ndarray:
        import cv2

        p = self.paths[self._k % len(self.paths)]
        self._k += 1
        img = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if img is None:
            raise CameraError(f"{p}: not a readable image file")
        return img

    def boxes(self) -> list[Box2D]:
        return []


class OpenCVCamera:
    """An OpenCV source: a device index or stream URL is opened afresh for every grab
    (a fresh frame, not one the driver buffered while the operator arranged the table);
    a video file stays open, so each grab gives its next frame."""

    def __init__(self, device: int | str = 0) -> None:
        self.device = device
        self.name = f"opencv {device}"
        self._video: Any = None  # cv2.VideoCapture of a video file, opened on first grab
        self.is_file = isinstance(device, str) and Path(device).is_file()

    def grab(self) -> np.ndarray:
        import cv2

        if self.is_file:
            if self._video is None:
                self._video = cv2.VideoCapture(str(self.device))
            ok, img = self._video.read()
            if not ok or img is None:
                raise CameraError(f"video file {self.device}: no more frames (or not a video)")
            return img
        cap = cv2.VideoCapture(self.device)
        try:
            ok, img = cap.read()
        finally:
            cap.release()
        if not ok or img is None:
            raise CameraError(f"OpenCV device {self.device!r}: no image (is a camera attached?)")
        return img

    def close(self) -> None:
        if self._video is not None:
            self._video.release()
            self._video = None

    def boxes(self) -> list[Box2D]:
        return []


class StandInCamera:
    """A driver's own camera (the stand-in's): rendered image plus ground-truth boxes."""

    def __init__(self, driver: Driver) -> None:
        cam = driver.camera
        if cam is None:
            raise CameraError(
                f"driver {driver.name!r} has no camera (the stand-in camera needs the sim driver)"
            )
        self.cam: DriverCamera = cam
        self.name = "stand-in camera"

    def grab(self) -> np.ndarray:
        return np.asarray(self.cam.grab())

    def detections(self) -> list:
        """The camera's ground-truth detections (ids, classes, table positions, bases)."""
        return list(self.cam.detections())

    def boxes(self) -> list[Box2D]:
        out = []
        for d in self.detections():
            x0, y0, x1, y1 = (float(v) for v in d.box_px)
            label = f"{d.id} {d.cls} (ORACLE ground truth)"
            out.append(Box2D(label, x0, y0, x1 - x0, y1 - y0, d.confidence))
        return out


def open_camera(
    kind: str, driver: Driver | None = None, files: list[str] | None = None, device: int | str = 0
) -> CameraSource:
    if kind == "stand-in":
        if driver is None:
            raise CameraError("the stand-in camera needs a connected driver")
        return StandInCamera(driver)
    if kind == "files":
        return ImageFilesCamera(files or [])
    if kind == "opencv":
        return OpenCVCamera(device)
    raise CameraError(f"unknown camera {kind!r} (expected one of {', '.join(CAMERA_KINDS)})")
