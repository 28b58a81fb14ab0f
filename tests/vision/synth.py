"""Tiny scene pairs drawn with OpenCV in the ``dbrp-vision-data/1`` format, so the
vision package can be tested without the PyBullet renderer. Each object is drawn as
its footprint at its top height (ellipse or rectangle), lowest first; the visible box
comes from the resulting instance mask, exactly as the format asks."""

from __future__ import annotations

import json
import random
from pathlib import Path

import cv2
import numpy as np

from planning.camera import PinholeCamera, look_at
from planning.catalogue import default_catalogue

ROUND = {"apple", "pear", "paper-cup", "mug", "bowl", "pot"}
SIZE = (160, 160)
TABLE = 1.0


def camera(rng: random.Random, size: tuple[int, int] = SIZE) -> PinholeCamera:
    dx, dy = rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)
    return look_at((0.5 + dx, 0.5 + dy, 1.6), (0.5, 0.5, 0.0), (0, 1, 0), size, 40.0)


def _arrangement(rng: random.Random, classes: list[str]) -> dict[str, dict]:
    """Table positions for stack roots (no overlaps), children on compatible bases."""
    cat = default_catalogue()
    out: dict[str, dict] = {}
    taken: list[tuple[float, float, float]] = []
    ids = list(classes)
    rng.shuffle(ids)
    bases_free = []
    for oid in sorted(ids, key=lambda i: -max(cat.get(i.rsplit("-", 1)[0]).footprint)):
        cls = oid.rsplit("-", 1)[0]
        fp = cat.get(cls).footprint
        cand = [b for b in bases_free if cat.can_stack(cls, b.rsplit("-", 1)[0])]
        if cand and rng.random() < 0.6:
            base = rng.choice(cand)
            bases_free.remove(base)
            out[oid] = {"on": base}
            bases_free.append(oid)
            continue
        r = max(fp) / 2 + 0.02
        for _ in range(500):
            x, y = rng.uniform(r + 0.05, TABLE - r - 0.05), rng.uniform(r + 0.05, TABLE - r - 0.05)
            if all(np.hypot(x - a, y - b) > r + q for a, b, q in taken):
                break
        taken.append((x, y, r))
        out[oid] = {"at": (x, y)}
        bases_free.append(oid)
    return out


def _render(rng, cam, objs, arr, colours, table_bgr):
    cat = default_catalogue()
    w, h = cam.size
    img = np.empty((h, w, 3), np.uint8)
    img[:] = table_bgr
    mask = np.full((h, w), -1, np.int32)
    info = {}

    def bottom(oid):
        p = arr[oid]
        if "on" not in p:
            return 0.0
        base = p["on"]
        return bottom(base) + cat.get(base.rsplit("-", 1)[0]).rest

    def xy(oid):
        p = arr[oid]
        return p["at"] if "at" in p else xy(p["on"])

    for oid in objs:
        cls = oid.rsplit("-", 1)[0]
        z0 = bottom(oid)
        info[oid] = (xy(oid), z0, z0 + cat.get(cls).height)
    order = sorted(objs, key=lambda o: info[o][1])
    for oid in order:
        cls = oid.rsplit("-", 1)[0]
        (x, y), z0, z1 = info[oid]
        fw, fh = cat.get(cls).footprint
        if cls in ROUND:
            t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
            pts = np.c_[x + fw / 2 * np.cos(t), y + fh / 2 * np.sin(t), np.full(32, z1)]
        else:
            pts = np.array(
                [
                    [x - fw / 2, y - fh / 2, z1],
                    [x + fw / 2, y - fh / 2, z1],
                    [x + fw / 2, y + fh / 2, z1],
                    [x - fw / 2, y + fh / 2, z1],
                ]
            )
        poly = np.round(cam.project(pts)).astype(np.int32)
        cv2.fillPoly(img, [poly], colours[oid])
        cv2.fillPoly(mask, [poly], objs.index(oid))
        if cls in ("basket", "pot", "bowl", "mug", "paper-cup"):
            inner = np.c_[x + 0.7 * (pts[:, 0] - x), y + 0.7 * (pts[:, 1] - y), pts[:, 2]]
            ip = np.round(cam.project(inner)).astype(np.int32)
            cv2.polylines(img, [ip], True, (40, 40, 40), 1)
    labels = []
    for i, oid in enumerate(objs):
        cls = oid.rsplit("-", 1)[0]
        (x, y), z0, z1 = info[oid]
        fw, fh = cat.get(cls).footprint
        corners = np.array(
            [
                [x + sx * fw / 2, y + sy * fh / 2, z]
                for sx in (-1, 1)
                for sy in (-1, 1)
                for z in (z0, z1)
            ]
        )
        pc = cam.project(corners)
        ys, xs = np.nonzero(mask == i)
        vis = (
            None
            if len(xs) == 0
            else [float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())]
        )
        top = cam.project([[x, y, z1]])[0]
        labels.append(
            {
                "instance": oid,
                "cls": cls,
                "label": cat.get(cls).label,
                "box_full": [
                    float(pc[:, 0].min()),
                    float(pc[:, 1].min()),
                    float(pc[:, 0].max()),
                    float(pc[:, 1].max()),
                ],
                "box_visible": vis,
                "visible_fraction": 1.0 if vis else 0.0,
                "on": arr[oid].get("on"),
                "table_xy": [x, y],
                "bottom_z": z0,
                "top_z": z1,
                "top_px": [float(top[0]), float(top[1])],
                "yaw_deg": 0.0,
                "size": [fw, fh],
                "colour": list(colours[oid]),
            }
        )
    return img, labels


def write_dataset(root: Path, count: int, seed: int, size: tuple[int, int] = SIZE) -> Path:
    """``count`` pairs under ``root`` in the agreed format."""
    cat = default_catalogue()
    root = Path(root)
    (root / "pairs").mkdir(parents=True, exist_ok=True)
    (root / "dataset.json").write_text(
        json.dumps(
            {
                "format": "dbrp-vision-data/1",
                "count": count,
                "seed": seed,
                "objects": [3, 6],
                "jitter": "none",
                "image_size": list(size),
                "classes": cat.names,
                "generator": {"version": 0, "name": "tests/vision/synth.py"},
            }
        )
    )
    for k in range(count):
        rng = random.Random(seed * 1000 + k)
        n = rng.randint(3, 6)
        names = rng.sample(cat.names, n)
        if rng.random() < 0.5:
            names.append(names[0])
        objs, seen = [], {}
        for c in names:
            seen[c] = seen.get(c, 0) + 1
            objs.append(f"{c}-{seen[c]}")
        colours = {o: tuple(rng.randrange(40, 250) for _ in range(3)) for o in objs}
        table = tuple(rng.randrange(150, 220) for _ in range(3))
        folder = root / "pairs" / f"{k:06d}"
        folder.mkdir(exist_ok=True)
        arrs = {v: _arrangement(rng, objs) for v in ("initial", "target")}
        scene = {
            "format": "dbrp-scene/1",
            "name": f"synth-{k}",
            "table": {"size": [TABLE, TABLE], "resolution": 0.01},
            "objects": [
                {
                    "id": o,
                    "class": o.rsplit("-", 1)[0],
                    "start": _place(arrs["initial"][o]),
                    "goal": _place(arrs["target"][o]),
                }
                for o in objs
            ],
        }
        (folder / "scene.json").write_text(json.dumps(scene))
        for view in ("initial", "target"):
            cam = camera(rng, size)
            img, labels = _render(rng, cam, objs, arrs[view], colours, table)
            cv2.imwrite(str(folder / f"{view}.png"), img)
            (folder / f"{view}.camera.json").write_text(json.dumps(cam.to_json()))
            (folder / f"{view}.labels.json").write_text(
                json.dumps(
                    {
                        "format": "dbrp-vision-labels/1",
                        "image": f"{view}.png",
                        "camera": f"{view}.camera.json",
                        "objects": labels,
                    }
                )
            )
    return root


def _place(p: dict) -> dict:
    return {"on": p["on"]} if "on" in p else {"at": [round(p["at"][0], 3), round(p["at"][1], 3)]}
