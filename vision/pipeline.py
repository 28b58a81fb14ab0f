"""The perception pipeline for one image pair (initial and target arrangement).

Stages (each timed): detect both images in one batch; consensus and Hungarian
matching across them; the relation network on candidate pairs in each image, with
the catalogue's rules enforced; table positions at each object's own height.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from planning.camera import PinholeCamera
from planning.catalogue import Catalogue, default_catalogue
from vision.appearance import descriptors
from vision.consensus import Consensus, cost_matrix, reconcile
from vision.decode import Detection, decode
from vision.geometry import footprint_on_table, heights, root_of, table_positions
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene
from vision.preprocess import prepare
from vision.relation import boxes_overlap, crop_pair, relation_probabilities
from vision.rules import Stacking, enforce
from vision.weights import Perception, load_weights

VIEWS = ("initial", "target")


@dataclass(frozen=True)
class Settings:
    """Thresholds: ``candidate`` for a peak to be considered at all, ``keep`` for the
    mean score of a matched pair to be an object."""

    candidate: float = 0.08
    keep: float = 0.3


class Perceiver:
    """Runs the networks of one weights file on image pairs."""

    def __init__(
        self,
        perception: Perception,
        catalogue: Catalogue | None = None,
        settings: Settings | None = None,
        threads: int | None = None,
    ) -> None:
        self.p = perception
        self.cat = catalogue or default_catalogue()
        self.settings = settings or Settings()
        if threads:
            torch.set_num_threads(threads)

    @classmethod
    def load(cls, weights=None, catalogue: Catalogue | None = None, **kw) -> Perceiver:
        """From a weights file (default: the shipped one); raises ``WeightsError``."""
        cat = catalogue or default_catalogue()
        return cls(load_weights(weights, cat), cat, **kw)

    # ------------------------------------------------------------------ stages
    def detect(self, images: list[np.ndarray]) -> list[list[Detection]]:
        """Detections per image (one forward pass for all)."""
        prepared = [prepare(img, self.p.input_size) for img in images]
        shapes = {a.shape for a, _ in prepared}
        with torch.no_grad():
            if len(shapes) == 1:
                x = torch.from_numpy(np.stack([a for a, _ in prepared]))
                heat, reg = self.p.detector(x)
                outs = [(heat[k], reg[k]) for k in range(len(images))]
            else:
                outs = []
                for a, _ in prepared:
                    h, r = self.p.detector(torch.from_numpy(a)[None])
                    outs.append((h[0], r[0]))
        groups = self.p.class_groups
        return [
            decode(h, r, rs, self.p.classes, groups, self.settings.candidate)
            for (h, r), (_, rs) in zip(outs, prepared)
        ]

    def match(
        self,
        images: list[np.ndarray],
        cameras: list[PinholeCamera],
        dets: list[list[Detection]],
    ) -> Consensus:
        colours = [descriptors(img, d) for img, d in zip(images, dets)]
        xy = [
            table_positions(cam, np.array([x.point for x in d]).reshape(-1, 2), [0.0] * len(d))
            for cam, d in zip(cameras, dets)
        ]
        cost = cost_matrix(dets[0], dets[1], colours[0], colours[1], xy[0], xy[1])
        return reconcile(dets[0], dets[1], cost, self.settings.keep)

    def relations(
        self, image: np.ndarray, dets: list[Detection], classes: list[str]
    ) -> tuple[Stacking, dict[tuple[int, int], np.ndarray]]:
        """The relation network on candidate pairs, then the rules."""
        pairs = []
        for a in range(len(dets)):
            for b in range(a + 1, len(dets)):
                if not (
                    self.cat.can_stack(classes[a], classes[b])
                    or self.cat.can_stack(classes[b], classes[a])
                ):
                    continue
                if boxes_overlap(dets[a].box_full, dets[b].box_full):
                    pairs.append((a, b))
        crops = (
            np.stack(
                [
                    crop_pair(
                        image, dets[a].box_full, dets[b].box_full, dets[a].point, dets[b].point
                    )
                    for a, b in pairs
                ]
            )
            if pairs
            else np.zeros((0, 5, 1, 1), np.float32)
        )
        probs = relation_probabilities(self.p.relation, crops)
        table = {pair: probs[k] for k, pair in enumerate(pairs)}
        return enforce(classes, table, self.cat), table

    # ------------------------------------------------------------------ all
    def perceive(
        self,
        initial: np.ndarray,
        target: np.ndarray,
        camera_initial: PinholeCamera,
        camera_target: PinholeCamera,
    ) -> PerceivedScene:
        """One pair of BGR images with their cameras to a :class:`PerceivedScene`."""
        t0 = time.perf_counter()
        images = [initial, target]
        cameras = [camera_initial, camera_target]
        dets = self.detect(images)
        t1 = time.perf_counter()
        cons = self.match(images, cameras, dets)
        t2 = time.perf_counter()
        classes = [m.cls for m in cons.objects]
        ids = _ids(classes)
        per_view: list[list[Detection]] = [
            [dets[0][m.initial] for m in cons.objects],
            [dets[1][m.target] for m in cons.objects],
        ]
        stackings = [self.relations(img, d, classes)[0] for img, d in zip(images, per_view)]
        t3 = time.perf_counter()
        views: list[list[ObjectView]] = []
        for cam, d, st in zip(cameras, per_view, stackings):
            on = list(st.on)
            _, tops = heights(classes, on, self.cat)
            pts = np.array([x.point for x in d]).reshape(-1, 2)
            xy = table_positions(cam, pts, tops)
            vs = []
            for i, x in enumerate(d):
                r = root_of(on, i)
                vs.append(
                    ObjectView(
                        box=x.box_visible,
                        box_full=x.box_full,
                        point_px=x.point,
                        xy=(float(xy[i, 0]), float(xy[i, 1])),
                        scene_xy=(float(xy[r, 0]), float(xy[r, 1])),
                        on=None if on[i] is None else ids[on[i]],  # type: ignore[index]
                        score=x.score,
                        relation_confidence=st.confidence[i],
                        top_z=tops[i],
                    )
                )
            views.append(vs)
        objects = []
        for i, m in enumerate(cons.objects):
            v0 = views[0][i]
            size = footprint_on_table(
                camera_initial, v0.box_full, v0.top_z, self.cat.get(m.cls).footprint
            )
            objects.append(
                PerceivedObject(
                    ids[i], m.cls, m.class_scores, size, v0, views[1][i], m.match_confidence
                )
            )
        t4 = time.perf_counter()
        dropped = [
            (VIEWS[v], dets[v][k].cls, round(dets[v][k].score, 3))
            for v, idx in ((0, cons.dropped_initial), (1, cons.dropped_target))
            for k in idx
            if dets[v][k].score >= self.settings.keep
        ]
        h, w = initial.shape[:2]
        return PerceivedScene(
            objects,
            {
                "detect": t1 - t0,
                "match": t2 - t1,
                "relations": t3 - t2,
                "positions": t4 - t3,
                "total": t4 - t0,
            },
            dropped,
            (w, h),
        )


def _ids(classes: list[str]) -> list[str]:
    """``CLASS-K`` ids, numbered per class from 1 in the order given."""
    count: dict[str, int] = {}
    out = []
    for c in classes:
        count[c] = count.get(c, 0) + 1
        out.append(f"{c}-{count[c]}")
    return out
