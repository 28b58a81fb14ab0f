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
from vision.consensus import KEEP, Consensus, cost_matrix, reconcile
from vision.decode import Detection, box_iou, decode, regroup
from vision.exposure import compensated, exposure_problems, exposure_shares
from vision.geometry import (
    footprint_on_table,
    heights,
    position_from_box,
    root_of,
    table_positions,
)
from vision.heading import signatures
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene, SeenObject, class_ids
from vision.preprocess import prepare
from vision.refine import EdgeImage, outline_shape, refine_position
from vision.relation import boxes_overlap, crop_pair, relation_probabilities
from vision.rules import Stacking, enforce
from vision.weights import Perception, load_weights

VIEWS = ("initial", "target")
DEFAULT_POINT_WEIGHT = 0.5  # share of the centre-point reading in an object's position


@dataclass(frozen=True)
class Settings:
    """Thresholds: ``candidate`` for a peak to be considered at all, ``keep`` for the
    mean score of a matched pair to be an object."""

    candidate: float = 0.08
    keep: float = KEEP
    flip: bool = True  # also run the mirrored image and average (test-time augmentation)
    refine: bool = True  # table-level containers placed by their outline (vision.refine)


@dataclass(frozen=True)
class MatchFeatures:
    """What the matching reads of each image besides the detections (one list entry per
    image): the colour descriptors (:mod:`vision.appearance`), the table points at table
    height, and the heading signatures (:mod:`vision.heading`; empty when the Perceiver
    has no heading model)."""

    colours: list[np.ndarray]
    xy: list[np.ndarray]
    signatures: list[list[np.ndarray | None]]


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
        self.headings = perception.headings  # None: the weights have no heading fit
        # each class's height: where a round object's lean is read (vision.heading.lean)
        self.class_heights = {c: self.cat.get(c).height for c in self.cat.names}
        if threads:
            torch.set_num_threads(threads)

    @classmethod
    def load(cls, weights=None, catalogue: Catalogue | None = None, **kw) -> Perceiver:
        """From a weights file (default: the shipped one); raises ``WeightsError``."""
        cat = catalogue or default_catalogue()
        return cls(load_weights(weights, cat), cat, **kw)

    # ------------------------------------------------------------------ stages
    def detect(self, images: list[np.ndarray]) -> list[list[Detection]]:
        """Detections per image (one forward pass for all, mirrored copies included)."""
        n = len(images)
        batch = list(images)
        if self.settings.flip:
            batch += [np.ascontiguousarray(img[:, ::-1]) for img in images]
        prepared = [prepare(img, self.p.input_size) for img in batch]
        shapes = {a.shape for a, _ in prepared}
        with torch.no_grad():
            if len(shapes) == 1:
                x = torch.from_numpy(np.stack([a for a, _ in prepared]))
                heat, reg = self.p.detector(x)
                outs = [(heat[k], reg[k]) for k in range(len(batch))]
            else:
                outs = []
                for a, _ in prepared:
                    h, r = self.p.detector(torch.from_numpy(a)[None])
                    outs.append((h[0], r[0]))
        groups = self.p.class_groups
        dets = [
            decode(h, r, rs, self.p.classes, groups, self.settings.candidate)
            for (h, r), (_, rs) in zip(outs, prepared)
        ]
        if not self.settings.flip:
            return dets
        return [
            merge_readings(dets[k], [mirror(d, images[k].shape[1]) for d in dets[n + k]], self.cat)
            for k in range(n)
        ]

    def match(
        self,
        images: list[np.ndarray],
        cameras: list[PinholeCamera],
        dets: list[list[Detection]],
    ) -> Consensus:
        """The consensus filter and instance matching of one pair's detections."""
        return self.consensus(dets, self.match_features(images, cameras, dets))

    def match_features(
        self,
        images: list[np.ndarray],
        cameras: list[PinholeCamera],
        dets: list[list[Detection]],
    ) -> MatchFeatures:
        """What the matching reads of each image besides the detections."""
        colours = [descriptors(img, d, self.cat.can_stack) for img, d in zip(images, dets)]
        xy = [
            table_positions(cam, np.array([x.point for x in d]).reshape(-1, 2), [0.0] * len(d))
            for cam, d in zip(cameras, dets)
        ]
        heads = (
            [
                signatures(img, d, cam, self.class_heights)
                for img, d, cam in zip(images, dets, cameras)
            ]
            if self.headings
            else []
        )
        return MatchFeatures(colours, xy, heads)

    def consensus(self, dets: list[list[Detection]], features: MatchFeatures) -> Consensus:
        """The consensus of the two images' detections (:mod:`vision.consensus`)."""
        colours, xy = features.colours, features.xy
        heading = None
        if self.headings is not None and features.signatures:
            heading = self.headings.costs(dets[0], dets[1], *features.signatures)
        cost = cost_matrix(
            dets[0], dets[1], colours[0], colours[1], xy[0], xy[1], self.settings.keep, heading
        )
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

    def positions(
        self,
        image: np.ndarray,
        camera: PinholeCamera,
        dets: list[Detection],
        classes: list[str],
        on: list[int | None],
        sizes: list[tuple[float, float]] | None = None,
    ) -> tuple[np.ndarray, list[float], list[tuple[float, float]]]:
        """Table positions ``(N, 2)``, top heights and footprints of one image's objects:
        the centre point at the object's own height and the full box's fit, blended by
        the weights' per-class ``position_fusion``; then a table-level box, basket, pot
        or bowl is placed by its outline (:mod:`vision.refine`). ``sizes`` (the turned
        footprints) are read from this image's boxes unless given."""
        bottoms, tops = heights(classes, on, self.cat)
        pts = np.array([x.point for x in dets]).reshape(-1, 2)
        xy = table_positions(camera, pts, tops)
        if sizes is None:
            sizes = [
                footprint_on_table(camera, x.box_full, tops[i], self.cat.get(classes[i]).footprint)
                for i, x in enumerate(dets)
            ]
        fusion = self.p.sidecar.get("position_fusion", {}).get("weights", {})
        edges: EdgeImage | None = None
        for i, x in enumerate(dets):
            w = float(fusion.get(classes[i], DEFAULT_POINT_WEIGHT))
            if w < 1.0:
                bxy = position_from_box(camera, x.box_full, sizes[i], bottoms[i], tops[i], xy[i])
                xy[i] = w * xy[i] + (1 - w) * bxy
            shape = outline_shape(self.cat.get(classes[i]))
            if self.settings.refine and shape is not None and on[i] is None:
                edges = edges or EdgeImage.of(image)
                r = refine_position(edges, camera, shape, xy[i], sizes[i], bottoms[i], tops[i])
                if r.accepted:
                    xy[i] = r.xy
        return xy, tops, sizes

    def _as_voted(self, d: Detection, cls: str, groups: list[str]) -> Detection:
        """A detection whose group the vote overruled, re-read from the voted group's map."""
        g = self.cat.get(cls).group
        if self.cat.get(d.cls).group == g:
            return d
        return regroup(d, cls, groups.index(g))

    def view(
        self, image: np.ndarray, camera: PinholeCamera, keep: float | None = None
    ) -> list[SeenObject]:
        """One image on its own (the closed loop's look after a step): detections scoring
        ``keep`` or more (default: the keep threshold; a second look may ask for less),
        their stacking by the relation network and the catalogue's rules, and table
        positions as :meth:`positions` reads them for each image of a pair."""
        keep = self.settings.keep if keep is None else keep
        dets = without_twins(
            [d for d in self.detect([compensated(image)])[0] if d.score >= keep], self.cat
        )
        classes = [d.cls for d in dets]
        ids = class_ids(classes)
        stacking, _ = self.relations(image, dets, classes)
        on = list(stacking.on)
        xy, _, sizes = self.positions(image, camera, dets, classes, on)
        out = []
        for i, d in enumerate(dets):
            r = root_of(on, i)
            out.append(
                SeenObject(
                    ids[i],
                    d.cls,
                    (float(xy[i, 0]), float(xy[i, 1])),
                    (float(xy[r, 0]), float(xy[r, 1])),
                    None if on[i] is None else ids[on[i]],  # type: ignore[index]
                    (float(sizes[i][0]), float(sizes[i][1])),
                    float(d.score),
                    {c: float(v) for c, v in d.probabilities().items()},
                )
            )
        return out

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
        shares = [exposure_shares(img) for img in images]  # read once: curve and warnings
        dets = self.detect([compensated(img, sh) for img, sh in zip(images, shares)])
        t1 = time.perf_counter()
        cons = self.match(images, cameras, dets)
        t2 = time.perf_counter()
        classes = [m.cls for m in cons.objects]
        ids = class_ids(classes)
        groups = list(self.p.groups)
        per_view: list[list[Detection]] = [
            [self._as_voted(dets[0][m.initial], m.cls, groups) for m in cons.objects],
            [self._as_voted(dets[1][m.target], m.cls, groups) for m in cons.objects],
        ]
        stackings = [self.relations(img, d, classes)[0] for img, d in zip(images, per_view)]
        t3 = time.perf_counter()
        views: list[list[ObjectView]] = []
        sizes: list[tuple[float, float]] = []  # read in the initial image, kept for both
        for img, cam, d, st in zip(images, cameras, per_view, stackings):
            on = list(st.on)
            xy, tops, sizes = self.positions(img, cam, d, classes, on, sizes or None)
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
            objects.append(
                PerceivedObject(
                    ids[i],
                    m.cls,
                    m.class_scores,
                    sizes[i],
                    views[0][i],
                    views[1][i],
                    m.match_confidence,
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
            [w for v, img, sh in zip(VIEWS, images, shares) for w in exposure_problems(img, v, sh)],
        )


TWIN_IOU = 0.5  # full boxes this alike, of classes that cannot stack, are one object


def without_twins(dets: list[Detection], cat: Catalogue) -> list[Detection]:
    """A single image's detections less the weaker of two whose full boxes overlap by
    :data:`TWIN_IOU` or more although neither class may stand on the other: two such
    objects cannot lie in one place, so it is one object read twice (a spoon also read
    as a banana, 0.73 and 0.35, boxes 0.6 alike: the closed loop saw "a banana where
    nothing should be" after every step of pipeline task 30, 10 objects, seed 12). A pair
    of images has the consensus filter for this; one image on its own has only this."""
    kept: list[Detection] = []
    for d in sorted(dets, key=lambda d: -d.score):
        if any(
            box_iou(o.box_full, d.box_full) >= TWIN_IOU
            and not cat.can_stack(d.cls, o.cls)
            and not cat.can_stack(o.cls, d.cls)
            for o in kept
        ):
            continue
        kept.append(d)
    order = {id(d): k for k, d in enumerate(dets)}
    return sorted(kept, key=lambda d: order[id(d)])


def mirror(d: Detection, width: int) -> Detection:
    """A detection in a left-right mirrored image, in the original image's pixels."""
    w1 = width - 1

    def point(p):
        return (w1 - p[0], p[1])

    def box(b):
        return (w1 - b[2], b[1], w1 - b[0], b[3])

    by_group = tuple((point(p), box(f), box(v)) for p, f, v in d.by_group)
    return Detection(
        d.cls,
        d.score,
        d.class_scores,
        point(d.point),
        box(d.box_full),
        box(d.box_visible),
        d.other_scores,
        by_group,
    )


def merge_readings(a: list[Detection], b: list[Detection], cat: Catalogue) -> list[Detection]:
    """Two readings of one image (direct and mirrored) averaged: detections of one group
    whose points are close are one object; one seen in a single reading keeps half its
    score (the other reading gave it none)."""
    used: set[int] = set()
    out: list[Detection] = []
    group = {c: cat.get(c).group for d in a + b for c in d.class_scores}
    for d in sorted(a, key=lambda x: -x.score):
        side = min(d.box_visible[2] - d.box_visible[0], d.box_visible[3] - d.box_visible[1])
        reach = max(3.0, 0.3 * side)
        best, best_dist = None, reach
        for k, e in enumerate(b):
            if k in used or group[e.cls] != group[d.cls]:
                continue
            dist = float(np.hypot(e.point[0] - d.point[0], e.point[1] - d.point[1]))
            if dist < best_dist:
                best, best_dist = k, dist
        if best is None:
            out.append(_scaled(d, 0.5))
            continue
        used.add(best)
        out.append(_average(d, b[best]))
    out += [_scaled(e, 0.5) for k, e in enumerate(b) if k not in used]
    return out


def _scaled(d: Detection, f: float) -> Detection:
    cs = {c: v * f for c, v in d.class_scores.items()}
    others = {c: v * f for c, v in d.other_scores.items()}
    return Detection(d.cls, d.score * f, cs, d.point, d.box_full, d.box_visible, others, d.by_group)


def _mean_scores(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
    return {c: (a.get(c, 0.0) + b.get(c, 0.0)) / 2 for c in a.keys() | b.keys()}


def _average(d: Detection, e: Detection) -> Detection:
    cs = _mean_scores(d.class_scores, e.class_scores)
    best = max(cs, key=cs.__getitem__)
    others = {c: v for c, v in _mean_scores(d.other_scores, e.other_scores).items() if c not in cs}

    def mean(x, y):
        return tuple((u + v) / 2 for u, v in zip(x, y))

    by_group = tuple(
        (mean(a[0], b[0]), mean(a[1], b[1]), mean(a[2], b[2]))
        for a, b in zip(d.by_group, e.by_group)
    )
    return Detection(
        best,
        cs[best],
        cs,
        mean(d.point, e.point),
        mean(d.box_full, e.box_full),
        mean(d.box_visible, e.box_visible),
        others,
        by_group,
    )
