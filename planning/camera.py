"""A calibrated pinhole camera over the table, and its ``dbrp-camera/1`` file.

The one camera model every part shares: the stand-in's renderer writes it next to
each image, calibration (``vision.calibrate``) produces it from pixels, and
perception uses it to turn a pixel at a known height into table metres. It lives
in ``planning`` because that is the bottom layer both ``drivers`` and ``vision``
may import; it needs numpy only. The format is in ``docs/architecture.md``
("Camera file").

Conventions (OpenCV's): a table point ``X`` (metres, table frame) maps to camera
coordinates ``x_c = R @ X + t`` (camera ``z`` forward, ``y`` down the image), then to
pixels by ``K`` and the distortion ``dist`` (``k1, k2, p1, p2, k3``). Pixel ``(0, 0)``
is the centre of the top-left pixel.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CAMERA_FORMAT = "dbrp-camera/1"


class CameraFileError(ValueError):
    """A camera file could not be used; the message names the file and the field."""


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics ``K`` (3x3), distortion (5), pose ``R`` (3x3), ``t`` (3) and the
    image size ``(width, height)`` in pixels. ``source`` says where it came from
    ("stand-in", "points", "board", ...); ``error_px`` is the calibration's RMS
    reprojection error where one was measured."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    size: tuple[int, int]
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    source: str = "unknown"
    error_px: float | None = None

    # ------------------------------------------------------------------ geometry
    @property
    def centre(self) -> np.ndarray:
        """The camera's optical centre in table metres."""
        return -self.R.T @ self.t

    def project(self, points: np.ndarray) -> np.ndarray:
        """Table points ``(N, 3)`` to pixels ``(N, 2)`` (with distortion)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        cam = pts @ self.R.T + self.t
        x, y = cam[:, 0] / cam[:, 2], cam[:, 1] / cam[:, 2]
        x, y = self._distort(x, y)
        u = self.K[0, 0] * x + self.K[0, 1] * y + self.K[0, 2]
        v = self.K[1, 1] * y + self.K[1, 2]
        return np.stack([u, v], axis=1)

    def pixel_to_table(self, uv: np.ndarray, z: float | np.ndarray = 0.0) -> np.ndarray:
        """Pixels ``(N, 2)`` to table points ``(N, 2)`` on the plane(s) at height ``z``
        (a scalar, or one height per pixel): the point of the pixel's ray at that
        height. A tall object's top is found at its own height, not at the table's."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        y = (uv[:, 1] - self.K[1, 2]) / self.K[1, 1]
        x = (uv[:, 0] - self.K[0, 2] - self.K[0, 1] * y) / self.K[0, 0]
        x, y = self._undistort(x, y)
        rays = np.stack([x, y, np.ones_like(x)], axis=1) @ self.R  # R.T @ ray, row-wise
        origin = self.centre
        z = np.broadcast_to(np.asarray(z, dtype=float), (len(uv),))
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (z - origin[2]) / rays[:, 2]
        return origin[:2] + s[:, None] * rays[:, :2]

    def metres_per_pixel(self, z: float = 0.0) -> float:
        """Rough ground size of one pixel at height ``z`` under the image centre."""
        c = np.array(
            [[self.size[0] / 2, self.size[1] / 2], [self.size[0] / 2 + 1, self.size[1] / 2]]
        )
        a, b = self.pixel_to_table(c, z)
        return float(np.hypot(*(b - a)))

    def _distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k1, k2, p1, p2, k3 = (float(v) for v in self.dist[:5])
        if not any((k1, k2, p1, p2, k3)):
            return x, y
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2**3
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return xd, yd

    def _undistort(self, xd: np.ndarray, yd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-point inverse of :meth:`_distort` (converges for the mild lens
        distortion of a table camera)."""
        if not np.any(self.dist):
            return xd, yd
        x, y = xd.copy(), yd.copy()
        for _ in range(20):
            dx, dy = self._distort(x, y)
            x, y = x - (dx - xd), y - (dy - yd)
        return x, y

    # ------------------------------------------------------------------ file
    def to_json(self) -> dict:
        data = {
            "format": CAMERA_FORMAT,
            "image_size": [int(self.size[0]), int(self.size[1])],
            "K": np.asarray(self.K, float).round(6).tolist(),
            "dist": np.asarray(self.dist, float).round(8).tolist(),
            "R": np.asarray(self.R, float).round(9).tolist(),
            "t": np.asarray(self.t, float).round(9).tolist(),
            "source": self.source,
        }
        if self.error_px is not None:
            data["reprojection_error_px"] = round(float(self.error_px), 4)
        return data

    @classmethod
    def from_json(cls, data: object, where: str = "camera") -> PinholeCamera:
        """Build from a parsed ``dbrp-camera/1`` object; every fault names ``where``
        and the field."""
        if not isinstance(data, dict):
            raise CameraFileError(f"{where}: expected a JSON object, got {type(data).__name__}")
        if data.get("format") != CAMERA_FORMAT:
            raise CameraFileError(
                f"{where}: field 'format' is {data.get('format')!r}, expected {CAMERA_FORMAT!r}"
            )
        size = _matrix(data, "image_size", (2,), where)
        if size.min() < 1 or not np.all(size == np.round(size)):
            raise CameraFileError(f"{where}: field 'image_size' must be two positive integers")
        K = _matrix(data, "K", (3, 3), where)
        if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], (0, 0, 1)) or K[1, 0] != 0:
            raise CameraFileError(
                f"{where}: field 'K' is not a camera matrix "
                "(fx, fy > 0, K[1][0] = 0, last row [0, 0, 1])"
            )
        R = _matrix(data, "R", (3, 3), where)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
            raise CameraFileError(f"{where}: field 'R' is not a rotation matrix")
        t = _matrix(data, "t", (3,), where)
        dist = _matrix(data, "dist", (5,), where) if "dist" in data else np.zeros(5)
        err = data.get("reprojection_error_px")
        if err is not None and (not isinstance(err, int | float) or not math.isfinite(err)):
            raise CameraFileError(f"{where}: field 'reprojection_error_px' must be a number")
        cam = cls(
            K, R, t, (int(size[0]), int(size[1])), dist, str(data.get("source", "unknown")), err
        )
        if cam.centre[2] <= 0:
            raise CameraFileError(f"{where}: the pose puts the camera below the table (z <= 0)")
        return cam


def _matrix(data: dict, key: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    if key not in data:
        raise CameraFileError(f"{where}: missing field {key!r}")
    try:
        arr = np.asarray(data[key], dtype=float)
    except (TypeError, ValueError):
        raise CameraFileError(f"{where}: field {key!r} must be numbers of shape {shape}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise CameraFileError(f"{where}: field {key!r} must be finite numbers of shape {shape}")
    return arr


def load_camera(path: str | Path) -> PinholeCamera:
    """Read a ``dbrp-camera/1`` file; a missing, unreadable or malformed file raises
    :class:`CameraFileError` naming it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise CameraFileError(f"{path}: no such camera file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CameraFileError(f"{path}: cannot read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise CameraFileError(f"{path}: not JSON (line {exc.lineno}: {exc.msg})") from None
    return PinholeCamera.from_json(data, str(path))


def save_camera(camera: PinholeCamera, path: str | Path) -> Path:
    """Write the camera file atomically (a partial file is never left behind)."""
    from planning.atomic import write_json_atomic

    write_json_atomic(Path(path), camera.to_json())
    return Path(path)


def look_at(
    eye: tuple[float, float, float],
    target: tuple[float, float, float],
    up: tuple[float, float, float],
    size: tuple[int, int],
    fov_y_deg: float,
    source: str = "stand-in",
) -> PinholeCamera:
    """A distortion-free camera at ``eye`` looking at ``target`` with image-up along
    ``up`` and a vertical field of view of ``fov_y_deg`` (square pixels)."""
    eye_v, tgt = np.asarray(eye, float), np.asarray(target, float)
    fwd = tgt - eye_v
    fwd /= np.linalg.norm(fwd)
    down = -np.asarray(up, float)
    down -= fwd * (down @ fwd)
    down /= np.linalg.norm(down)
    right = np.cross(down, fwd)
    R = np.stack([right, down, fwd])
    t = -R @ eye_v
    w, h = size
    f = (h / 2) / math.tan(math.radians(fov_y_deg) / 2)
    K = np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])
    return PinholeCamera(K, R, t, (int(w), int(h)), np.zeros(5), source)


def from_gl_matrices(
    view: list[float] | np.ndarray,
    projection: list[float] | np.ndarray,
    size: tuple[int, int],
    source: str = "stand-in",
    pixel_shift: tuple[float, float] | None = None,
) -> PinholeCamera:
    """The pinhole camera of an OpenGL-style view and projection matrix pair (16 numbers
    each, column-major, as PyBullet's ``computeViewMatrix`` and
    ``computeProjectionMatrixFOV`` return them) for an image of ``size`` pixels.

    OpenGL's eye frame looks down ``-z`` with ``y`` up; OpenCV's looks down ``+z`` with
    ``y`` down, hence the flip of the second and third rows. ``pixel_shift`` is where
    the renderer puts OpenGL's window point ``(0, 0)`` (bottom-left corner, ``y``
    up) in our pixels (``(0, 0)`` = centre of the top-left pixel, ``v`` down): PyBullet's
    software renderer (``ER_TINY_RENDERER``, the stand-in's) samples window point
    ``(u, H - 1 - v)``, hence the default ``(0, H - 1)``, measured against rendered
    markers (tests/drivers/test_vision_data.py); an exact OpenGL rasteriser would be
    ``(-0.5, H - 0.5)``."""
    V = np.asarray(view, dtype=float).reshape(4, 4).T
    P = np.asarray(projection, dtype=float).reshape(4, 4).T
    flip = np.diag([1.0, -1.0, -1.0])
    R = flip @ V[:3, :3]
    t = flip @ V[:3, 3]
    w, h = size
    du, dv = (0.0, h - 1.0) if pixel_shift is None else pixel_shift
    # window x = (x_ndc + 1) w / 2 with x_ndc = P00 x_e / (-z_e) + P01 y_e / (-z_e) - P02,
    # and x_c = x_e, y_c = -y_e, z_c = -z_e; u = du + window x, v = dv - window y
    fx, skew = P[0, 0] * w / 2, -P[0, 1] * w / 2
    fy = P[1, 1] * h / 2
    cx = du + (1 - P[0, 2]) * w / 2
    cy = dv - (1 - P[1, 2]) * h / 2
    K = np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    # a proper rotation: an OpenGL view matrix is one, and so is the flip of two rows
    return PinholeCamera(K, R, t, (int(w), int(h)), np.zeros(5), source)
