"""A simulated camera above the stand-in's table: BGR images (the capture step) and the
ground truth the console shows as "stand-in ground truth" (class, id, table position,
pixel box). Renders with PyBullet's software renderer, so it needs no display."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from planning.camera import PinholeCamera, from_gl_matrices


@dataclass(frozen=True)
class SimDetection:
    """One object as the camera sees it, from the simulator's state (not a detector)."""

    cls: str
    id: str
    table_xy: tuple[float, float]
    box_px: tuple[float, float, float, float]  # x0, y0, x1, y1 in image pixels
    on: str | None = None
    confidence: float = 1.0


class SimCamera:
    """Straight down from ``height`` above the table centre; image ``x`` runs along
    table ``x``, image ``y`` along table ``y`` (row 0 at ``y`` = table size)."""

    def __init__(
        self,
        driver,
        width: int = 640,
        height: int = 640,
        camera_height: float = 1.6,
        margin: float = 0.05,
    ) -> None:
        self.driver = driver
        self.width, self.height = width, height
        sx, sy = driver.table_size
        self.centre = (sx / 2, sy / 2)
        self.camera_height = camera_height
        half = max(sx, sy) / 2 + margin
        self.fov = math.degrees(2 * math.atan(half / camera_height))
        self.near, self.far = 0.1, camera_height + 0.5
        cx, cy = self.centre
        self.view = p.computeViewMatrix((cx, cy, camera_height), (cx, cy, 0.0), (0.0, 1.0, 0.0))
        self.proj = p.computeProjectionMatrixFOV(self.fov, width / height, self.near, self.far)
        self._v = np.array(self.view).reshape(4, 4).T
        self._p = np.array(self.proj).reshape(4, 4).T

    def pinhole(self) -> PinholeCamera:
        """This camera as the shared pinhole model (``dbrp-camera/1``, planning/camera.py),
        so every saved image can carry its intrinsics and pose."""
        return from_gl_matrices(self.view, self.proj, (self.width, self.height), "stand-in")

    def __call__(self) -> SimCamera:
        """``driver.camera()`` and ``driver.camera`` both give the camera."""
        return self

    def grab(self, show_gripper: bool = False) -> np.ndarray:
        """The rendered image, BGR uint8 (H, W, 3). The gripper is left out unless asked
        for (a capture is taken with the arm parked out of view)."""
        hidden = [] if show_gripper else self.driver.hide_gripper()
        try:
            _, _, rgba, _, _ = p.getCameraImage(
                self.width,
                self.height,
                self.view,
                self.proj,
                renderer=p.ER_TINY_RENDERER,
                lightDirection=(0.4, -0.3, 1.0),
                shadow=0,
                physicsClientId=self.driver.client,
            )
        finally:
            if hidden:
                self.driver.show_gripper()
        img = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)
        return np.ascontiguousarray(img[:, :, 2::-1])

    def project(self, pts) -> np.ndarray:
        """Table points (N, 3) to pixel coordinates (N, 2)."""
        pts = np.atleast_2d(np.asarray(pts, float))
        hom = np.c_[pts, np.ones(len(pts))]
        clip = (self._p @ self._v @ hom.T).T
        ndc = clip[:, :3] / clip[:, 3:4]
        u = (ndc[:, 0] + 1) / 2 * self.width
        v = (1 - ndc[:, 1]) / 2 * self.height
        return np.c_[u, v]

    def pixel_to_table(self, u: float, v: float, z: float = 0.0) -> tuple[float, float]:
        """Inverse of :meth:`project` on the plane at height ``z``."""
        half = math.tan(math.radians(self.fov) / 2) * (self.camera_height - z)
        x = self.centre[0] + (2 * u / self.width - 1) * half * self.width / self.height
        y = self.centre[1] + (1 - 2 * v / self.height) * half
        return (x, y)

    def detections(self) -> list[SimDetection]:
        """Ground truth for every object: its pixel box from its axis-aligned bounds."""
        arr = self.driver.read_arrangement()
        out = []
        for oid, body in self.driver.bodies.items():
            lo, hi = p.getAABB(body, -1, physicsClientId=self.driver.client)
            for link in range(p.getNumJoints(body, physicsClientId=self.driver.client)):
                a, b = p.getAABB(body, link, physicsClientId=self.driver.client)
                lo, hi = np.minimum(lo, a), np.maximum(hi, b)
            corners = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            px = self.project(corners)
            x0, y0 = np.clip(px.min(axis=0), 0, [self.width - 1, self.height - 1])
            x1, y1 = np.clip(px.max(axis=0), 0, [self.width - 1, self.height - 1])
            obj = self.driver.scene.obj(oid)
            pos = arr.positions[oid]
            out.append(
                SimDetection(
                    cls=obj.cls,
                    id=oid,
                    table_xy=(round(pos[0], 4), round(pos[1], 4)),
                    box_px=(float(x0), float(y0), float(x1), float(y1)),
                    on=arr.on[oid],
                )
            )
        return out

    ground_truth = detections


def save_png(path, bgr: np.ndarray) -> None:
    """Write a BGR uint8 image as PNG (OpenCV); a failed write raises OSError."""
    import cv2

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(bgr))
    if not ok:
        raise OSError(f"{path}: OpenCV could not encode the image as PNG")
    with open(path, "wb") as f:
        f.write(buf.tobytes())
