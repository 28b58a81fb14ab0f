"""What the camera saw, marked for the operator (no Textual here; docs/architecture.md,
"Images in the terminal"): each captured image with one :class:`Mark` per object (its
box in pixels, map letter, class colour, confidence, what it stands on), and the image
drawn at the size it is shown at, so that a one-pixel box line survives in half-blocks.

Where a box comes from: the detector's own box (``perception.json``) while the object
is where the detector put it; otherwise (the ORACLE, a scene file with images, an
object the operator moved or added, the believed state after a step) the object's
footprint box projected through the image's camera (``planning.camera``), its height
from the catalogue. ``Mark.measured`` says which.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from dbrp_console.draft import Draft, DraftObject
from dbrp_console.mapview import KEYS, MapItem
from planning.camera import CameraFileError, PinholeCamera, load_camera
from planning.catalogue import Catalogue, default_catalogue
from vision.draw import draw_box
from vision.geometry import heights

Box = tuple[float, float, float, float]
BGR = tuple[int, int, int]
HIGHLIGHT: BGR = (255, 255, 255)
OUTLINE: BGR = (20, 20, 20)


@dataclass(frozen=True)
class Mark:
    """One object on one image: ``box`` (x0, y0, x1, y1) in the image's pixels."""

    id: str
    key: str  # its letter on the map (the same on both images for a matched pair)
    cls: str
    box: Box
    colour: BGR  # its class's colour (the map's)
    confidence: float | None = None
    on_key: str | None = None  # the letter of what it stands on
    measured: bool = True  # the detector's box (False: projected from the arrangement)

    def label(self, room: int = 99) -> str:
        """``K/B cls 0.93`` shortened to fit ``room`` characters (at least the key)."""
        head = self.key + (f"/{self.on_key}" if self.on_key else "")
        conf = "" if self.confidence is None else f" {self.confidence:.2f}"
        for text in (f"{head} {self.cls}{conf}", f"{head}{conf}", head, self.key):
            if len(text) <= room:
                return text
        return self.key[:room]


@dataclass(frozen=True)
class View:
    """One image as the operator sees it: the BGR pixels, its marks, a caption."""

    name: str  # initial, target, after-step-K, look-K
    image: np.ndarray
    marks: tuple[Mark, ...]
    caption: str

    def hit(self, u: float, v: float) -> str | None:
        """The object under pixel (u, v): the smallest box holding it."""
        inside = [m for m in self.marks if m.box[0] <= u <= m.box[2] and m.box[1] <= v <= m.box[3]]
        if not inside:
            return None
        return min(inside, key=lambda m: (m.box[2] - m.box[0]) * (m.box[3] - m.box[1])).id

    def order(self) -> list[str]:
        """Object ids left to right, then top to bottom (the order keys step through)."""
        return [m.id for m in sorted(self.marks, key=lambda m: (m.box[0], m.box[1], m.id))]


def class_colour(cls: str, catalogue: Catalogue | None = None) -> BGR:
    """The catalogue's colour of a class as BGR (magenta for an unknown class)."""
    try:
        hexa = (catalogue or default_catalogue()).get(cls).colour.lstrip("#")
        r, g, b = (int(hexa[i : i + 2], 16) for i in (0, 2, 4))
    except (ValueError, IndexError):
        r, g, b = 255, 0, 255
    return b, g, r


def pair_keys(draft: Draft) -> tuple[dict[str, str], dict[str, str]]:
    """Map letters for both arrangements: a target object takes the letter of the
    initial object paired with it, so a match reads the same on both images and maps."""
    ki = {o.id: KEYS[i % len(KEYS)] for i, o in enumerate(draft.initial)}
    back = {t: i for i, t in draft.pairs.items() if i in ki}
    kt: dict[str, str] = {}
    spare = iter(KEYS[(len(ki) + k) % len(KEYS)] for k in range(len(draft.target)))
    for o in draft.target:
        kt[o.id] = ki[back[o.id]] if o.id in back else next(spare)
    return ki, kt


def projected_box(camera: PinholeCamera, item: MapItem, z0: float, z1: float) -> Box | None:
    """The pixel bounding box of an object's footprint box from ``z0`` to ``z1`` metres
    (None where it is behind the camera or wholly outside the image)."""
    xs = (item.x - item.w / 2, item.x + item.w / 2)
    ys = (item.y - item.h / 2, item.y + item.h / 2)
    pts = np.array([(x, y, z) for x in xs for y in ys for z in (z0, z1)], float)
    cam = pts @ camera.R.T + camera.t
    if np.any(cam[:, 2] <= 1e-6):
        return None
    uv = camera.project(pts)
    w, h = camera.size
    x0, y0 = float(uv[:, 0].min()), float(uv[:, 1].min())
    x1, y1 = float(uv[:, 0].max()), float(uv[:, 1].max())
    if x1 < 0 or y1 < 0 or x0 >= w or y0 >= h:
        return None
    return max(0.0, x0), max(0.0, y0), min(w - 1.0, x1), min(h - 1.0, y1)


def project_marks(
    items: Sequence[MapItem],
    camera: PinholeCamera,
    keys: dict[str, str],
    confidence: dict[str, float | None] | None = None,
    catalogue: Catalogue | None = None,
) -> list[Mark]:
    """Marks for objects at their arrangement's positions, seen through ``camera``."""
    cat = catalogue or default_catalogue()
    known = [it for it in items if it.cls in cat.classes]
    index = {it.id: k for k, it in enumerate(known)}
    on = [index.get(it.on) if it.on else None for it in known]
    bottoms, tops = heights([it.cls for it in known], on, cat)
    out = []
    for k, it in enumerate(known):
        box = projected_box(camera, it, bottoms[k], tops[k])
        if box is None:
            continue
        out.append(
            Mark(
                it.id,
                keys.get(it.id, "?"),
                it.cls,
                box,
                class_colour(it.cls, cat),
                (confidence or {}).get(it.id),
                keys.get(it.on) if it.on else None,
                measured=False,
            )
        )
    return out


def draft_marks(
    draft: Draft,
    which: str,
    camera: PinholeCamera | None,
    perceived: dict | None,
    keys: dict[str, str],
) -> list[Mark]:
    """The draft's objects of one arrangement on its image: the detector's box where
    the object is still where the detector saw it, the projected footprint otherwise."""
    boxes = _detector_boxes(perceived, which)
    objs = draft.arrangement(which)
    out: list[Mark] = []
    rest: list[DraftObject] = []
    for o in objs:
        det = o.detected or {}
        same = det and (det.get("x"), det.get("y"), det.get("on")) == (o.x, o.y, o.on)
        if same and o.id in boxes:
            out.append(
                Mark(
                    o.id,
                    keys.get(o.id, "?"),
                    o.cls,
                    boxes[o.id],
                    class_colour(o.cls),
                    o.confidence,
                    keys.get(o.on) if o.on else None,
                )
            )
        else:
            rest.append(o)
    if camera is not None and rest:
        items = [MapItem(o.id, o.cls, o.x, o.y, o.w, o.h, o.on) for o in objs]
        conf = {o.id: o.confidence for o in objs}
        wanted = {o.id for o in rest}
        out += [m for m in project_marks(items, camera, keys, conf) if m.id in wanted]
    return out


def _detector_boxes(perceived: dict | None, which: str) -> dict[str, Box]:
    """Each perceived object's visible box in one image (``perception.json``)."""
    if not perceived or perceived.get("mode") == "oracle":
        return {}
    out = {}
    for o in perceived.get("objects", []):
        try:
            b = o[which]["box"]
            out[str(o["id"])] = (float(b[0]), float(b[1]), float(b[2]), float(b[3]))
        except (KeyError, TypeError, ValueError, IndexError):
            continue  # a record without boxes: the projection draws that object
    return out


# ---------------------------------------------------------------- reading the folder

_CACHE: dict[tuple[str, int], np.ndarray] = {}


def read_image(path: Path) -> np.ndarray | None:
    """A stored BGR image (cached while the file is unchanged), None if unreadable."""
    try:
        key = (str(path), path.stat().st_mtime_ns)
    except OSError:
        return None
    if key not in _CACHE:
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            return None
        if len(_CACHE) > 16:
            _CACHE.clear()
        _CACHE[key] = img
    return _CACHE[key]


def read_camera(path: Path) -> PinholeCamera | None:
    try:
        return load_camera(path)
    except (CameraFileError, OSError):
        return None


def read_perceived(root: Path, record: dict | None) -> dict | None:
    """The session's ``perception.json`` for vision mode (None: oracle, none, unreadable)."""
    if not record or record.get("mode") != "vision":
        return None
    try:
        data = json.loads((root / str(record.get("file", "perception.json"))).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def capture_views(
    root: Path,
    images: dict[str, str],
    cameras: dict[str, str],
    record: dict | None,
    draft: Draft | None,
) -> list[View]:
    """The initial and target images that exist, marked with the draft's objects."""
    perceived = read_perceived(root, record)
    oracle = bool(record) and record.get("mode") == "oracle"
    keys = pair_keys(draft) if draft is not None else ({}, {})
    out = []
    for which, k in zip(("initial", "target"), keys):
        if which not in images:
            continue
        img = read_image(root / images[which])
        if img is None:
            continue
        cam = read_camera(root / cameras[which]) if which in cameras else None
        marks = draft_marks(draft, which, cam, perceived, k) if draft is not None else []
        how = "ORACLE ground truth" if oracle else ("vision" if perceived else "")
        if marks and not all(m.measured for m in marks) and not oracle:
            how = (how + ", " if how else "") + "some boxes projected"
        out.append(View(which, img, tuple(marks), which.upper() + (f" · {how}" if how else "")))
    return out


LOOK_PREFIXES = ("after-step-", "look-", "settle-")


def latest_step_image(root: Path, images: dict[str, str]) -> str | None:
    """The name of the last image a look took (``after-step-K`` after a step, ``look-K``
    on request, ``settle-K`` by the settle pass), if any: the session's images are kept
    in the order they were taken."""
    looks = [
        name
        for name in images
        if any(name.startswith(p) and name.removeprefix(p).isdigit() for p in LOOK_PREFIXES)
    ]
    return looks[-1] if looks else None


# ---------------------------------------------------------------- drawing


def fit(image_size: tuple[int, int], room: tuple[int, int]) -> tuple[int, int]:
    """The largest (w, h) of the image's aspect inside ``room`` pixels (at least 1x1)."""
    iw, ih = image_size
    s = min(room[0] / iw, room[1] / ih)
    return max(1, int(iw * s)), max(1, int(ih * s))


def draw_view(
    view: View,
    size: tuple[int, int],
    highlight: Iterable[str] = (),
    labels: bool = True,
) -> np.ndarray:
    """The view's image resized to ``size`` (w, h) pixels, with each mark's box (one
    pixel wide where small, so it stays a line in half-blocks) ringed in black (white for a
    highlighted object), a line from a stacked object to its base, and, with ``labels``,
    each label in pixels."""
    hi = set(highlight)
    ih, iw = view.image.shape[:2]
    w, h = size
    canvas = cv2.resize(view.image, (w, h), interpolation=cv2.INTER_AREA)
    sx, sy = w / iw, h / ih
    thick = 1 if w < 400 else 2
    by_key = {m.key: m for m in view.marks}
    for m in view.marks:
        x0, y0, x1, y1 = (
            int(round(c)) for c in (m.box[0] * sx, m.box[1] * sy, m.box[2] * sx, m.box[3] * sy)
        )
        base = by_key.get(m.on_key) if m.on_key else None
        if base is not None:
            c0 = ((x0 + x1) // 2, (y0 + y1) // 2)
            b = base.box
            c1 = (int((b[0] + b[2]) / 2 * sx), int((b[1] + b[3]) / 2 * sy))
            cv2.line(canvas, c0, c1, m.colour, thick)
        text = m.label() if labels else ""
        # a dark line outside the coloured one: the box shows on the table and on an object
        # of its own colour alike; a highlighted object gets a white frame outside that
        ring = HIGHLIGHT if m.id in hi else OUTLINE
        draw_box(canvas, (x0 - thick, y0 - thick, x1 + thick, y1 + thick), ring, "", thick)
        draw_box(canvas, (x0, y0, x1, y1), m.colour, text, thick, 0.35 if w < 500 else 0.45)
    return canvas
