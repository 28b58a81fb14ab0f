"""Camera calibration to the table frame (metres), producing a ``dbrp-camera/1`` file.

Three sources (``dbrp calibrate``):

- the stand-in's own camera file (exact; checked and passed on);
- four or more marked points with known table positions (``x, y`` and, optionally,
  a height ``z``: a point on top of an object of known height);
- one image of a ChArUco board (OpenCV's ``aruco`` module) lying face up on the
  table at a known place.

Points and board give the pose by ``cv2.calibrateCamera`` on the one view (principal
point at the image centre, square pixels, no lens distortion), or by
``cv2.solvePnP`` when the intrinsics are given (``K`` from an earlier calibration).
A camera looking straight down at points that all lie on one plane cannot tell its
focal length from its height; in that case the result says so (``warning``), and
heights above the table will be off: give ``K`` or points at known heights.

Points that cannot fix a camera (not finite, fewer than four distinct, all on one
line) and a result that does not explain its own points (RMS reprojection error over
:data:`MAX_ERROR_PX`, or a fitted focal length no lens has) are refused with a
:class:`CalibrationError` rather than passed on with a warning: a camera file from
mis-paired points would misplace every object it is used for.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from planning.camera import CameraFileError, PinholeCamera, load_camera

POINTS_FORMAT = "dbrp-calibration-points/1"
FLAT_TILT_DEG = 12.0  # below this tilt a single plane view does not fix the focal length
# RMS: hand-marked points land within a pixel or two, and a lens's plain barrel
# distortion (which a fit without K cannot model) adds a few more on a large image; beyond
# this the points are mis-paired or mistyped, and the camera would misplace every object
MAX_ERROR_PX = 5.0  # px, or MAX_ERROR_SHARE of the image's long side where that is more
MAX_ERROR_SHARE = 0.005
# a focal length outside (0.2, 20) x the image's long side is no lens a table camera has
FOCAL_RANGE = (0.2, 20.0)


class CalibrationError(ValueError):
    """Calibration input could not be used; the message names the file and the field."""


@dataclass(frozen=True)
class Calibration:
    camera: PinholeCamera
    error_px: float
    points: int
    warning: str | None = None


# ----------------------------------------------------------------------------- stand-in


def from_sim(path: str | Path) -> Calibration:
    """The stand-in's camera file, checked (it is exact: error 0)."""
    try:
        cam = load_camera(path)
    except CameraFileError as exc:
        raise CalibrationError(str(exc)) from None
    cam = PinholeCamera(cam.K, cam.R, cam.t, cam.size, cam.dist, "stand-in", 0.0)
    return Calibration(cam, 0.0, 0)


# ----------------------------------------------------------------------------- points


def from_points(
    pixels: np.ndarray,
    table: np.ndarray,
    image_size: tuple[int, int],
    K: np.ndarray | None = None,
    dist: np.ndarray | None = None,
    source: str = "points",
) -> Calibration:
    """Pose (and, without ``K``, focal length) from ``N >= 4`` pixel / table pairs;
    ``table`` is ``(N, 2)`` (on the table) or ``(N, 3)``."""
    px = np.asarray(pixels, np.float64).reshape(-1, 2)
    obj = np.asarray(table, np.float64)
    if obj.ndim != 2 or obj.shape[1] not in (2, 3):
        raise CalibrationError("table points must be (x, y) or (x, y, z)")
    if obj.shape[1] == 2:
        obj = np.c_[obj, np.zeros(len(obj))]
    if len(px) != len(obj):
        raise CalibrationError(f"{len(px)} pixels but {len(obj)} table points")
    if len(px) < 4:
        raise CalibrationError(f"need at least 4 points, got {len(px)}")
    check_spread(px, obj)
    w, h = image_size
    focal_fitted = K is None
    flat = bool(np.ptp(obj[:, 2]) < 1e-9)
    warning = None
    d = np.zeros(5) if dist is None else np.asarray(dist, np.float64)
    if K is not None:
        K = np.asarray(K, np.float64)
        ok, rvec, tvec = cv2.solvePnP(obj, px, K, d, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            raise CalibrationError("solvePnP found no pose for these points")
    else:
        if not flat and len(px) < 6:
            raise CalibrationError(
                "points at several heights without K: need at least 6 to fix the focal length"
            )
        K0 = np.array([[max(w, h), 0, (w - 1) / 2], [0, max(w, h), (h - 1) / 2], [0, 0, 1.0]])
        flags = (
            cv2.CALIB_USE_INTRINSIC_GUESS
            | cv2.CALIB_FIX_PRINCIPAL_POINT
            | cv2.CALIB_FIX_ASPECT_RATIO
            | cv2.CALIB_ZERO_TANGENT_DIST
            | cv2.CALIB_FIX_K1
            | cv2.CALIB_FIX_K2
            | cv2.CALIB_FIX_K3
        )
        if flat:
            # the plane must be z = 0 in calibrateCamera's object frame
            z0 = obj[0, 2]
            objs = [(obj - [0, 0, z0]).astype(np.float32)]
        else:
            objs = [obj.astype(np.float32)]
        K0 = _initial_focal(objs[0], px, K0) if flat else K0
        _, K, d, rvecs, tvecs = cv2.calibrateCamera(
            objs, [px.astype(np.float32)], (w, h), K0, np.zeros(5), flags=flags
        )
        rvec, tvec = rvecs[0], tvecs[0]
        if flat:
            R0, _ = cv2.Rodrigues(rvec)
            tvec = tvec.reshape(3) - z0 * R0[:, 2]  # undo the shift to z = 0
            tilt = math.degrees(math.acos(min(1.0, abs(float(R0[2, 2])))))
            if tilt < FLAT_TILT_DEG:
                warning = (
                    f"all points lie on one plane seen almost straight on (tilt {tilt:.0f} deg): "
                    "the focal length and the camera's height are not separable; positions "
                    "on that plane are right, heights above it are not. Give K "
                    "(--intrinsics) or points at known heights."
                )
    R, _ = cv2.Rodrigues(rvec)
    t = np.asarray(tvec, float).reshape(3)
    cam = PinholeCamera(
        np.asarray(K, float), R, t, (int(w), int(h)), np.asarray(d, float).reshape(-1)[:5], source
    )
    err = reprojection_error(cam, obj, px)
    cam = PinholeCamera(cam.K, cam.R, cam.t, cam.size, cam.dist, source, err)
    if cam.centre[2] <= 0:
        raise CalibrationError("the points put the camera below the table: check their order")
    check_fit(cam, err, len(px), focal_fitted)
    return Calibration(cam, err, len(px), warning)


def check_fit(cam: PinholeCamera, err: float, n: int, focal_fitted: bool) -> None:
    """Refuse a camera that does not explain its own points (RMS error over
    :data:`MAX_ERROR_PX`, or :data:`MAX_ERROR_SHARE` of a large image's side) or whose
    fitted focal length no lens has: mis-paired points still "solve", and a refusal writes
    nothing, where a warning would leave a camera file that misplaces every object."""
    f, side = float(cam.K[0, 0]), max(cam.size)
    limit = max(MAX_ERROR_PX, MAX_ERROR_SHARE * side)
    if err > limit:
        raise CalibrationError(
            f"reprojection error {err:.1f} px over {n} points (at most {limit:.1f} for a "
            f"{cam.size[0]}x{cam.size[1]} image): the pixels and table positions do not fit "
            "one camera; check that each pixel is paired with its own table point, or, for "
            "a lens with strong distortion, give its K and distortion (--intrinsics)"
        )
    lo, hi = FOCAL_RANGE
    if focal_fitted and not lo * side < f < hi * side:
        raise CalibrationError(
            f"the fitted focal length f = {f:.1f} px is implausible for a {cam.size[0]}x"
            f"{cam.size[1]} image (expected {lo * side:.0f}..{hi * side:.0f}); check the "
            "points, or give K (--intrinsics)"
        )


def check_spread(px: np.ndarray, table: np.ndarray) -> None:
    """Finite points, at least 4 distinct pixels and table points, neither all on one
    line: otherwise the solve returns a camera (even "error 0.000 px") that means nothing."""
    if not (np.all(np.isfinite(px)) and np.all(np.isfinite(table))):
        raise CalibrationError("every pixel and table coordinate must be a finite number")
    for name, pts, tol in (("pixels", px, 0.5), ("table points", table, 1e-4)):
        distinct = len(np.unique(np.round(pts / tol), axis=0))
        if distinct < 4:
            raise CalibrationError(f"only {distinct} distinct {name}; need at least 4")
        spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        if spread[1] < 1e-3 * spread[0]:
            raise CalibrationError(f"the {name} all lie on one line; mark points spread out")


def _initial_focal(obj: np.ndarray, px: np.ndarray, K0: np.ndarray) -> np.ndarray:
    """Focal length from the plane's homography (Zhang's constraints with the
    principal point known); falls back to ``K0`` when the view is too frontal."""
    H, _ = cv2.findHomography(obj[:, :2].astype(np.float64), px)
    if H is None:
        return K0
    cx, cy = K0[0, 2], K0[1, 2]
    T = np.array([[1, 0, -cx], [0, 1, -cy], [0, 0, 1.0]])
    Hc = T @ H
    h1, h2 = Hc[:, 0], Hc[:, 1]
    # orthogonality: h1' W h2 = 0 with W = diag(1/f^2, 1/f^2, 1)
    num = -(h1[2] * h2[2])
    den = h1[0] * h2[0] + h1[1] * h2[1]
    f2 = den / num if abs(num) > 1e-12 else -1
    if not np.isfinite(f2) or f2 <= 0:
        # equal norms: (h1x^2 + h1y^2 - h2x^2 - h2y^2)/f^2 + h1z^2 - h2z^2 = 0
        num2 = h2[2] ** 2 - h1[2] ** 2
        den2 = h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2
        f2 = den2 / num2 if abs(num2) > 1e-12 else -1
    if not np.isfinite(f2) or f2 <= 0:
        return K0
    f = math.sqrt(f2)
    if not 0.2 * K0[0, 0] < f < 20 * K0[0, 0]:
        return K0
    K = K0.copy()
    K[0, 0] = K[1, 1] = f
    return K


def reprojection_error(cam: PinholeCamera, table: np.ndarray, pixels: np.ndarray) -> float:
    """RMS distance in pixels between the points' projections and where they were marked."""
    d = cam.project(np.asarray(table, float)) - np.asarray(pixels, float)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def read_points(
    path: str | Path,
) -> tuple[np.ndarray, np.ndarray, tuple[int, int], np.ndarray | None]:
    """A ``dbrp-calibration-points/1`` file::

    {"format": "dbrp-calibration-points/1", "image_size": [W, H],
     "points": [{"pixel": [u, v], "table": [x, y] | [x, y, z]}, ...],
     "K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]   (optional)}
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise CalibrationError(f"{path}: no such points file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{path}: cannot read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"{path}: not JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(data, dict) or data.get("format") != POINTS_FORMAT:
        raise CalibrationError(f"{path}: field 'format' must be {POINTS_FORMAT!r}")
    try:
        w, h = (int(v) for v in data["image_size"])
    except (KeyError, TypeError, ValueError):
        raise CalibrationError(f"{path}: field 'image_size' must be [W, H]") from None
    raw = data.get("points")
    if not isinstance(raw, list):
        raise CalibrationError(f"{path}: field 'points' must be a list")
    px, tb = [], []
    for k, p in enumerate(raw):
        try:
            u = [float(v) for v in p["pixel"]]
            xyz = [float(v) for v in p["table"]]
            if len(u) != 2 or len(xyz) not in (2, 3):
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise CalibrationError(
                f"{path}: points[{k}]: expected {{'pixel': [u, v], 'table': [x, y(, z)]}}"
            ) from None
        if not all(math.isfinite(v) for v in u + xyz):
            raise CalibrationError(f"{path}: points[{k}]: coordinates must be finite numbers")
        px.append(u)
        tb.append(xyz + [0.0] * (3 - len(xyz)))
    K = _read_k(data["K"], path) if "K" in data else None
    return np.array(px), np.array(tb), (w, h), K


def _read_k(value: object, path: Path) -> np.ndarray:
    """A points file's ``K``: a 3x3 matrix of finite numbers with positive focal lengths."""
    bad = CalibrationError(
        f"{path}: field 'K' must be a 3x3 matrix of numbers [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]"
    )
    try:
        K = np.asarray(value, float)
    except (TypeError, ValueError):
        raise bad from None
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise bad
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise CalibrationError(f"{path}: field 'K': focal lengths fx, fy must be positive")
    return K


# ----------------------------------------------------------------------------- board


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: ``squares`` (columns, rows), square and marker side (metres),
    the ArUco dictionary, and where it lies: its printed top-left corner at table
    ``origin``, its top edge along table ``x`` turned by ``yaw_deg``; lying face up,
    its rows run towards table ``-y`` (the print's "down")."""

    squares: tuple[int, int] = (7, 5)
    square: float = 0.04
    marker: float = 0.03
    dictionary: str = "DICT_4X4_50"
    origin: tuple[float, float] = (0.0, 0.0)
    yaw_deg: float = 0.0

    @classmethod
    def parse(cls, text: str) -> BoardSpec:
        """``squares=7x5,square=0.04,marker=0.03,dict=DICT_4X4_50,origin=0.3:0.6,yaw=0``."""
        kw: dict = {}
        for part in filter(None, (s.strip() for s in text.split(","))):
            if "=" not in part:
                raise CalibrationError(f"--board-spec: {part!r} is not key=value")
            k, v = (s.strip() for s in part.split("=", 1))
            try:
                if k == "squares":
                    a, b = v.lower().split("x")
                    kw["squares"] = (int(a), int(b))
                elif k in ("square", "marker"):
                    kw[k] = float(v)
                elif k == "dict":
                    kw["dictionary"] = v if v.startswith("DICT_") else f"DICT_{v}"
                elif k == "origin":
                    a, b = v.split(":")
                    kw["origin"] = (float(a), float(b))
                elif k == "yaw":
                    kw["yaw_deg"] = float(v)
                else:
                    raise CalibrationError(f"--board-spec: unknown key {k!r}")
            except CalibrationError:
                raise
            except ValueError:
                raise CalibrationError(f"--board-spec: bad value for {k!r}: {v!r}") from None
        spec = cls(**kw)
        if not hasattr(cv2.aruco, spec.dictionary):
            raise CalibrationError(f"--board-spec: unknown ArUco dictionary {spec.dictionary!r}")
        if spec.marker >= spec.square or spec.marker <= 0 or min(spec.squares) < 2:
            raise CalibrationError("--board-spec: need marker < square and at least 2x2 squares")
        return spec

    def board(self):
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(self.squares, self.square, self.marker, d)

    def to_table(self, pts: np.ndarray) -> np.ndarray:
        """Board-frame points ``(N, 3)`` to table metres (face up: board y -> table -y)."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        flip = np.diag([1.0, -1.0, -1.0])
        return np.asarray(pts, float) @ (rz @ flip).T + [self.origin[0], self.origin[1], 0.0]


def board_image(spec: BoardSpec, px_per_m: float = 4000.0) -> np.ndarray:
    """The printable board (grey uint8), ``px_per_m`` pixels per metre, no margin."""
    w = int(round(spec.squares[0] * spec.square * px_per_m))
    h = int(round(spec.squares[1] * spec.square * px_per_m))
    return spec.board().generateImage((w, h), marginSize=0, borderBits=1)


def from_board(
    image: np.ndarray, spec: BoardSpec, K: np.ndarray | None = None, dist=None
) -> Calibration:
    """Detect the board's corners in a BGR or grey image and calibrate from them."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    board = spec.board()
    detector = cv2.aruco.CharucoDetector(board)
    corners, ids, _, marker_ids = detector.detectBoard(grey)
    n = 0 if ids is None else len(ids)
    if n < 6:
        m = 0 if marker_ids is None else len(marker_ids)
        raise CalibrationError(
            f"board: found {n} ChArUco corners ({m} markers); need at least 6 "
            "(check --board-spec: squares, dictionary)"
        )
    obj_board = board.getChessboardCorners()[ids.reshape(-1)]
    table = spec.to_table(obj_board)
    h, w = grey.shape[:2]
    cal = from_points(corners.reshape(-1, 2), table, (w, h), K, dist, source="board")
    return cal
