"""YOLO text labels: a user's own labelled images for ``dbrp vision train --init``.

Folder layout (``docs/architecture.md``, "Vision data")::

    DIR/classes.txt            one class name per line, in the catalogue's label order
    DIR/images/NAME.png|jpg    the images
    DIR/labels/NAME.txt        one line per object: ``cls cx cy w h [px py]``, normalised
                               to the image size; ``px py`` (optional, YOLO-pose style) is
                               the object's top centre, else the box centre is used
    DIR/relations.json         {"format": "dbrp-yolo-relations/1",
                                "images": {"NAME": [[child_line, base_line], ...]}}

Line numbers in ``relations.json`` count from 0 over the object lines of that file.
Export writes rendered data in this format (visible boxes), so the import can be tested
on images whose truth is known.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import cv2

from vision.data import Dataset, DatasetError, TrainImage, TrainObject

RELATIONS_FORMAT = "dbrp-yolo-relations/1"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")


def export_yolo(ds: Dataset, out: str | Path, limit: int | None = None) -> int:
    """Write the rendered pairs (both images) as a YOLO folder; return images written.
    Objects with no visible pixels are left out, as a human labeller would."""
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    (out / "labels").mkdir(parents=True, exist_ok=True)
    (out / "classes.txt").write_text("\n".join(ds.info.classes) + "\n")
    relations: dict[str, list[list[int]]] = {}
    n = 0
    for k in range(len(ds) if limit is None else min(limit, len(ds))):
        rec = ds.pair(k)
        for view in ("initial", "target"):
            lab = rec.view(view)
            w, h = lab.camera.size
            name = f"{rec.name}_{view}"
            if not lab.image.is_file():
                raise DatasetError(f"{lab.image}: missing image (named by {rec.folder})")
            shutil.copyfile(lab.image, out / "images" / f"{name}{lab.image.suffix}")
            kept = [o for o in lab.objects if o.box_visible is not None]
            line_of = {o.instance: i for i, o in enumerate(kept)}
            lines = []
            for o in kept:
                x0, y0, x1, y1 = o.box_visible  # type: ignore[misc]
                vals = [(x0 + x1) / 2 / w, (y0 + y1) / 2 / h, (x1 - x0) / w, (y1 - y0) / h]
                vals += [o.top_px[0] / w, o.top_px[1] / h]
                lines.append(f"{o.label} " + " ".join(f"{v:.6f}" for v in vals))
            (out / "labels" / f"{name}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))
            relations[name] = [
                [line_of[o.instance], line_of[o.on]]
                for o in kept
                if o.on is not None and o.on in line_of
            ]
            n += 1
    (out / "relations.json").write_text(
        json.dumps({"format": RELATIONS_FORMAT, "images": relations}, indent=1)
    )
    return n


def _read_classes(root: Path, names: list[str]) -> list[int]:
    """Map the folder's class lines to catalogue labels (by name)."""
    path = root / "classes.txt"
    if not path.exists():
        return list(range(len(names)))
    lines = [s.strip() for s in path.read_text().splitlines() if s.strip()]
    out = []
    for i, s in enumerate(lines):
        if s not in names:
            raise DatasetError(f"{path}: line {i + 1}: unknown class {s!r} (known: {names})")
        out.append(names.index(s))
    return out


def import_yolo(root: str | Path, class_names: list[str]) -> list[TrainImage]:
    """Every labelled image of a YOLO folder as training images (pixels)."""
    root = Path(root)
    if not (root / "labels").is_dir() or not (root / "images").is_dir():
        raise DatasetError(f"{root}: not a YOLO folder (expected images/ and labels/)")
    mapping = _read_classes(root, class_names)
    rel_path = root / "relations.json"
    relations: dict = {}
    if rel_path.exists():
        try:
            data = json.loads(rel_path.read_text())
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{rel_path}: not JSON (line {exc.lineno}: {exc.msg})") from None
        if not isinstance(data, dict) or data.get("format") != RELATIONS_FORMAT:
            raise DatasetError(f"{rel_path}: field 'format' must be {RELATIONS_FORMAT!r}")
        relations = data.get("images") or {}
        if not isinstance(relations, dict):
            raise DatasetError(f"{rel_path}: field 'images' must be an object")
    out: list[TrainImage] = []
    for img in sorted((root / "images").iterdir()):
        if img.suffix.lower() not in IMAGE_SUFFIXES:
            continue
        txt = root / "labels" / f"{img.stem}.txt"
        if not txt.exists():
            continue
        shape = cv2.imread(str(img), cv2.IMREAD_UNCHANGED)
        if shape is None:
            raise DatasetError(f"{img}: not a readable image")
        h, w = shape.shape[:2]
        objs = [
            _parse_line(line, w, h, mapping, f"{txt}: line {i + 1}")
            for i, line in enumerate(txt.read_text().splitlines())
            if line.strip()
        ]
        rels = []
        for k, pair in enumerate(relations.get(img.stem, [])):
            where = f"{rel_path}: images.{img.stem}[{k}]"
            if (
                not isinstance(pair, list)
                or len(pair) != 2
                or not all(isinstance(v, int) and 0 <= v < len(objs) for v in pair)
                or pair[0] == pair[1]
            ):
                raise DatasetError(
                    f"{where}: expected [child_line, base_line] within 0..{len(objs) - 1}"
                )
            rels.append((pair[0], pair[1]))
        out.append(TrainImage(img, tuple(objs), tuple(rels)))
    if not out:
        raise DatasetError(f"{root}: no image has a label file")
    return out


def _parse_line(line: str, w: int, h: int, mapping: list[int], where: str) -> TrainObject:
    parts = line.split()
    if len(parts) not in (5, 7, 8):
        raise DatasetError(f"{where}: expected 'cls cx cy w h [px py [v]]', got {line!r}")
    try:
        c = int(parts[0])
        vals = [float(v) for v in parts[1:]]
    except ValueError:
        raise DatasetError(f"{where}: not numbers: {line!r}") from None
    if not 0 <= c < len(mapping):
        raise DatasetError(f"{where}: class {c} outside 0..{len(mapping) - 1}")
    if not all(math.isfinite(v) for v in vals) or vals[2] <= 0 or vals[3] <= 0:
        raise DatasetError(f"{where}: box must be finite with positive size")
    cx, cy, bw, bh = vals[0] * w, vals[1] * h, vals[2] * w, vals[3] * h
    box = (cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2)
    point = (vals[4] * w, vals[5] * h) if len(vals) >= 6 else (cx, cy)
    return TrainObject(mapping[c], point, box, box)
