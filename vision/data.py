"""Reading the vision data folder (``dbrp-vision-data/1``) the stand-in's renderer writes.

The format is in ``docs/architecture.md`` ("Vision data"). Every fault raises
:class:`DatasetError` naming the file and the field, so a command can print one line.
YOLO text import/export lives in :mod:`vision.yolo`; both produce the same
:class:`TrainImage` that training consumes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from planning.camera import CameraFileError, PinholeCamera, load_camera

DATA_FORMAT = "dbrp-vision-data/1"
LABELS_FORMAT = "dbrp-vision-labels/1"
VIEWS = ("initial", "target")

Box = tuple[float, float, float, float]


class DatasetError(ValueError):
    """A data folder or file could not be used; the message names the file and field."""


@dataclass(frozen=True)
class ObjectLabel:
    """One object in one image, as the renderer saw it (see the format)."""

    instance: str
    cls: str
    label: int
    box_full: Box
    box_visible: Box | None
    visible_fraction: float
    on: str | None
    table_xy: tuple[float, float]
    bottom_z: float
    top_z: float
    top_px: tuple[float, float]
    yaw_deg: float
    size: tuple[float, float]
    colour: tuple[int, int, int] | None = None  # optional: the instance's colour, if written


@dataclass(frozen=True)
class ImageLabels:
    """One image: its file, its camera and its objects."""

    image: Path
    camera: PinholeCamera
    objects: tuple[ObjectLabel, ...]

    def by_instance(self) -> dict[str, ObjectLabel]:
        return {o.instance: o for o in self.objects}


@dataclass(frozen=True)
class PairRecord:
    """One scene pair: the true scene (raw ``dbrp-scene/1`` JSON) and both views."""

    name: str
    folder: Path
    scene: dict
    initial: ImageLabels
    target: ImageLabels

    def view(self, which: str) -> ImageLabels:
        return self.initial if which == "initial" else self.target


@dataclass(frozen=True)
class TrainObject:
    """What the detector learns from one object: class label, the point it points at
    (``top_px``), the full and visible boxes (pixels of the image as stored)."""

    label: int
    point: tuple[float, float]
    box_full: Box
    box_visible: Box | None


@dataclass(frozen=True)
class TrainImage:
    """One training image from any source: file, objects, and relations as index pairs
    ``(child, base)`` into ``objects``."""

    image: Path
    objects: tuple[TrainObject, ...]
    relations: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class DatasetInfo:
    root: Path
    count: int
    seed: int
    jitter: str
    image_size: tuple[int, int]
    classes: tuple[str, ...]
    raw: dict


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{path}: missing file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not JSON (line {exc.lineno}: {exc.msg})") from None


def _field(data: dict, key: str, where: str) -> object:
    if key not in data:
        raise DatasetError(f"{where}: missing field {key!r}")
    return data[key]


def _numbers(value: object, n: int, where: str, key: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != n:
        raise DatasetError(f"{where}: field {key!r} must be {n} numbers, got {value!r}")
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: field {key!r} must be {n} numbers, got {value!r}") from None
    if not all(math.isfinite(v) for v in out):
        raise DatasetError(f"{where}: field {key!r} must be finite numbers")
    return out


def _box(value: object, where: str, key: str) -> Box:
    b = _numbers(value, 4, where, key)
    if b[2] < b[0] or b[3] < b[1]:
        raise DatasetError(f"{where}: field {key!r} has x1 < x0 or y1 < y0: {list(b)}")
    return (b[0], b[1], b[2], b[3])


def parse_object(data: object, where: str) -> ObjectLabel:
    """One entry of a labels file's ``objects``."""
    if not isinstance(data, dict):
        raise DatasetError(f"{where}: expected an object")
    inst = _field(data, "instance", where)
    cls = _field(data, "cls", where)
    if not isinstance(inst, str) or not inst or not isinstance(cls, str):
        raise DatasetError(f"{where}: fields 'instance' and 'cls' must be strings")
    where = f"{where} ({inst})"
    label = _field(data, "label", where)
    if not isinstance(label, int) or isinstance(label, bool):
        raise DatasetError(f"{where}: field 'label' must be an integer")
    vis_raw = data.get("box_visible")
    on = data.get("on")
    if on is not None and not isinstance(on, str):
        raise DatasetError(f"{where}: field 'on' must be an instance id or null")
    colour = data.get("colour")
    col: tuple[int, int, int] | None = None
    if isinstance(colour, list | tuple) and len(colour) == 3:
        col = tuple(int(round(float(c))) for c in colour)  # type: ignore[assignment]
    elif isinstance(colour, str) and colour.startswith("#") and len(colour) == 7:
        col = tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[assignment]
    xy = _numbers(_field(data, "table_xy", where), 2, where, "table_xy")
    px = _numbers(_field(data, "top_px", where), 2, where, "top_px")
    size = _numbers(_field(data, "size", where), 2, where, "size")
    return ObjectLabel(
        instance=inst,
        cls=cls,
        label=label,
        box_full=_box(_field(data, "box_full", where), where, "box_full"),
        box_visible=None if vis_raw is None else _box(vis_raw, where, "box_visible"),
        visible_fraction=float(data.get("visible_fraction", 1.0)),
        on=on,
        table_xy=(xy[0], xy[1]),
        bottom_z=_numbers([_field(data, "bottom_z", where)], 1, where, "bottom_z")[0],
        top_z=_numbers([_field(data, "top_z", where)], 1, where, "top_z")[0],
        top_px=(px[0], px[1]),
        yaw_deg=float(data.get("yaw_deg", 0.0)),
        size=(size[0], size[1]),
        colour=col,
    )


def read_labels(path: Path) -> ImageLabels:
    """A ``*.labels.json`` file with the camera and image it names (relative to it)."""
    data = _read_json(path)
    where = str(path)
    if not isinstance(data, dict):
        raise DatasetError(f"{where}: expected a JSON object")
    if data.get("format") != LABELS_FORMAT:
        raise DatasetError(
            f"{where}: field 'format' is {data.get('format')!r}, expected {LABELS_FORMAT!r}"
        )
    image = path.parent / str(_field(data, "image", where))
    cam_path = path.parent / str(_field(data, "camera", where))
    try:
        camera = load_camera(cam_path)
    except CameraFileError as exc:
        raise DatasetError(str(exc)) from None
    raw = _field(data, "objects", where)
    if not isinstance(raw, list):
        raise DatasetError(f"{where}: field 'objects' must be a list")
    objects = tuple(parse_object(o, f"{where}: objects[{k}]") for k, o in enumerate(raw))
    ids = [o.instance for o in objects]
    if len(set(ids)) != len(ids):
        raise DatasetError(f"{where}: duplicate instance ids in 'objects'")
    for o in objects:
        if o.on is not None and o.on not in ids:
            raise DatasetError(f"{where}: object {o.instance!r} is 'on' unknown {o.on!r}")
    return ImageLabels(image=image, camera=camera, objects=objects)


def read_pair(folder: Path) -> PairRecord:
    """One ``pairs/NNNNNN`` folder; both views must list the same instances."""
    folder = Path(folder)
    scene = _read_json(folder / "scene.json")
    if not isinstance(scene, dict):
        raise DatasetError(f"{folder / 'scene.json'}: expected a JSON object")
    views = [read_labels(folder / f"{v}.labels.json") for v in VIEWS]
    a, b = ({o.instance for o in v.objects} for v in views)
    if a != b:
        raise DatasetError(
            f"{folder}: initial and target labels list different instances ({sorted(a ^ b)})"
        )
    return PairRecord(folder.name, folder, scene, views[0], views[1])


class Dataset:
    """A data folder: ``dataset.json`` plus ``pairs/*``. Pairs load lazily."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(f"{self.root}: no such data folder")
        meta_path = self.root / "dataset.json"
        data = _read_json(meta_path)
        where = str(meta_path)
        if not isinstance(data, dict):
            raise DatasetError(f"{where}: expected a JSON object")
        if data.get("format") != DATA_FORMAT:
            raise DatasetError(
                f"{where}: field 'format' is {data.get('format')!r}, expected {DATA_FORMAT!r}"
            )
        classes = _field(data, "classes", where)
        if not isinstance(classes, list) or not all(isinstance(c, str) for c in classes):
            raise DatasetError(f"{where}: field 'classes' must be a list of names")
        size = _numbers(_field(data, "image_size", where), 2, where, "image_size")
        self.info = DatasetInfo(
            root=self.root,
            count=int(data.get("count", 0)),
            seed=int(data.get("seed", 0)),
            jitter=str(data.get("jitter", "none")),
            image_size=(int(size[0]), int(size[1])),
            classes=tuple(classes),
            raw=data,
        )
        pairs = self.root / "pairs"
        # pair folders are named by their index; a half-written one carries a suffix
        self.folders = (
            sorted(p for p in pairs.iterdir() if p.is_dir() and p.name.isdigit())
            if pairs.is_dir()
            else []
        )
        if not self.folders:
            raise DatasetError(f"{pairs}: no scene pairs (expected pairs/000000/ ...)")

    def __len__(self) -> int:
        return len(self.folders)

    def pair(self, k: int) -> PairRecord:
        return read_pair(self.folders[k])

    def pairs(self) -> list[PairRecord]:
        return [self.pair(k) for k in range(len(self))]


def check_classes(info_classes: tuple[str, ...], names: list[str], where: str) -> None:
    """The data's class list must be the catalogue's, in label order."""
    if list(info_classes) != list(names):
        raise DatasetError(
            f"{where}: field 'classes' {list(info_classes)} differs from the catalogue's "
            f"{list(names)}"
        )


def train_images(labels: ImageLabels) -> TrainImage:
    """The training view of one rendered image (relations from the ``on`` fields)."""
    index = {o.instance: k for k, o in enumerate(labels.objects)}
    objs = tuple(TrainObject(o.label, o.top_px, o.box_full, o.box_visible) for o in labels.objects)
    rel = tuple((k, index[o.on]) for k, o in enumerate(labels.objects) if o.on is not None)
    return TrainImage(labels.image, objs, rel)


def dataset_train_images(ds: Dataset) -> list[TrainImage]:
    """Both images of every pair."""
    out: list[TrainImage] = []
    for k in range(len(ds)):
        rec = ds.pair(k)
        out += [train_images(rec.initial), train_images(rec.target)]
    return out
