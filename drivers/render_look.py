"""What varies between rendered images (docs/architecture.md, "Vision data"): the ranges
of the per-image camera and light jitter (``Variation``, stronger ones for measuring
how perception degrades), the per-pair look of the scene (``Appearance``: instance
colours from a palette per class, quarter turns, the table's colour and pattern) and
the table's texture, brightness and sensor noise applied after rendering.
"""

from __future__ import annotations

import colorsys
import random
from dataclasses import dataclass

import numpy as np

from drivers.sim_bodies import hex_rgba
from planning.camera import PinholeCamera
from planning.catalogue import Catalogue
from planning.scene import Scene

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


def finish_image(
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
        x, y = table_grid(cam)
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


def table_grid(cam: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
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
