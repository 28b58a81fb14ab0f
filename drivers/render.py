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

import colorsys
import math
import random
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from drivers.heights import bottoms, fits_inside, size_m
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

PALETTES: dict[str, tuple[str, ...]] = {
    "fork": ("#c0c0c8", "#9098a4", "#d0d0d8", "#707884", "#c8b070", "#303030", "#3050a0"),
    "spoon": ("#a8a8b8", "#c0c0c8", "#8890a0", "#d0d0d8", "#c8b070", "#202020", "#a03030"),
    "knife": ("#202020", "#5a3a22", "#303848", "#802020", "#e0e0e0"),  # the handle
    "apple": ("#d03030", "#b82828", "#e04a30", "#88b830", "#d8b030", "#a02040"),
    "pear": ("#b8c040", "#c8c858", "#a0b038", "#d0b048", "#98a040"),
    "banana": ("#f0d040", "#e8c830", "#f0e060", "#d8c040", "#c8c850"),
    "paper-cup": ("#f0f0e0", "#e8e0d0", "#f8f8f8", "#c8a878", "#e0f0f0", "#f0d8d8"),
    "mug": ("#4060c0", "#c03030", "#f0f0f0", "#308050", "#303030", "#e0b020", "#8050a0"),
    "bowl": ("#e09040", "#f0f0f0", "#4080c0", "#c04040", "#60a060", "#d0c0a0"),
    "basket": ("#a07040", "#b08050", "#906030", "#c09860", "#806040"),
    "box": ("#8a6a4a", "#a08060", "#c0a070", "#707070", "#a04030", "#3060a0"),
    "pot": ("#606068", "#303034", "#a0a0a8", "#b06030", "#902820", "#404858"),
}
TABLE_COLOURS = ("#7e8a78", "#b08858", "#d0c4a8", "#5a6068", "#4a6a58", "#8a6a50", "#a89078")
TABLE_PATTERNS = ("plain", "wood", "speckle", "checker", "cloth")


@dataclass(frozen=True)
class Variation:
    """Ranges of the per-image variation (a draw is uniform within each)."""

    eye_xy: float = 0.02  # m, camera position jitter
    eye_z: float = 0.03
    target_xy: float = 0.01  # m, where it looks
    roll_deg: float = 1.5
    light_elevation: tuple[float, float] = (45.0, 85.0)  # degrees above the table
    ambient: tuple[float, float] = (0.45, 0.7)
    brightness: tuple[float, float] = (0.85, 1.02)  # ambient + diffuse
    specular: tuple[float, float] = (0.0, 0.15)
    tint: float = 0.08  # light colour: 1 +- tint per channel
    gain: tuple[float, float] = (0.88, 1.12)  # overall brightness after rendering
    noise: tuple[float, float] = (0.0, 3.0)  # pixel noise sigma (grey levels)
    yaw_deg: float = 4.0  # per-object turn beyond its quarter turn
    offset_prob: float = 0.75  # chance a stacked object sits off-centre


TRAINING = Variation()
STRONG_CAMERA = dict(eye_xy=0.08, eye_z=0.12, target_xy=0.04, roll_deg=6.0)
STRONG_LIGHT = dict(
    light_elevation=(20.0, 90.0),
    ambient=(0.25, 0.9),
    brightness=(0.55, 1.3),
    specular=(0.0, 0.5),
    tint=0.25,
    gain=(0.6, 1.4),
    noise=(0.0, 7.0),
)
JITTERS = ("none", "camera", "light", "both")


def variation(jitter: str) -> Variation:
    """The training range ("none") or a stronger camera and/or light jitter beyond it,
    for measuring how perception degrades."""
    if jitter not in JITTERS:
        raise ValueError(f"jitter must be one of {', '.join(JITTERS)}, got {jitter!r}")
    kw: dict = {}
    if jitter in ("camera", "both"):
        kw.update(STRONG_CAMERA)
    if jitter in ("light", "both"):
        kw.update(STRONG_LIGHT)
    return Variation(**kw)


@dataclass(frozen=True)
class Appearance:
    """What stays the same in both images of a pair: instance colours, quarter turns
    and the table."""

    colours: dict[str, str]
    quadrant: dict[str, int]  # 0..3 quarter turns from the catalogue's orientation
    table_colour: str
    table_pattern: str
    table_seed: int


@dataclass
class RenderedImage:
    bgr: np.ndarray
    camera: PinholeCamera
    objects: list[dict]
    conditions: dict = field(default_factory=dict)


class RenderRejected(RuntimeError):
    """The physics did not keep the layout (an object slid or fell): draw another."""


def _jitter_hex(rng: random.Random, colour: str, amount: float) -> str:
    r, g, b, _ = hex_rgba(colour)
    h, s, v = colorsys.rgb_to_hsv(r, g, b)
    h = (h + rng.uniform(-0.02, 0.02) * amount) % 1.0
    s = min(1.0, max(0.0, s * (1 + rng.uniform(-0.15, 0.15) * amount)))
    v = min(1.0, max(0.0, v * (1 + rng.uniform(-0.12, 0.12) * amount)))
    r, g, b = colorsys.hsv_to_rgb(h, s, v)
    return "#{:02x}{:02x}{:02x}".format(*(int(round(c * 255)) for c in (r, g, b)))


def draw_appearance(rng: random.Random, scene: Scene, catalogue: Catalogue) -> Appearance:
    """Per-instance colour (a palette entry, half the time slightly shifted, so some
    duplicates look identical) and quarter turn consistent with the scene's size."""
    colours, quadrant = {}, {}
    res = scene.resolution
    for o in scene.objects:
        cls = catalogue.get(o.cls)
        pal = PALETTES.get(o.cls, (cls.colour,))
        c = rng.choice(pal)
        colours[o.id] = c if rng.random() < 0.5 else _jitter_hex(rng, c, 1.0)
        cells = (round(cls.footprint[0] / res), round(cls.footprint[1] / res))
        if cells[0] == cells[1]:
            quadrant[o.id] = rng.randrange(4)
        elif tuple(o.size) == cells:
            quadrant[o.id] = rng.choice((0, 2))
        else:
            quadrant[o.id] = rng.choice((1, 3))
    return Appearance(
        colours,
        quadrant,
        _jitter_hex(rng, rng.choice(TABLE_COLOURS), 0.5),
        rng.choice(TABLE_PATTERNS),
        rng.randrange(2**31),
    )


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
        bgr = self._finish(bgr, seg == self.table, cam, look, gain, sigma, rng)
        objects = self._labels(scene, which, bodies, settled, seg, cam, look, view, proj, light)
        cond = {
            "camera": cam_info,
            "light": {k: _round(v) for k, v in light.items()},
            "gain": round(gain, 3),
            "noise_sigma": round(sigma, 2),
            "table": {"colour": look.table_colour, "pattern": look.table_pattern},
        }
        return RenderedImage(bgr, cam, objects, cond)

    def _finish(
        self,
        bgr: np.ndarray,
        table: np.ndarray,
        cam: PinholeCamera,
        look: Appearance,
        gain: float,
        sigma: float,
        rng: random.Random,
    ) -> np.ndarray:
        """Table texture (in table coordinates, so it moves with the camera), brightness
        and sensor noise."""
        h, w = table.shape
        tex: np.ndarray = np.ones((h, w), dtype=np.float32)
        if look.table_pattern != "plain":
            # the table point under every pixel (its ray at z = 0)
            x, y = _table_grid(cam)
            trng = np.random.default_rng(look.table_seed)
            if look.table_pattern == "wood":
                ph = trng.uniform(0, 6.3, 3)
                wav = np.sin(2 * np.pi * (y * 9 + 0.35 * np.sin(x * 3 + ph[0])) + ph[1])
                tex = 1 + 0.07 * wav + 0.03 * np.sin(2 * np.pi * y * 41 + ph[2])
            elif look.table_pattern == "checker":
                s = trng.uniform(0.04, 0.1)
                tex = np.where((np.floor(x / s) + np.floor(y / s)) % 2 == 0, 1.0, 0.82)
            elif look.table_pattern == "cloth":
                s = trng.uniform(0.004, 0.008)
                tex = 1 + 0.05 * np.sin(2 * np.pi * x / s) * np.sin(2 * np.pi * y / s)
            else:  # speckle
                tex = 1 + 0.06 * trng.standard_normal((h, w), dtype=np.float32)
        tex = np.where(table, tex.astype(np.float32), np.float32(1.0)) * np.float32(gain)
        out = bgr.astype(np.float32) * tex[:, :, None]
        if sigma > 0:
            nrng = np.random.default_rng(rng.randrange(2**31))
            out += sigma * nrng.standard_normal(out.shape, dtype=np.float32)
        return np.clip(out + 0.5, 0, 255).astype(np.uint8)

    def _labels(self, scene, which, bodies, settled, seg, cam, look, view, proj, light):
        cat = self.catalogue
        W, H = self.width, self.height
        full_boxes = {}
        for o in scene.objects:
            cls = cat.get(o.cls)
            pos, orn = settled[o.id]
            Rm = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            fx, fy = cls.footprint[0] / 2, cls.footprint[1] / 2
            hz = cls.height / 2
            corners = np.array([[a, b, c] for a in (-fx, fx) for b in (-fy, fy) for c in (-hz, hz)])
            world = corners @ Rm.T + np.asarray(pos)
            px = cam.project(world)
            lo = np.clip(px.min(axis=0), -0.5, [W - 0.5, H - 0.5])
            hi = np.clip(px.max(axis=0), -0.5, [W - 0.5, H - 0.5])
            full_boxes[o.id] = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        visible = {oid: int(np.count_nonzero(seg == b)) for oid, b in bodies.items()}
        alone = self._alone_counts(scene, bodies, full_boxes, visible, view, proj, light)
        out = []
        for o in scene.objects:
            cls = cat.get(o.cls)
            pos, orn = settled[o.id]
            mask = seg == bodies[o.id]
            if visible[o.id]:
                rows = np.flatnonzero(mask.any(axis=1))
                cols = np.flatnonzero(mask.any(axis=0))
                vbox = [
                    float(cols[0]) - 0.5,
                    float(rows[0]) - 0.5,
                    float(cols[-1]) + 0.5,
                    float(rows[-1]) + 0.5,
                ]
            else:
                vbox = None
            bottom = pos[2] - cls.height / 2
            top = bottom + cls.height
            tu, tv = cam.project([(pos[0], pos[1], top)])[0]
            yaw = math.degrees(p.getEulerFromQuaternion(orn)[2]) % 360.0
            if yaw > 315:
                yaw -= 360.0
            size = size_m(scene, o.id)
            out.append(
                {
                    "instance": o.id,
                    "cls": o.cls,
                    "label": cls.label,
                    "box_full": [round(v, 2) for v in full_boxes[o.id]],
                    "box_visible": vbox,
                    "visible_fraction": round(visible[o.id] / max(alone[o.id], 1), 4),
                    "on": getattr(o, which).on,
                    "table_xy": [round(pos[0], 5), round(pos[1], 5)],
                    "bottom_z": round(bottom, 5),
                    "top_z": round(top, 5),
                    "top_px": [round(float(tu), 2), round(float(tv), 2)],
                    "yaw_deg": round(yaw, 2),
                    "size": [round(size[0], 4), round(size[1], 4)],
                    "colour": look.colours[o.id],
                    "pixels": visible[o.id],
                }
            )
        return out

    def _alone_counts(self, scene, bodies, boxes, visible, view, proj, light) -> dict[str, int]:
        """Pixels each object would cover with nothing in front of it: objects whose
        full boxes overlap another's are rendered again in groups of mutually
        non-overlapping ones (everything else moved out of sight), at 1/ALONE_SCALE
        of the resolution: a count, not a mask, so a fast estimate will do."""
        ids = scene.ids
        clash: dict[str, set[str]] = {a: set() for a in ids}
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                if _boxes_overlap(boxes[a], boxes[b]):
                    clash[a].add(b)
                    clash[b].add(a)
        counts = dict(visible)
        todo = sorted((a for a in ids if clash[a]), key=lambda a: (-len(clash[a]), a))
        groups: list[list[str]] = []
        for a in todo:
            for g in groups:
                if not any(b in clash[a] for b in g):
                    g.append(a)
                    break
            else:
                groups.append([a])
        if not groups:
            return counts
        c = self.client
        saved = {
            oid: p.getBasePositionAndOrientation(b, physicsClientId=c) for oid, b in bodies.items()
        }
        far = 0
        try:
            for g in groups:
                for oid, b in bodies.items():
                    if oid in g:
                        p.resetBasePositionAndOrientation(b, *saved[oid], physicsClientId=c)
                    else:
                        far += 1
                        p.resetBasePositionAndOrientation(
                            b, (100.0 + far, 100.0, 50.0), saved[oid][1], physicsClientId=c
                        )
                _, seg = self._shoot(view, proj, light, ALONE_SCALE)
                for oid in g:
                    n = int(np.count_nonzero(seg == bodies[oid])) * ALONE_SCALE**2
                    counts[oid] = max(n, visible[oid])
        finally:
            for oid, b in bodies.items():
                p.resetBasePositionAndOrientation(b, *saved[oid], physicsClientId=c)
        return counts


def _table_grid(cam: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
    """Table x, y (float32, one per pixel) under every pixel of a distortion-free
    camera: the inverse of the table plane's homography ``K [r1 r2 t]``."""
    w, h = cam.size
    hom = cam.K @ np.stack([cam.R[:, 0], cam.R[:, 1], cam.t], axis=1)
    inv = np.linalg.inv(hom).astype(np.float32)
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
    d = inv[2, 0] * uu + inv[2, 1] * vv + inv[2, 2]
    x = (inv[0, 0] * uu + inv[0, 1] * vv + inv[0, 2]) / d
    y = (inv[1, 0] * uu + inv[1, 1] * vv + inv[1, 2]) / d
    return x, y


def _near(a, b, gap: float) -> bool:
    return not (a[1] + gap < b[0] or b[1] + gap < a[0] or a[3] + gap < b[2] or b[3] + gap < a[2])


def _boxes_overlap(a, b) -> bool:
    return not (a[2] < b[0] or b[2] < a[0] or a[3] < b[1] or b[3] < a[1])


def _round(v):
    if isinstance(v, tuple | list):
        return [round(float(x), 4) for x in v]
    return round(float(v), 4)
