"""Small deterministic camera images for the image-view tests: the table seen from above
through a real ``planning.camera`` camera, each object's footprint filled with its
class colour (no physics, no renderer), and, for vision mode, a hand-made
``PerceivedScene`` whose boxes are those footprints' pixel boxes."""

from __future__ import annotations

import cv2
import numpy as np

from dbrp_console.imagemarks import class_colour
from dbrp_console.perception import Frame, draft_from_perceived, perceived_record
from planning.camera import PinholeCamera, look_at
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene

SIZE = (160, 120)  # pixels: small, so a snapshot stays cheap


def camera(table: tuple[float, float] = (1.0, 1.0), size: tuple[int, int] = SIZE) -> PinholeCamera:
    """A camera over the table's centre, tilted a little (so boxes are not squares)."""
    cx, cy = table[0] / 2, table[1] / 2
    return look_at((cx, cy - 0.35, 1.3), (cx, cy, 0.0), (0, 1, 0), size, 52.0, "test")


def paint(cam: PinholeCamera, objects) -> np.ndarray:
    """A grey table with each object's footprint (``x, y, w, h, cls``) filled."""
    w, h = cam.size
    img = np.full((h, w, 3), (90, 100, 110), np.uint8)
    for o in objects:
        corners = np.array(
            [
                (o.x - o.w / 2, o.y - o.h / 2, 0),
                (o.x + o.w / 2, o.y - o.h / 2, 0),
                (o.x + o.w / 2, o.y + o.h / 2, 0),
                (o.x - o.w / 2, o.y + o.h / 2, 0),
            ]
        )
        uv = np.round(cam.project(corners)).astype(np.int32)
        cv2.fillConvexPoly(img, uv, class_colour(o.cls))
    return img


def footprint_box(cam: PinholeCamera, o) -> tuple[float, float, float, float]:
    corners = np.array(
        [(o.x + dx * o.w / 2, o.y + dy * o.h / 2, 0) for dx in (-1, 1) for dy in (-1, 1)]
    )
    uv = cam.project(corners)
    return (
        float(uv[:, 0].min()),
        float(uv[:, 1].min()),
        float(uv[:, 0].max()),
        float(uv[:, 1].max()),
    )


def capture_painted(session, perceived: bool = False, low: str | None = None) -> None:
    """Store painted initial and target images (with their camera) in ``session``; with
    ``perceived``, replace the draft by one from a hand-made ``PerceivedScene`` (the
    detector's boxes are the footprints' boxes; ``low`` gets a class score of 0.55)."""
    d = session.draft
    cam = camera(d.table)
    for which in ("initial", "target"):
        session.editor.capture_image(which, paint(cam, d.arrangement(which)), (), cam)
    if not perceived:
        return
    tgt = {o.id: o for o in d.target}
    objs = []
    for o in d.initial:
        t = tgt[o.id]
        score = 0.55 if o.id == low else 0.97

        def view(a, on):
            box = footprint_box(cam, a)
            centre = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
            return ObjectView(box, box, centre, (a.x, a.y), (a.x, a.y), on, 0.95, 0.9, 0.05)

        scores = {o.cls: score, "mug": 1 - score} if o.cls != "mug" else {o.cls: score}
        objs.append(
            PerceivedObject(o.id, o.cls, scores, (o.w, o.h), view(o, o.on), view(t, t.on), 0.93)
        )
    ps = PerceivedScene(objs, {"total": 0.1}, [], cam.size)
    session.store.write("perception.json", perceived_record(ps, "test weights"))
    session.state.perception = {"mode": "vision", "file": "perception.json"}
    frame = Frame(d.name, d.table, d.resolution, d.mode, d.home, d.pick_place_cost)
    session.editor.load_draft(draft_from_perceived(ps, frame), "test perception")
