"""The console's Calibrate step (docs/architecture.md, "A session from the robot alone"):
when a session's camera has no camera file, take an image (grabbed from the session's
camera, or a file), calibrate it from marked points or a ChArUco board in it
(:mod:`vision.calibrate`), tell the reprojection error, and keep the result with the
session: ``DIR/camera.json`` becomes the config's camera file, the image and its camera
go to ``images/calibration.png`` and the recording. Plain Python, no Textual."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dbrp_console.camera import CameraError
from dbrp_console.model import SessionError
from planning.camera import CameraFileError, PinholeCamera, load_camera, save_camera

if TYPE_CHECKING:
    from dbrp_console.session import Session

CAMERA_FILE = "camera.json"
METHODS = ("points", "board")


@dataclass
class CalibrationOutcome:
    """What the step found: the camera, its error, and for the preview where the points
    were marked and where the camera puts them (pixels)."""

    camera: PinholeCamera
    error_px: float
    points: int
    warning: str | None
    file: Path
    marked: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    projected: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def lines(self) -> list[str]:
        c = self.camera.centre
        out = [
            f"reprojection error {self.error_px:.3f} px over {self.points} points; "
            f"f = {self.camera.K[0, 0]:.1f} px, camera at ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) m",
            f"camera file saved: {self.file}",
        ]
        if self.warning:
            out.append(f"warning: {self.warning}")
        return out


class CalibrationStep:
    """One session's calibration: the image shown, then :meth:`calibrate`."""

    def __init__(self, session: Session) -> None:
        self.session = session
        self.image: np.ndarray | None = None
        self.source = ""

    @property
    def needed(self) -> bool:
        """A camera the objects come from (OpenCV or image files) with no camera file."""
        cfg = self.session.config
        return cfg.camera in ("opencv", "files") and not cfg.camera_file

    def grab(self) -> str:
        """An image from the session's OpenCV camera (a video file: its next frame)."""
        cfg = self.session.config
        if cfg.camera != "opencv":
            raise SessionError("grab needs the OpenCV camera (Connect): or load an image file")
        try:
            self.image = self.session.capture._opencv().grab()
        except CameraError as exc:
            raise SessionError(str(exc)) from None
        self.source = f"camera {cfg.device}"
        h, w = self.image.shape[:2]
        return f"image grabbed from {self.source} ({w}x{h})"

    def load(self, path: str) -> str:
        """An image file to calibrate on (a photo of the board, or the marked scene)."""
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_COLOR) if str(path).strip() else None
        if img is None:
            raise SessionError(f"image file {path or '(none given)'}: not a readable image")
        self.image, self.source = img, str(path)
        return f"image loaded from {path} ({img.shape[1]}x{img.shape[0]})"

    def calibrate(
        self,
        method: str,
        points: str | None = None,
        board_spec: str | None = None,
        intrinsics: str | None = None,
    ) -> CalibrationOutcome:
        """Calibrate from a ``dbrp-calibration-points/1`` file (pixels marked on the
        image) or the board in the image; save and record the camera file. Every fault
        is a :class:`SessionError` naming the file or field."""
        from vision.calibrate import (
            BoardSpec,
            CalibrationError,
            from_board,
            from_points,
            read_points,
        )

        if method not in METHODS:
            raise SessionError(f"calibration method {method!r}: expected points or board")
        if self.image is None:
            raise SessionError("no image yet: grab one (g) or load an image file first")
        h, w = self.image.shape[:2]
        try:
            K = dist = None
            if intrinsics:
                intr = load_camera(intrinsics)
                K, dist = intr.K, intr.dist
            if method == "points":
                if not points:
                    raise SessionError("points: give the points file (dbrp-calibration-points/1)")
                px, table, size, k_file = read_points(points)
                if tuple(size) != (w, h):
                    raise SessionError(
                        f"points file {points}: image_size {list(size)} but the image "
                        f"({self.source}) is {w}x{h}"
                    )
                cal = from_points(px, table, (w, h), K if K is not None else k_file, dist)
            else:
                if not board_spec:
                    raise SessionError(
                        "board: give the board spec (squares=7x5,square=0.04,marker=0.03,"
                        "dict=4X4_50,origin=X:Y,yaw=DEG)"
                    )
                spec = BoardSpec.parse(board_spec)
                cal = from_board(self.image, spec, K, dist)
                px, table = _board_points(self.image, spec)
        except (CalibrationError, CameraFileError) as exc:
            raise SessionError(f"calibration: {exc}") from None
        store = self.session.store
        path = save_camera(cal.camera, store.path(CAMERA_FILE))
        self.session.config.camera_file = str(path)
        self.session.editor.capture_image("calibration", self.image, (), cal.camera)
        self.session.recorder.event(
            "calibration",
            f"camera calibrated from {method} on {self.source}: reprojection error "
            f"{cal.error_px:.3f} px over {cal.points} points; saved {CAMERA_FILE}",
            level="WARN" if cal.warning else "INFO",
            warning=cal.warning,
        )
        self.session.save()
        projected = cal.camera.project(np.asarray(table, float)) if len(table) else px
        return CalibrationOutcome(
            cal.camera,
            cal.error_px,
            cal.points,
            cal.warning,
            path,
            np.asarray(px, float).reshape(-1, 2),
            np.asarray(projected, float).reshape(-1, 2),
        )


def _board_points(image: np.ndarray, spec) -> tuple[np.ndarray, np.ndarray]:
    """The board's detected corners and their table positions (for the preview)."""
    import cv2

    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    board = spec.board()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    if ids is None:
        return np.zeros((0, 2)), np.zeros((0, 3))
    table = spec.to_table(board.getChessboardCorners()[ids.reshape(-1)])
    return corners.reshape(-1, 2), table
