"""Training both networks on CPU with fixed step counts and seeds (no time budgets), so
that a rerun with the same data, steps and seed reproduces the weights' metrics.

Images are read once, downscaled to the network input and kept in memory; every step
draws a seeded batch, flips / turns it (the camera looks straight down, so the
labels turn with the image) and varies brightness, contrast and colour balance. The
relation network learns from crops of true object pairs whose boxes are jittered a
little, as the detector's would be.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from planning.catalogue import Catalogue, default_catalogue
from vision.data import TrainImage
from vision.detector import STRIDE
from vision.preprocess import prepare, read_image
from vision.relation import A_ON_B, B_ON_A, NONE, boxes_overlap, crop_pair
from vision.targets import detector_loss, encode
from vision.weights import Perception

Log = Callable[[str], None]


@dataclass(frozen=True)
class TrainConfig:
    steps: int
    seed: int = 0
    batch: int = 8
    lr: float = 2e-3
    relation_steps: int | None = None
    relation_batch: int = 32
    threads: int = 2
    crop_variants: int = 2
    crop: int = 192  # detector trains on random square windows of the input (0: whole)

    @property
    def rel_steps(self) -> int:
        return self.relation_steps if self.relation_steps is not None else max(100, self.steps // 3)


@dataclass
class Loaded:
    """Images at input size (uint8, ``(N, H, W, 3)`` RGB), their objects in input pixels
    (label, group, point, full box, visible box) and the relation crops with labels."""

    images: np.ndarray
    objects: list[list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]]]
    crops: np.ndarray
    crop_labels: np.ndarray


def load(
    samples: list[TrainImage],
    p: Perception,
    catalogue: Catalogue,
    seed: int,
    variants: int = 2,
    log: Log = print,
) -> Loaded:
    """Read every image once: the detector's input and the relation crops."""
    rng = np.random.default_rng(seed + 7)
    groups = p.class_groups
    imgs: list[np.ndarray] = []
    objs: list[list] = []
    crops: list[np.ndarray] = []
    labels: list[int] = []
    t0 = time.perf_counter()
    for k, s in enumerate(samples):
        bgr = read_image(s.image)
        x, rs = prepare(bgr, p.input_size)
        imgs.append((x.transpose(1, 2, 0) * 255).round().astype(np.uint8))
        sc = np.array([rs.scale[0], rs.scale[1]] * 2)
        row = []
        for o in s.objects:
            if o.box_visible is None:
                continue  # not seen at all: nothing to learn from its pixels
            pt = rs.to_input(np.array(o.point))
            full = (np.array(o.box_full) + 0.5) * sc - 0.5
            vis = (np.array(o.box_visible) + 0.5) * sc - 0.5
            row.append((o.label, groups[o.label], pt, full, vis))
        objs.append(row)
        rel = {(c, b) for c, b in s.relations}
        names = [p.classes[o.label] for o in s.objects]
        for a in range(len(s.objects)):
            for b in range(a + 1, len(s.objects)):
                oa, ob = s.objects[a], s.objects[b]
                if not (
                    catalogue.can_stack(names[a], names[b])
                    or catalogue.can_stack(names[b], names[a])
                ):
                    continue
                if not boxes_overlap(oa.box_full, ob.box_full):
                    continue
                lab = A_ON_B if (a, b) in rel else B_ON_A if (b, a) in rel else NONE
                for _ in range(variants):
                    ba, pa = _jitter(rng, oa.box_full, oa.point)
                    bb, pb = _jitter(rng, ob.box_full, ob.point)
                    c = crop_pair(bgr, ba, bb, pa, pb)
                    crops.append((c * 255).round().astype(np.uint8))
                    labels.append(lab)
        if (k + 1) % 500 == 0:
            log(f"  read {k + 1}/{len(samples)} images ({time.perf_counter() - t0:.0f} s)")
    shapes = {i.shape for i in imgs}
    if len(shapes) != 1:
        raise ValueError(f"training images differ in size after resizing: {sorted(shapes)}")
    return Loaded(
        np.stack(imgs),
        objs,
        np.stack(crops) if crops else np.zeros((0, 5, 64, 64), np.uint8),
        np.array(labels, np.int64),
    )


def _jitter(rng, box, point):
    b = np.array(box, float)
    w, h = b[2] - b[0], b[3] - b[1]
    noise = rng.normal(0, 1, 4) * np.array([w, h, w, h]) * 0.03 + rng.normal(0, 1.0, 4)
    b = b + noise
    b = np.array([min(b[0], b[2]), min(b[1], b[3]), max(b[0], b[2]), max(b[1], b[3])])
    pt = np.array(point, float) + rng.normal(0, 1.0, 2)
    return tuple(b), tuple(pt)


# ----------------------------------------------------------------------------- augmentation


def _turn(img: np.ndarray, objs: list, k: int, flip: bool) -> tuple[np.ndarray, list]:
    """Rotate by ``k`` quarter turns (square images only) and maybe mirror; labels follow."""
    h, w = img.shape[:2]
    out = []
    for label, group, pt, full, vis in objs:
        pts = np.array([pt, full[:2], full[2:], vis[:2], vis[2:]], float)
        if flip:
            pts[:, 0] = (w - 1) - pts[:, 0]
        for _ in range(k):  # np.rot90 (counter-clockwise): (x, y) -> (y, W-1-x)
            pts = np.stack([pts[:, 1], (w - 1) - pts[:, 0]], axis=1)
        f = np.array([*np.minimum(pts[1], pts[2]), *np.maximum(pts[1], pts[2])])
        v = np.array([*np.minimum(pts[3], pts[4]), *np.maximum(pts[3], pts[4])])
        out.append((label, group, pts[0], f, v))
    if flip:
        img = img[:, ::-1]
    if k:
        img = np.rot90(img, k)
    return np.ascontiguousarray(img), out


def _photometric(rng, x: np.ndarray) -> np.ndarray:
    """Brightness, contrast, colour balance and noise on a float image in [0, 1]."""
    gain = rng.uniform(0.7, 1.3) * rng.uniform(0.92, 1.08, size=(3, 1, 1))
    mean = x.mean()
    contrast = rng.uniform(0.8, 1.2)
    x = (x - mean) * contrast + mean
    x = x * gain + rng.uniform(-0.06, 0.06)
    if rng.random() < 0.5:
        x = x + rng.normal(0, rng.uniform(0.0, 0.02), size=x.shape)
    return np.clip(x, 0, 1).astype(np.float32)


def _window(rng, img: np.ndarray, objs: list, crop: int) -> tuple[np.ndarray, list]:
    """A random ``crop`` x ``crop`` window (the network is fully convolutional, so it
    learns from parts of images as well as from wholes, at a fraction of the cost)."""
    h, w = img.shape[:2]
    if crop <= 0 or crop >= min(h, w):
        return img, objs
    x0 = int(rng.integers(0, w - crop + 1))
    y0 = int(rng.integers(0, h - crop + 1))
    shift2 = np.array([x0, y0], float)
    shift4 = np.array([x0, y0, x0, y0], float)
    out = []
    for label, group, pt, full, vis in objs:
        q = pt - shift2
        if 0 <= q[0] < crop and 0 <= q[1] < crop:
            out.append((label, group, q, full - shift4, vis - shift4))
    return np.ascontiguousarray(img[y0 : y0 + crop, x0 : x0 + crop]), out


def _batch(rng, data: Loaded, p: Perception, size: int, crop: int = 0):
    idx = rng.integers(0, len(data.images), size)
    xs, heats, regs, masks = [], [], [], []
    square = data.images.shape[1] == data.images.shape[2]
    for i in idx:
        img, objs = _turn(
            data.images[i],
            data.objects[i],
            int(rng.integers(0, 4)) if square else 0,
            bool(rng.random() < 0.5),
        )
        img, objs = _window(rng, img, objs, crop)
        x = _photometric(rng, img.transpose(2, 0, 1).astype(np.float32) / 255.0)
        hh, ww = x.shape[1] // STRIDE, x.shape[2] // STRIDE
        h, r, m = encode(objs, len(p.classes), len(p.groups), (hh, ww))
        xs.append(x)
        heats.append(h)
        regs.append(r)
        masks.append(m)
    return tuple(torch.from_numpy(np.stack(a)) for a in (xs, heats, regs, masks))


def _lr(step: int, steps: int, base: float, warmup: int) -> float:
    if step < warmup:
        return base * (step + 1) / warmup
    t = (step - warmup) / max(1, steps - warmup)
    return base * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * t)))


def train_detector(p: Perception, data: Loaded, cfg: TrainConfig, log: Log = print) -> dict:
    rng = np.random.default_rng(cfg.seed)
    torch.manual_seed(cfg.seed)
    net = p.detector
    net.train()
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    warmup = min(300, max(1, cfg.steps // 10))
    run: dict[str, float] = {}
    t0 = time.perf_counter()
    for step in range(cfg.steps):
        for g in opt.param_groups:
            g["lr"] = _lr(step, cfg.steps, cfg.lr, warmup)
        x, heat, reg, mask = _batch(rng, data, p, cfg.batch, cfg.crop)
        hl, rp = net(x)
        loss, parts = detector_loss(hl, rp, heat, reg, mask)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        for k, v in parts.items():
            run[k] = 0.98 * run.get(k, v) + 0.02 * v
        if (step + 1) % 100 == 0 or step + 1 == cfg.steps:
            el = time.perf_counter() - t0
            log(
                f"  detector step {step + 1}/{cfg.steps}  heat {run['heat']:.3f}  "
                f"offset {run['offset']:.3f}  box {run['box']:.3f}  ({el:.0f} s)"
            )
    net.eval()
    return {k: round(v, 4) for k, v in run.items()}


def train_relation(p: Perception, data: Loaded, cfg: TrainConfig, log: Log = print) -> dict:
    rng = np.random.default_rng(cfg.seed + 1)
    torch.manual_seed(cfg.seed + 1)
    net = p.relation
    n = len(data.crops)
    if n == 0:
        log("  relation: no candidate pairs in the data; network left as it was")
        return {"pairs": 0}
    net.train()
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    counts = np.bincount(data.crop_labels, minlength=3).astype(float)
    weight = torch.tensor(counts.sum() / np.maximum(counts, 1) / 3, dtype=torch.float32)
    weight = weight.clamp(max=5.0)
    lossf = torch.nn.CrossEntropyLoss(weight=weight)
    warmup = min(200, max(1, cfg.rel_steps // 10))
    run_loss, run_acc = None, None
    t0 = time.perf_counter()
    for step in range(cfg.rel_steps):
        for g in opt.param_groups:
            g["lr"] = _lr(step, cfg.rel_steps, cfg.lr, warmup)
        idx = rng.integers(0, n, cfg.relation_batch)
        x = data.crops[idx].astype(np.float32) / 255.0
        y = data.crop_labels[idx].copy()
        swap = rng.random(len(idx)) < 0.5
        x[swap] = x[swap][:, [0, 1, 2, 4, 3]]
        y[swap] = np.where(y[swap] == A_ON_B, B_ON_A, np.where(y[swap] == B_ON_A, A_ON_B, NONE))
        if rng.random() < 0.5:
            x = x[:, :, :, ::-1]
        if rng.random() < 0.5:
            x = x[:, :, ::-1, :]
        for k in range(len(x)):
            x[k, :3] = _photometric(rng, x[k, :3])
        xt = torch.from_numpy(np.ascontiguousarray(x))
        yt = torch.from_numpy(y)
        logits = net(xt)
        loss = lossf(logits, yt)
        opt.zero_grad()
        loss.backward()
        opt.step()
        acc = float((logits.argmax(1) == yt).float().mean())
        lv = loss.item()
        run_loss = lv if run_loss is None else 0.98 * run_loss + 0.02 * lv
        run_acc = acc if run_acc is None else 0.98 * run_acc + 0.02 * acc
        if (step + 1) % 100 == 0 or step + 1 == cfg.rel_steps:
            log(
                f"  relation step {step + 1}/{cfg.rel_steps}  loss {run_loss:.4f}  "
                f"acc {run_acc:.4f}  ({time.perf_counter() - t0:.0f} s)"
            )
    net.eval()
    return {
        "loss": round(run_loss or 0.0, 5),
        "accuracy": round(run_acc or 0.0, 5),
        "pairs": int(n // max(1, cfg.crop_variants)),
    }


def train(
    p: Perception,
    samples: list[TrainImage],
    cfg: TrainConfig,
    catalogue: Catalogue | None = None,
    log: Log = print,
) -> dict:
    """Train both networks of ``p`` in place; returns what the sidecar records."""
    cat = catalogue or default_catalogue()
    torch.set_num_threads(cfg.threads)
    t0 = time.perf_counter()
    log(f"reading {len(samples)} images")
    data = load(samples, p, cat, cfg.seed, cfg.crop_variants, log)
    t1 = time.perf_counter()
    log(f"read in {t1 - t0:.0f} s; {len(data.crops)} relation crops; training detector")
    det = train_detector(p, data, cfg, log)
    t2 = time.perf_counter()
    log(f"detector done in {t2 - t1:.0f} s; training relation network")
    rel = train_relation(p, data, cfg, log)
    t3 = time.perf_counter()
    return {
        "detector_steps": cfg.steps,
        "relation_steps": cfg.rel_steps,
        "batch": cfg.batch,
        "relation_batch": cfg.relation_batch,
        "lr": cfg.lr,
        "seed": cfg.seed,
        "threads": cfg.threads,
        "crop": cfg.crop,
        "images": len(samples),
        "final_detector_loss": det,
        "final_relation": rel,
        "seconds": {
            "read": round(t1 - t0, 1),
            "detector": round(t2 - t1, 1),
            "relation": round(t3 - t2, 1),
            "total": round(t3 - t0, 1),
        },
    }
