"""Vision training data: rendered kitchen scene pairs in the ``dbrp-vision-data/1``
folder format (docs/architecture.md, "Vision data").

Pair ``k`` of a data set with seed ``S`` depends on ``(S, k)`` alone: its scene, looks,
camera, light and noise are drawn from a seed derived from both, so the worker count
and the order in which pairs finish change nothing. A pair is written to a temporary
folder and renamed when complete, so an interrupted run resumes by skipping the pairs
already there.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import random
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from drivers.render import (
    SETTLE_S,
    KitchenRenderer,
    RenderedImage,
    RenderRejected,
    draw_appearance,
    variation,
)
from planning.camera import save_camera
from planning.catalogue import Catalogue, default_catalogue
from planning.kitchen import KitchenConfig, KitchenError, draw_kitchen_scene
from planning.scene import Scene
from planning.scene_io import save_scene, write_json_atomic

DATA_FORMAT = "dbrp-vision-data/1"
LABELS_FORMAT = "dbrp-vision-labels/1"
GENERATOR_VERSION = 1
IMAGES = (("initial", "start"), ("target", "goal"))
PAIR_FILES = ("scene.json",) + tuple(
    f"{name}{ext}" for name, _ in IMAGES for ext in (".png", ".camera.json", ".labels.json")
)
MAX_ATTEMPTS = 30  # layouts per pair before giving up (the physics rejects a few)


class VisionDataError(ValueError):
    """A data folder or option cannot be used; the message names it."""


@dataclass(frozen=True)
class DataSpec:
    """What a data set is: everything a pair's content depends on besides its index."""

    seed: int
    objects: tuple[int, int] = (4, 12)
    jitter: str = "none"
    width: int = 640
    height: int = 640

    def header(self, count: int, catalogue: Catalogue) -> dict:
        return {
            "format": DATA_FORMAT,
            "count": count,
            "seed": self.seed,
            "objects": list(self.objects),
            "jitter": self.jitter,
            "image_size": [self.width, self.height],
            "classes": catalogue.names,
            "generator": {
                "version": GENERATOR_VERSION,
                "renderer": "pybullet ER_TINY_RENDERER",
                "settle_s": SETTLE_S,
                "variation": asdict(variation(self.jitter)),
                "kitchen": asdict(KitchenConfig(objects=self.objects)),
            },
        }


def pair_seed(seed: int, index: int, attempt: int = 0) -> int:
    """The seed of pair ``index``'s ``attempt``-th layout, from (seed, index) only."""
    ss = np.random.SeedSequence([seed & 0xFFFFFFFF, index, attempt])
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> 1)


@dataclass
class Pair:
    index: int
    scene: Scene
    initial: RenderedImage
    target: RenderedImage
    attempts: int


def render_pair(
    renderer: KitchenRenderer, spec: DataSpec, index: int, catalogue: Catalogue | None = None
) -> Pair:
    """Draw and render pair ``index``: a kitchen scene, its start as the initial image
    and its goal as the target image (the same instances, colours and table)."""
    cat = catalogue or renderer.catalogue
    var = variation(spec.jitter)
    cfg = KitchenConfig(objects=spec.objects)
    last = ""
    for attempt in range(MAX_ATTEMPTS):
        s = pair_seed(spec.seed, index, attempt)
        scene = draw_kitchen_scene(s, cfg, cat, name=f"pair-{index:06d}")
        rng = random.Random(s)
        look = draw_appearance(rng, scene, cat)
        try:
            a = renderer.render(scene, "start", look, rng, var)
            b = renderer.render(scene, "goal", look, rng, var)
        except RenderRejected as exc:
            last = str(exc)
            continue
        return Pair(index, scene, a, b, attempt + 1)
    raise VisionDataError(f"pair {index}: no layout survived the physics ({last})")


def pair_dir(out: Path, index: int) -> Path:
    return out / "pairs" / f"{index:06d}"


def pair_complete(path: Path) -> bool:
    return all((path / f).is_file() for f in PAIR_FILES)


def write_pair(out: Path, pair: Pair) -> Path:
    """Write a pair's seven files into a temporary folder, then rename it into place."""
    final = pair_dir(out, pair.index)
    tmp = final.with_name(final.name + f".tmp{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    save_scene(pair.scene, tmp / "scene.json")
    for (name, _which), img in zip(IMAGES, (pair.initial, pair.target), strict=True):
        if not cv2.imwrite(str(tmp / f"{name}.png"), img.bgr):
            raise VisionDataError(f"{tmp / name}.png: OpenCV could not write the image")
        save_camera(img.camera, tmp / f"{name}.camera.json")
        write_json_atomic(
            tmp / f"{name}.labels.json",
            {
                "format": LABELS_FORMAT,
                "image": f"{name}.png",
                "camera": f"{name}.camera.json",
                "objects": img.objects,
                "conditions": img.conditions,
            },
        )
    if final.exists():
        shutil.rmtree(final)
    tmp.rename(final)
    return final


def open_dataset(out: Path, spec: DataSpec, count: int, catalogue: Catalogue) -> None:
    """Create ``out/dataset.json``, or check that an existing one describes the same
    data (then the run resumes or extends it)."""
    if out.exists() and not out.is_dir():
        raise VisionDataError(f"{out}: exists and is not a folder")
    head = spec.header(count, catalogue)
    meta = out / "dataset.json"
    if meta.exists():
        try:
            old = json.loads(meta.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise VisionDataError(f"{meta}: cannot read ({exc})") from None
        for key in ("format", "seed", "objects", "jitter", "image_size", "classes"):
            if old.get(key) != head[key]:
                raise VisionDataError(
                    f"{meta}: field {key!r} is {old.get(key)!r}, this run's is {head[key]!r} "
                    "(use another folder, or the same options to resume)"
                )
        if old.get("generator", {}).get("version") != GENERATOR_VERSION:
            raise VisionDataError(f"{meta}: written by another generator version")
        head["count"] = max(int(old.get("count", 0)), count)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(meta, head)


# ---------------------------------------------------------------------- workers
_worker: dict = {}


def _init_worker(spec: DataSpec, out: str, catalogue_path: str | None) -> None:
    from planning.catalogue import load_catalogue

    cat = load_catalogue(catalogue_path) if catalogue_path else default_catalogue()
    _worker.update(
        spec=spec,
        out=Path(out),
        renderer=KitchenRenderer(spec.width, spec.height, cat),
    )


def _do_pair(index: int) -> tuple[int, float, int]:
    t0 = time.perf_counter()
    pair = render_pair(_worker["renderer"], _worker["spec"], index)
    write_pair(_worker["out"], pair)
    return index, time.perf_counter() - t0, pair.attempts


@dataclass
class GenerateStats:
    written: int
    skipped: int
    seconds: float
    pair_seconds: float  # mean rendering + writing time of one pair in a worker
    attempts: int


def generate(
    out: Path,
    spec: DataSpec,
    count: int,
    workers: int = 1,
    catalogue: Catalogue | None = None,
    on_pair: Callable[[int, int], None] | None = None,
) -> GenerateStats:
    """Write pairs ``0..count-1`` to ``out`` (skipping complete ones, removing the
    half-written ones an interrupted run left) with ``workers`` processes;
    ``on_pair(done, total)`` after each pair. One run per folder at a time."""
    cat = catalogue or default_catalogue()
    open_dataset(out, spec, count, cat)
    for stale in (out / "pairs").glob("*.tmp*"):  # left by an interrupted run
        shutil.rmtree(stale, ignore_errors=True)
    todo = [k for k in range(count) if not pair_complete(pair_dir(out, k))]
    skipped = count - len(todo)
    t0 = time.perf_counter()
    busy, attempts, done = 0.0, 0, 0
    if on_pair:
        on_pair(0, len(todo))
    cat_path = None if cat.source == "<memory>" else cat.source
    if workers <= 1 or len(todo) <= 1:
        _init_worker(spec, str(out), cat_path)
        try:
            for k in todo:
                _, sec, att = _do_pair(k)
                busy, attempts, done = busy + sec, attempts + att, done + 1
                if on_pair:
                    on_pair(done, len(todo))
        finally:
            _worker.pop("renderer").close()
    else:
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers, _init_worker, (spec, str(out), cat_path)) as pool:
            for _, sec, att in pool.imap_unordered(_do_pair, todo):
                busy, attempts, done = busy + sec, attempts + att, done + 1
                if on_pair:
                    on_pair(done, len(todo))
    return GenerateStats(
        done, skipped, time.perf_counter() - t0, busy / done if done else 0.0, attempts
    )


__all__ = [
    "DATA_FORMAT",
    "LABELS_FORMAT",
    "DataSpec",
    "GenerateStats",
    "KitchenError",
    "Pair",
    "VisionDataError",
    "generate",
    "pair_complete",
    "pair_dir",
    "pair_seed",
    "render_pair",
    "write_pair",
]
