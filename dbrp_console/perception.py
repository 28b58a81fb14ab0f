"""Perception as the console uses it (docs/architecture.md, "Capture and perception"):
load the networks with a clear message for a bad weights file, turn an image pair's
:class:`vision.perceived.PerceivedScene` into the operator's draft, read one image on its
own for the closed loop, and describe what was perceived for the session record.

``vision`` is imported lazily, so that the console starts (and the oracle works)
without torch being loaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dbrp_console.draft import Draft, DraftObject
from dbrp_console.lookcheck import TableObject
from planning.camera import CameraFileError, PinholeCamera, load_camera

if TYPE_CHECKING:
    from vision.perceived import PerceivedScene
    from vision.pipeline import Perceiver

PERCEPTION_MODES = ("vision", "oracle")
VISION_SOURCE = "vision"
ORACLE_SOURCE = "ORACLE: stand-in ground truth"


class PerceptionError(ValueError):
    """Perception cannot run: a bad weights or camera file (the message names it)."""


@dataclass(frozen=True)
class Frame:
    """The shape of the table the draft is built on (the task's, where one is known)."""

    name: str = "perceived"
    table: tuple[float, float] = (1.0, 1.0)
    resolution: float = 0.01
    mode: str = "stationary"
    home: tuple[float, float] | None = None
    pick_place_cost: float = 0.2


def load_perceiver(weights: str | Path | None = None) -> Perceiver:
    """The networks of ``weights`` (default: the shipped ones); :class:`PerceptionError`
    naming the file and the fault otherwise."""
    try:
        from vision.pipeline import Perceiver
        from vision.weights import WeightsError
    except ImportError as exc:  # torch or OpenCV missing from the environment
        raise PerceptionError(
            f"perception needs the vision package's dependencies: {exc}"
        ) from None
    try:
        return Perceiver.load(weights, threads=1)
    except WeightsError as exc:
        raise PerceptionError(f"weights file {exc}") from None


def read_camera_file(path: str | Path) -> PinholeCamera:
    """A ``dbrp-camera/1`` file, or :class:`PerceptionError` naming it and the fault."""
    try:
        return load_camera(path)
    except CameraFileError as exc:
        raise PerceptionError(f"camera file {exc}") from None


def size_fault(
    image: np.ndarray, camera: PinholeCamera, image_name: str, camera_file: str
) -> str | None:
    """Why ``image`` cannot be read with ``camera`` (from ``camera_file``), or None: a
    camera file made for another image size would put every object in the wrong place."""
    h, w = image.shape[:2]
    if (w, h) == tuple(camera.size):
        return None
    return (
        f"camera file {camera_file}: made for {camera.size[0]}x{camera.size[1]} images, "
        f"but {image_name} is {w}x{h}"
    )


def weights_label(perceiver: Perceiver) -> str:
    """Which weights ran (file and the start of its checksum) for the record."""
    p = perceiver.p
    sha = str(p.sidecar.get("sha256", "?"))[:12]
    return f"{p.path or 'shipped weights'} (sha256 {sha}...)"


def draft_from_perceived(ps: PerceivedScene, frame: Frame) -> Draft:
    """The operator's draft: each perceived object in both arrangements under its
    perceived id (so pairs are the perceived matches), with its class scores, match and
    relation confidence and the detector's own values kept in ``detected``."""
    d = Draft(
        name=frame.name,
        table=frame.table,
        resolution=frame.resolution,
        mode=frame.mode,
        home=frame.home,
        pick_place_cost=frame.pick_place_cost,
    )
    for o in ps.objects:
        for which in ("initial", "target"):
            v = o.view(which)
            x, y = round(v.scene_xy[0], 4), round(v.scene_xy[1], 4)
            obj = DraftObject(
                o.id,
                o.cls,
                x,
                y,
                round(float(o.size[0]), 4),
                round(float(o.size[1]), 4),
                v.on,
                round(float(o.confidence), 4),
                VISION_SOURCE,
                class_scores={k: round(float(s), 4) for k, s in o.class_scores.items()},
                match_confidence=round(float(o.match_confidence), 4),
                relation_confidence=round(float(v.relation_confidence), 4),
                detected={"cls": o.cls, "x": x, "y": y, "on": v.on, "score": round(v.score, 4)},
            )
            d.arrangement(which).append(obj)
    d.pairs = {o.id: o.id for o in ps.objects}
    return d


def perceived_record(ps: PerceivedScene, weights: str) -> dict[str, Any]:
    """What perception gave, as the session folder keeps it (``perception.json``)."""
    data = ps.to_dict()
    data["format"] = "dbrp-perception/1"
    data["weights"] = weights
    return data


def perceived_from_record(data: object) -> PerceivedScene | None:
    """The :class:`PerceivedScene` that :func:`perceived_record` wrote, rebuilt (a resumed
    session's pair reading, for the settle pass); None where the record does not hold
    every field of every object (the oracle's label, an older or damaged file)."""
    from vision.perceived import ObjectView, PerceivedObject, PerceivedScene

    if not isinstance(data, dict) or not isinstance(data.get("objects"), list):
        return None

    def view(v: dict) -> ObjectView:
        return ObjectView(
            box=_floats(v["box"], 4),
            box_full=_floats(v["box_full"], 4),
            point_px=_floats(v["point_px"], 2),
            xy=_floats(v["xy"], 2),
            scene_xy=_floats(v["scene_xy"], 2),
            on=None if v["on"] is None else str(v["on"]),
            score=float(v["score"]),
            relation_confidence=float(v["relation_confidence"]),
            top_z=float(v["top_z"]),
        )

    try:
        objects = [
            PerceivedObject(
                id=str(o["id"]),
                cls=str(o["cls"]),
                class_scores={str(k): float(s) for k, s in dict(o["class_scores"]).items()},
                size=_floats(o["size"], 2),
                initial=view(o["initial"]),
                target=view(o["target"]),
                match_confidence=float(o["match_confidence"]),
            )
            for o in data["objects"]
        ]
        size = data.get("image_size") or (0, 0)
        return PerceivedScene(
            objects,
            timings={str(k): float(v) for k, v in dict(data.get("timings") or {}).items()},
            dropped=[(str(w), str(c), float(s)) for w, c, s in data.get("dropped") or []],
            image_size=(int(size[0]), int(size[1])),
            warnings=[str(w) for w in data.get("warnings") or []],
        )
    except (KeyError, TypeError, ValueError, IndexError):
        return None


def _floats(values: Any, n: int) -> Any:
    """``n`` numbers as a tuple (a JSON list read back); ValueError for another count."""
    out = tuple(float(v) for v in values)
    if len(out) != n:
        raise ValueError(f"expected {n} numbers, got {len(out)}")
    return out


def timings_line(ps: PerceivedScene) -> str:
    t = ps.timings
    stages = ", ".join(f"{k} {v:.3f} s" for k, v in t.items() if k != "total")
    return f"{t.get('total', 0.0):.3f} s ({stages})"


def look(perceiver: Perceiver, image: np.ndarray, camera: PinholeCamera) -> list[TableObject]:
    """One image on its own (the closed loop's look after a step), read as each image
    of a pair is (``Perceiver.view``); a stacked object stands where its stack's bottom
    does."""
    return [
        TableObject(s.id, s.cls, s.scene_xy, s.on, s.size, dict(s.class_scores))
        for s in perceiver.view(image, camera)
    ]
