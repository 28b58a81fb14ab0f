"""Render kitchen scenes for perception: images with their camera and ground truth.

A :class:`KitchenRenderer` owns one PyBullet client (DIRECT, software renderer). For
each image it builds the table and the scene's objects with per-instance colours from
a palette per class, turns objects by their quarter turn plus a few degrees, puts
stacked objects off-centre within their base's rim, lets the physics settle briefly,
checks that every object stayed where it was put (stacks on their bases), renders with
a jittered camera and light, and reads the ground truth from the segmentation mask.
The variation and the label format are in docs/architecture.md ("Vision data").
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from drivers.heights import bottoms, fits_inside, size_m
from drivers.render_labels import Settled, alone_counts, full_boxes, object_labels
from drivers.render_look import (  # re-exported: the renderer's public names
    JITTERS,
    PALETTES,
    STRONG_CAMERA,
    STRONG_LIGHT,
    TABLE_COLOURS,
    TABLE_PATTERNS,
    TRAINING,
    Appearance,
    Variation,
    draw_appearance,
    finish_image,
    variation,
)
from drivers.sim_bodies import create_body, hex_rgba, inner_half
from planning.camera import PinholeCamera, from_gl_matrices
from planning.catalogue import Catalogue, ObjectClass, default_catalogue
from planning.scene import Scene, resolve_positions

CAMERA_HEIGHT = 1.6  # m above the table centre
VIEW_MARGIN = 0.05  # m of table shown beyond the table's edge
SOLVER_ITERATIONS = 20
SETTLE_S = 0.25  # s of physics after the layout (objects are placed at their rest heights)
ALONE_SCALE = 2  # the "alone" renders behind visible_fraction are this much smaller
MOVE_TOLERANCE = 0.008  # m an object may drift while settling before the image is rejected

__all__ = [
    "ALONE_SCALE",
    "Appearance",
    "CAMERA_HEIGHT",
    "JITTERS",
    "KitchenRenderer",
    "MOVE_TOLERANCE",
    "PALETTES",
    "RenderRejected",
    "RenderedImage",
    "SETTLE_S",
    "SOLVER_ITERATIONS",
    "STRONG_CAMERA",
    "STRONG_LIGHT",
    "TABLE_COLOURS",
    "TABLE_PATTERNS",
    "TRAINING",
    "VIEW_MARGIN",
    "Variation",
    "draw_appearance",
    "finish_image",
    "variation",
]


@dataclass
class RenderedImage:
    """One rendered image: colour (BGR), its camera, the labels and the drawn conditions."""

    bgr: np.ndarray
    camera: PinholeCamera
    objects: list[dict]
    conditions: dict = field(default_factory=dict)


class RenderRejected(RuntimeError):
    """The physics did not keep the layout (an object slid or fell): draw another."""


def _extent(size: tuple[float, float], jitter_rad: float) -> tuple[float, float]:
    """Half extents along x, y of a footprint (world-aligned ``size``) turned a little."""
    c, s = abs(math.cos(jitter_rad)), abs(math.sin(jitter_rad))
    return (c * size[0] / 2 + s * size[1] / 2, s * size[0] / 2 + c * size[1] / 2)


def _is_round(cls: ObjectClass) -> bool:
    return cls.shape in ("sphere", "bowl", "cup")


@dataclass
class _Pose:
    x: float
    y: float
    bottom: float
    yaw_jitter: float  # rad


class KitchenRenderer:
    """Renders scenes on its own PyBullet client; ``close()`` when done."""

    def __init__(
        self, width: int = 640, height: int = 640, catalogue: Catalogue | None = None
    ) -> None:
        self.width, self.height = width, height
        self.catalogue = catalogue or default_catalogue()
        self.client = p.connect(p.DIRECT)

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def __enter__(self) -> KitchenRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ layout
    def _poses(
        self, scene: Scene, which: str, rng: random.Random, var: Variation
    ) -> dict[str, _Pose]:
        """Where each body goes: its root's cell, stacked objects offset within the
        room their base leaves, a small turn; neighbours from different stacks that
        would touch get neither turn nor offset (the scene keeps them apart)."""
        cat = self.catalogue
        cells = resolve_positions(scene, which)
        bases = {o.id: getattr(o, which).on for o in scene.objects}
        z0 = bottoms(scene, bases, cat)
        order = sorted(scene.ids, key=lambda oid: z0[oid])
        jit = {oid: math.radians(rng.uniform(-var.yaw_deg, var.yaw_deg)) for oid in scene.ids}
        draws = {oid: (rng.random(), rng.random(), rng.random()) for oid in scene.ids}

        def layout(frozen: set[str]) -> dict[str, _Pose]:
            poses: dict[str, _Pose] = {}
            for oid in order:
                j = 0.0 if oid in frozen else jit[oid]
                b = bases[oid]
                if b is None:
                    x, y = scene.cell_to_m(cells[oid])
                    poses[oid] = _Pose(x, y, z0[oid], j)
                    continue
                bp = poses[b]
                dx, dy = self._offset_room(scene, oid, b, j, bp.yaw_jitter)
                if oid in frozen or draws[oid][0] >= var.offset_prob:
                    dx = dy = 0.0
                if _is_round(cat.get(scene.obj(b).cls)) and fits_inside(
                    cat, size_m(scene, oid), scene.obj(b).cls, size_m(scene, b)
                ):
                    rad = min(dx, dy) * math.sqrt(draws[oid][1])
                    ang = 2 * math.pi * draws[oid][2]
                    ox, oy = rad * math.cos(ang), rad * math.sin(ang)
                else:
                    ox, oy = dx * (2 * draws[oid][1] - 1), dy * (2 * draws[oid][2] - 1)
                poses[oid] = _Pose(bp.x + ox, bp.y + oy, z0[oid], j)
            return poses

        poses = layout(set())
        rects = {oid: self._rect(scene, oid, poses[oid]) for oid in scene.ids}
        root = {oid: oid for oid in scene.ids}
        for oid in order:
            if bases[oid] is not None:
                root[oid] = root[bases[oid]]
        frozen: set[str] = set()
        ids = scene.ids
        for i, a in enumerate(ids):
            for bb in ids[i + 1 :]:
                if root[a] != root[bb] and _near(rects[a], rects[bb], 0.002):
                    frozen |= {m for m in ids if root[m] in (root[a], root[bb])}
        return layout(frozen) if frozen else poses

    def _rect(self, scene: Scene, oid: str, pose: _Pose) -> tuple[float, float, float, float]:
        ex, ey = _extent(size_m(scene, oid), pose.yaw_jitter)
        return (pose.x - ex, pose.x + ex, pose.y - ey, pose.y + ey)

    def _offset_room(
        self, scene: Scene, oid: str, base: str, jitter: float, base_jitter: float
    ) -> tuple[float, float]:
        """How far (m, along x and y) a child may sit off its base's centre."""
        cat = self.catalogue
        bcls = cat.get(scene.obj(base).cls)
        bsize = size_m(scene, base)
        csize = size_m(scene, oid)
        ccls = cat.get(scene.obj(oid).cls)
        ex, ey = _extent(csize, jitter)
        margin = 0.004 + math.sin(abs(base_jitter)) * max(bsize) / 2
        if fits_inside(cat, csize, bcls.name, bsize):
            kind, ix, iy = inner_half(bcls, bsize)
            if kind == "round":
                reach = min(csize) / 2 if _is_round(ccls) else math.hypot(ex, ey)
                r = max(ix - reach - margin, 0.0)
                return (r, r)
            return (max(ix - ex - margin, 0.0), max(iy - ey - margin, 0.0))
        if bcls.rest >= bcls.height - 1e-9:  # a flat top (a box): stay on it
            return (
                max(bsize[0] / 2 - ex - margin, 0.0) * 0.8,
                max(bsize[1] / 2 - ey - margin, 0.0) * 0.8,
            )
        # across a rim: a little, so the rim still carries it
        return (0.15 * bsize[0] / 2, 0.15 * bsize[1] / 2)

    def _build(self, scene: Scene, poses: dict[str, _Pose], look: Appearance) -> dict[str, int]:
        c = self.client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(1 / 240, physicsClientId=c)
        p.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS, physicsClientId=c)
        sx, sy = scene.grid[0] * scene.resolution, scene.grid[1] * scene.resolution
        half = (sx / 2 + 0.4, sy / 2 + 0.4, 0.02)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=hex_rgba(look.table_colour), physicsClientId=c
        )
        self.table = p.createMultiBody(
            0, col, vis, basePosition=(sx / 2, sy / 2, -0.02), physicsClientId=c
        )
        p.changeDynamics(self.table, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=c)
        bodies = {}
        for o in scene.objects:
            cls = self.catalogue.get(o.cls)
            pose = poses[o.id]
            yaw = look.quadrant[o.id] * math.pi / 2 + pose.yaw_jitter
            bodies[o.id] = create_body(
                c,
                cls,
                cls.footprint,
                (pose.x, pose.y, pose.bottom + cls.height / 2 + 0.001),
                yaw=yaw,
                colour=hex_rgba(look.colours[o.id]),
            )
        return bodies

    def _settle_and_check(
        self, scene: Scene, which: str, bodies: dict[str, int], poses: dict[str, _Pose]
    ) -> dict[str, tuple[tuple[float, float, float], tuple[float, float, float, float]]]:
        c = self.client
        for _ in range(int(SETTLE_S * 240)):
            p.stepSimulation(physicsClientId=c)
        out = {}
        for o in scene.objects:
            pos, orn = p.getBasePositionAndOrientation(bodies[o.id], physicsClientId=c)
            want = poses[o.id]
            drift = math.hypot(pos[0] - want.x, pos[1] - want.y)
            h = self.catalogue.get(o.cls).height
            sink = abs(pos[2] - h / 2 - want.bottom)
            base = getattr(o, which).on
            if drift > MOVE_TOLERANCE or sink > 0.015:
                where = f"on {base}" if base else "on the table"
                raise RenderRejected(
                    f"{o.id} ({where}) moved {drift * 1000:.0f} mm "
                    f"and sank {sink * 1000:.0f} mm while settling"
                )
            below = self.table if base is None else bodies[base]
            if not p.getContactPoints(bodies[o.id], below, physicsClientId=c):
                raise RenderRejected(f"{o.id} does not touch {base or 'the table'}")
            out[o.id] = (pos, orn)
        return out

    # ------------------------------------------------------------------ camera, light
    def _camera(self, scene: Scene, rng: random.Random, var: Variation):
        sx, sy = scene.grid[0] * scene.resolution, scene.grid[1] * scene.resolution
        cx, cy = sx / 2, sy / 2
        half = max(sx, sy) / 2 + VIEW_MARGIN
        fov = math.degrees(2 * math.atan(half / CAMERA_HEIGHT))
        eye = (
            cx + rng.uniform(-var.eye_xy, var.eye_xy),
            cy + rng.uniform(-var.eye_xy, var.eye_xy),
            CAMERA_HEIGHT + rng.uniform(-var.eye_z, var.eye_z),
        )
        target = (
            cx + rng.uniform(-var.target_xy, var.target_xy),
            cy + rng.uniform(-var.target_xy, var.target_xy),
            0.0,
        )
        roll = math.radians(rng.uniform(-var.roll_deg, var.roll_deg))
        up = (math.sin(roll), math.cos(roll), 0.0)
        view = p.computeViewMatrix(eye, target, up)
        proj = p.computeProjectionMatrixFOV(fov, self.width / self.height, 0.1, CAMERA_HEIGHT + 1.0)
        return view, proj, {"eye": [round(v, 4) for v in eye], "fov_deg": round(fov, 4)}

    def _light(self, rng: random.Random, var: Variation) -> dict:
        elev = math.radians(rng.uniform(*var.light_elevation))
        az = rng.uniform(0, 2 * math.pi)
        ambient = rng.uniform(*var.ambient)
        diffuse = max(rng.uniform(*var.brightness) - ambient, 0.05)
        return {
            "lightDirection": (
                math.cos(elev) * math.cos(az),
                math.cos(elev) * math.sin(az),
                math.sin(elev),
            ),
            "lightColor": tuple(1 + rng.uniform(-var.tint, var.tint) for _ in range(3)),
            "lightAmbientCoeff": ambient,
            "lightDiffuseCoeff": diffuse,
            "lightSpecularCoeff": rng.uniform(*var.specular),
        }

    def _shoot(self, view, proj, light: dict, scale: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Colour (BGR) and the body id of every pixel; ``scale`` > 1 renders a
        smaller image of the same view (for counting pixels only)."""
        w, h = self.width // scale, self.height // scale
        _, _, rgba, _, seg = p.getCameraImage(
            w,
            h,
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
            shadow=0,
            physicsClientId=self.client,
            **light,
        )
        img = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
        seg = np.asarray(seg, dtype=np.int64).reshape(h, w)
        body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        return np.ascontiguousarray(img[:, :, 2::-1]), body

    # ------------------------------------------------------------------ one image
    def render(
        self,
        scene: Scene,
        which: str,
        look: Appearance,
        rng: random.Random,
        var: Variation = TRAINING,
    ) -> RenderedImage:
        """The ``which`` ("start" or "goal") arrangement of ``scene`` as one image with
        its camera and labels. Raises :class:`RenderRejected` when the physics moved
        something (the caller draws another layout)."""
        poses = self._poses(scene, which, rng, var)
        bodies = self._build(scene, poses, look)
        settled = self._settle_and_check(scene, which, bodies, poses)
        view, proj, cam_info = self._camera(scene, rng, var)
        cam = from_gl_matrices(view, proj, (self.width, self.height), "stand-in")
        light = self._light(rng, var)
        bgr, seg = self._shoot(view, proj, light)
        gain = rng.uniform(*var.gain)
        sigma = rng.uniform(*var.noise)
        bgr = finish_image(bgr, seg == self.table, cam, look, gain, sigma, rng)
        objects = self._labels(scene, which, bodies, settled, seg, cam, look, view, proj, light)
        cond = {
            "camera": cam_info,
            "light": {k: _round(v) for k, v in light.items()},
            "gain": round(gain, 3),
            "noise_sigma": round(sigma, 2),
            "table": {"colour": look.table_colour, "pattern": look.table_pattern},
        }
        return RenderedImage(bgr, cam, objects, cond)

    def _labels(
        self,
        scene: Scene,
        which: str,
        bodies: dict[str, int],
        settled: Settled,
        seg: np.ndarray,
        cam: PinholeCamera,
        look: Appearance,
        view: Sequence[float],
        proj: Sequence[float],
        light: dict,
    ) -> list[dict]:
        """The image's labels (``drivers.render_labels``)."""
        boxes = full_boxes(scene, self.catalogue, settled, cam, (self.width, self.height))
        visible = {oid: int(np.count_nonzero(seg == b)) for oid, b in bodies.items()}

        def shoot_seg() -> np.ndarray:
            return self._shoot(view, proj, light, ALONE_SCALE)[1]

        alone = alone_counts(self.client, scene.ids, bodies, boxes, visible, shoot_seg, ALONE_SCALE)
        return object_labels(
            scene, which, self.catalogue, bodies, settled, seg, cam, look, boxes, visible, alone
        )


def _near(a, b, gap: float) -> bool:
    return not (a[1] + gap < b[0] or b[1] + gap < a[0] or a[3] + gap < b[2] or b[3] + gap < a[2])


def _round(v):
    if isinstance(v, tuple | list):
        return [round(float(x), 4) for x in v]
    return round(float(v), 4)
