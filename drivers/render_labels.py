"""The ground truth of a rendered image, read from the segmentation mask and the settled
bodies (the label format is in docs/architecture.md, "Vision data"): each object's full
box (its turned footprint's corners projected), visible box, visible fraction (against
the pixels it would cover alone), table position, heights, top point and yaw.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pybullet as p

from drivers.heights import size_m
from drivers.render_look import Appearance
from planning.camera import PinholeCamera
from planning.catalogue import Catalogue
from planning.scene import Scene

Box = tuple[float, float, float, float]  # u0, v0, u1, v1 (pixels)
Settled = Mapping[str, tuple[Sequence[float], Sequence[float]]]  # id -> (position, quaternion)


def full_boxes(
    scene: Scene, cat: Catalogue, settled: Settled, cam: PinholeCamera, size: tuple[int, int]
) -> dict[str, Box]:
    """Each object's whole box in the image: its turned footprint's eight corners
    projected, clipped to the image of ``size`` (width, height)."""
    W, H = size
    boxes: dict[str, Box] = {}
    for o in scene.objects:
        cls = cat.get(o.cls)
        pos, orn = settled[o.id]
        Rm = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        fx, fy = cls.footprint[0] / 2, cls.footprint[1] / 2
        hz = cls.height / 2
        corners = np.array([[a, b, c] for a in (-fx, fx) for b in (-fy, fy) for c in (-hz, hz)])
        world = corners @ Rm.T + np.asarray(pos)
        px = cam.project(world)
        lo = np.clip(px.min(axis=0), -0.5, [W - 0.5, H - 0.5])
        hi = np.clip(px.max(axis=0), -0.5, [W - 0.5, H - 0.5])
        boxes[o.id] = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    return boxes


def alone_counts(
    client: int,
    ids: Sequence[str],
    bodies: Mapping[str, int],
    boxes: Mapping[str, Box],
    visible: Mapping[str, int],
    shoot_seg: Callable[[], np.ndarray],
    scale: int,
) -> dict[str, int]:
    """Pixels each object would cover with nothing in front of it: objects whose
    full boxes overlap another's are rendered again (``shoot_seg``: the body-id mask of
    the same view at 1/``scale`` of the resolution) in groups of mutually
    non-overlapping ones, everything else moved out of sight: a count, not a mask, so a
    fast estimate will do."""
    clash: dict[str, set[str]] = {a: set() for a in ids}
    for i, a in enumerate(ids):
        for other in ids[i + 1 :]:
            if boxes_overlap(boxes[a], boxes[other]):
                clash[a].add(other)
                clash[other].add(a)
    counts = dict(visible)
    todo = sorted((a for a in ids if clash[a]), key=lambda a: (-len(clash[a]), a))
    groups: list[list[str]] = []
    for a in todo:
        for g in groups:
            if not any(b in clash[a] for b in g):
                g.append(a)
                break
        else:
            groups.append([a])
    if not groups:
        return counts
    c = client
    saved = {
        oid: p.getBasePositionAndOrientation(b, physicsClientId=c) for oid, b in bodies.items()
    }
    far = 0
    try:
        for g in groups:
            for oid, b in bodies.items():
                if oid in g:
                    p.resetBasePositionAndOrientation(b, *saved[oid], physicsClientId=c)
                else:
                    far += 1
                    p.resetBasePositionAndOrientation(
                        b, (100.0 + far, 100.0, 50.0), saved[oid][1], physicsClientId=c
                    )
            seg = shoot_seg()
            for oid in g:
                n = int(np.count_nonzero(seg == bodies[oid])) * scale**2
                counts[oid] = max(n, visible[oid])
    finally:
        for oid, b in bodies.items():
            p.resetBasePositionAndOrientation(b, *saved[oid], physicsClientId=c)
    return counts


def object_labels(
    scene: Scene,
    which: str,
    cat: Catalogue,
    bodies: Mapping[str, int],
    settled: Settled,
    seg: np.ndarray,
    cam: PinholeCamera,
    look: Appearance,
    boxes: Mapping[str, Box],
    visible: Mapping[str, int],
    alone: Mapping[str, int],
) -> list[dict]:
    """One label per object of ``scene``'s ``which`` arrangement (the label format)."""
    out = []
    for o in scene.objects:
        cls = cat.get(o.cls)
        pos, orn = settled[o.id]
        mask = seg == bodies[o.id]
        if visible[o.id]:
            rows = np.flatnonzero(mask.any(axis=1))
            cols = np.flatnonzero(mask.any(axis=0))
            vbox = [
                float(cols[0]) - 0.5,
                float(rows[0]) - 0.5,
                float(cols[-1]) + 0.5,
                float(rows[-1]) + 0.5,
            ]
        else:
            vbox = None
        bottom = pos[2] - cls.height / 2
        top = bottom + cls.height
        tu, tv = cam.project(np.array([(pos[0], pos[1], top)]))[0]
        yaw = math.degrees(p.getEulerFromQuaternion(orn)[2]) % 360.0
        if yaw > 315:
            yaw -= 360.0
        size = size_m(scene, o.id)
        out.append(
            {
                "instance": o.id,
                "cls": o.cls,
                "label": cls.label,
                "box_full": [round(v, 2) for v in boxes[o.id]],
                "box_visible": vbox,
                "visible_fraction": round(visible[o.id] / max(alone[o.id], 1), 4),
                "on": getattr(o, which).on,
                "table_xy": [round(pos[0], 5), round(pos[1], 5)],
                "bottom_z": round(bottom, 5),
                "top_z": round(top, 5),
                "top_px": [round(float(tu), 2), round(float(tv), 2)],
                "yaw_deg": round(yaw, 2),
                "size": [round(size[0], 4), round(size[1], 4)],
                "colour": look.colours[o.id],
                "pixels": visible[o.id],
            }
        )
    return out


def boxes_overlap(a, b) -> bool:
    return not (a[2] < b[0] or b[2] < a[0] or a[3] < b[1] or b[3] < a[1])
