"""The weights file (``*.pt``, both networks) and its JSON sidecar (``*.json``).

The sidecar (format ``dbrp-vision-weights/1``) says what the weights are for and where
they came from: classes, stacking groups, input size, the networks' widths, the
training data's seed, the training steps and seed, the measured metrics and the
``sha256`` of the ``.pt`` file. Loading checks the sidecar first, then the checksum,
then reads the tensors with ``torch.load(..., weights_only=True)`` (no code from the
file runs) and checks them against the networks. Every fault is a
:class:`WeightsError` naming the file and what is wrong.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import torch

from planning.catalogue import Catalogue, default_catalogue
from planning.numbers import is_number, is_whole
from vision.detector import CentreDetector
from vision.heading import HeadingError, HeadingModel
from vision.relation import CROP, RelationNet

WEIGHTS_FORMAT = "dbrp-vision-weights/1"
DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "perception.pt"
MIN_INPUT_SIZE = 32  # px: the detector's stride-16 encoder needs at least two cells a side
# px: the networks read images a few hundred px a side; a long side of 20,000 would make
# detect allocate gigabytes, so a sidecar (or --input-size) beyond this is refused
MAX_INPUT_SIZE = 2048


class WeightsError(ValueError):
    """A weights file or its sidecar could not be used (the message says which and why)."""


@dataclass
class Perception:
    """Both networks, ready to run, with the sidecar they came with."""

    detector: CentreDetector
    relation: RelationNet
    classes: list[str]
    groups: list[str]
    input_size: int
    sidecar: dict = field(default_factory=dict)
    path: Path | None = None
    headings: HeadingModel | None = None  # the sidecar's heading fit (vision.heading)

    @property
    def class_groups(self) -> list[int]:
        """The group index of every class (label order)."""
        return [self.groups.index(g) for g in self._class_group_names]

    @property
    def _class_group_names(self) -> list[str]:
        return list(self.sidecar["class_groups"])


def sidecar_path(path: str | Path) -> Path:
    return Path(path).with_suffix(".json")


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def catalogue_layout(catalogue: Catalogue) -> tuple[list[str], list[str], list[str]]:
    """(classes in label order, the group names in catalogue order, each class's group)."""
    classes = catalogue.names
    groups = list(catalogue.may_stand_on)
    return classes, groups, [catalogue.get(c).group for c in classes]


def new_perception(
    catalogue: Catalogue | None = None,
    input_size: int = 320,
    detector_width: int = 32,
    relation_width: int = 32,
) -> Perception:
    """Untrained networks for the catalogue's classes and groups."""
    cat = catalogue or default_catalogue()
    classes, groups, class_groups = catalogue_layout(cat)
    side = {
        "format": WEIGHTS_FORMAT,
        "classes": classes,
        "groups": groups,
        "class_groups": class_groups,
        "input_size": input_size,
        "detector": {"width": detector_width},
        "relation": {"width": relation_width, "crop": CROP},
    }
    return Perception(
        CentreDetector(len(classes), len(groups), detector_width),
        RelationNet(relation_width),
        classes,
        groups,
        input_size,
        side,
    )


def save_weights(p: Perception, path: str | Path, extra: dict | None = None) -> Path:
    """Write the ``.pt`` (state dicts only) and the sidecar with its checksum."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    torch.save({"detector": p.detector.state_dict(), "relation": p.relation.state_dict()}, buf)
    tmp = path.with_suffix(".pt.tmp")
    try:
        tmp.write_bytes(buf.getvalue())
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)  # no half-written file left beside the output
        raise
    side = dict(p.sidecar)
    side.update(extra or {})
    side["file"] = path.name
    side["sha256"] = sha256_of(path)
    side["size_bytes"] = path.stat().st_size
    write_sidecar(path, side)
    p.sidecar = side
    p.path = path
    return path


def write_sidecar(path: str | Path, side: dict) -> None:
    sp = sidecar_path(path)
    tmp = sp.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(side, indent=1) + "\n")
        os.replace(tmp, sp)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def read_sidecar(path: str | Path) -> dict:
    sp = sidecar_path(path)
    try:
        side = json.loads(sp.read_text())
    except FileNotFoundError:
        raise WeightsError(f"{sp}: missing sidecar (every weights file needs its .json)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise WeightsError(f"{sp}: cannot read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise WeightsError(f"{sp}: not JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(side, dict) or side.get("format") != WEIGHTS_FORMAT:
        got = side.get("format") if isinstance(side, dict) else type(side).__name__
        raise WeightsError(f"{sp}: field 'format' is {got!r}, expected {WEIGHTS_FORMAT!r}")
    for key in (
        "classes",
        "groups",
        "class_groups",
        "input_size",
        "detector",
        "relation",
        "sha256",
    ):
        if key not in side:
            raise WeightsError(f"{sp}: missing field {key!r}")
    return side


def load_weights(path: str | Path | None = None, catalogue: Catalogue | None = None) -> Perception:
    """Load and check a weights file (default: the shipped ``vision/weights``)."""
    path = Path(path) if path is not None else DEFAULT_WEIGHTS
    if not path.exists():
        raise WeightsError(f"{path}: no such weights file")
    side = read_sidecar(path)
    sp = sidecar_path(path)
    digest = sha256_of(path)
    if digest != side["sha256"]:
        raise WeightsError(
            f"{path}: checksum mismatch (sha256 {digest[:12]}..., the sidecar {sp.name} says "
            f"{str(side['sha256'])[:12]}...): the file is corrupt or not the one described"
        )
    cat = catalogue or default_catalogue()
    classes, groups, class_groups = catalogue_layout(cat)
    if list(side["classes"]) != classes:
        raise WeightsError(
            f"{sp}: trained for classes {side['classes']}, but the catalogue has {classes}"
        )
    if list(side["groups"]) != groups or list(side["class_groups"]) != class_groups:
        raise WeightsError(f"{sp}: trained for other stacking groups than the catalogue's")
    size = _setting(side, sp, "input_size")
    dw = _setting(side, sp, "detector", "width")
    rw = _setting(side, sp, "relation", "width")
    crop = _setting(side, sp, "relation", "crop", default=CROP)
    if crop != CROP:
        raise WeightsError(f"{sp}: field 'relation.crop' is {crop}, only {CROP} is supported")
    if not MIN_INPUT_SIZE <= size <= MAX_INPUT_SIZE:
        raise WeightsError(
            f"{sp}: field 'input_size' is {size} px, expected {MIN_INPUT_SIZE}..{MAX_INPUT_SIZE}"
        )
    check_position_fusion(side, classes, sp)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unpickling fault is "not a weights file"
        raise WeightsError(f"{path}: not a readable torch weights file ({exc})") from None
    if not isinstance(state, dict) or not {"detector", "relation"} <= set(state):
        raise WeightsError(f"{path}: expected the 'detector' and 'relation' state dicts")
    det = CentreDetector(len(classes), len(groups), dw)
    rel = RelationNet(rw)
    for name, net in (("detector", det), ("relation", rel)):
        try:
            net.load_state_dict(state[name])
        except (RuntimeError, TypeError, AttributeError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise WeightsError(
                f"{path}: the {name} weights do not fit the network ({first})"
            ) from None
        net.eval()
    try:
        headings = HeadingModel.from_sidecar(side, classes)
    except HeadingError as exc:
        raise WeightsError(f"{sp}: {exc}") from None
    return Perception(det, rel, classes, groups, size, side, path, headings)


def _setting(side: dict, where: Path, key: str, sub: str | None = None, default=None) -> int:
    """An integer network setting (``key`` or ``key.sub``), named when missing or wrong."""
    name = key if sub is None else f"{key}.{sub}"
    value = side.get(key)
    if sub is not None:
        value = value.get(sub, default) if isinstance(value, dict) else None
    if not is_whole(value):
        raise WeightsError(f"{where}: field {name!r} must be an integer, got {value!r}")
    return int(value)  # type: ignore[arg-type]


def check_position_fusion(side: dict, classes: list[str], where: Path) -> None:
    """The sidecar's ``position_fusion`` (optional) must be ``{"weights": {class: w}}``
    with known classes and finite weights in 0..1: checked at load time, so a bad entry
    is named up front rather than failing once that class is seen mid-run."""
    entry = side.get("position_fusion")
    if entry is None:
        return
    field_ = "field 'position_fusion'"
    if not isinstance(entry, dict):
        raise WeightsError(f"{where}: {field_} must be an object, got {type(entry).__name__}")
    weights = entry.get("weights", {})
    if not isinstance(weights, dict):
        raise WeightsError(f"{where}: {field_}.weights must be an object of class: weight")
    for name, w in weights.items():
        if name not in classes:
            raise WeightsError(f"{where}: {field_}, class {name!r}: not a class of these weights")
        if not is_number(w) or not 0.0 <= w <= 1.0:
            raise WeightsError(
                f"{where}: {field_}, class {name!r}: weight must be a number in 0..1, got {w!r}"
            )
