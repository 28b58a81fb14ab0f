"""The heading fit (:mod:`vision.heading`): per class, how the gap of the same instance
in both images and of two instances that point different ways are spread, on rendered
pairs whose labels give each instance's yaw, read from the product's own detections.
Written into the weights' sidecar as ``headings`` by ``dbrp vision fit-headings``.
"""

from __future__ import annotations

import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from vision.data import Dataset
from vision.evaluate import label_instances
from vision.exposure import compensated, exposure_shares
from vision.heading import ClassHeading, gap, lie, signatures
from vision.pipeline import Perceiver
from vision.preprocess import read_image

TURNED_DEG = 45.0  # two instances this far apart in yaw point different ways
# On seed 4 (1,600 pairs) the classes fall into two groups: separations 1.48-4.14 for
# fork, spoon, knife and banana, 1.05 and less for the others. The line is between them:
# basket (1.05) on the cue made both development sets worse
# (docs/benchmarks/vision/matching.md, "The heading").
MIN_SEPARATION = 1.25
MIN_PAIRS = 20  # a class needs this many pairs of each kind in the fit


def class_rows(same: dict[str, list[float]], turned: dict[str, list[float]]) -> dict:
    """Per class, from its gaps of the same instance and of turned ones: both spreads,
    their separation, and whether the matching uses the class (separation at least
    :data:`MIN_SEPARATION`, with :data:`MIN_PAIRS` gaps of each kind)."""
    rows: dict[str, dict] = {}
    for name in sorted(same.keys() | turned.keys()):
        s, t = np.array(same.get(name, [])), np.array(turned.get(name, []))
        row: dict = {"pairs": [len(s), len(t)], "used": False}
        if len(s) >= MIN_PAIRS and len(t) >= MIN_PAIRS:
            c = ClassHeading(_robust(s), _robust(t))
            row.update(
                same=[round(v, 5) for v in c.same],
                turned=[round(v, 5) for v in c.turned],
                separation=round(c.separation, 3),
                used=c.separation >= MIN_SEPARATION,
            )
        rows[name] = row
    return rows


def _robust(x: np.ndarray) -> tuple[float, float]:
    """Median and a spread from the median absolute deviation (a normal's sigma), at
    least 0.001: a class whose gaps all coincide still has a spread above 0."""
    med = float(np.median(x))
    return med, float(1.4826 * np.median(np.abs(x - med)) + 1e-3)


def _turned(yaw_a: float, yaw_b: float) -> bool:
    return abs((yaw_a - yaw_b + 180.0) % 360.0 - 180.0) >= TURNED_DEG


def fit_headings(perceiver: Perceiver, ds: Dataset, limit: int | None = None) -> dict:
    """The sidecar's ``headings`` entry from the rendered pairs of ``ds`` (their labels
    give each instance's yaw): per class, the gap of the same instance in both images and
    of two instances :data:`TURNED_DEG` or more apart, read from the product's own
    detections (``Perceiver.detect`` and :func:`signatures`, square boxes by their lean)."""
    if limit is not None and limit < 1:
        raise ValueError(f"limit must be at least 1 pair, got {limit}")
    t0 = time.perf_counter()
    same: dict[str, list[float]] = defaultdict(list)
    turned: dict[str, list[float]] = defaultdict(list)
    n = len(ds) if limit is None else min(limit, len(ds))
    for k in range(n):
        rec = ds.pair(k)
        images = (read_image(rec.initial.image), read_image(rec.target.image))
        dets = perceiver.detect([compensated(i, exposure_shares(i)) for i in images])
        cams = (rec.initial.camera, rec.target.camera)
        sigs = [
            signatures(img, d, c, perceiver.class_heights) for img, d, c in zip(images, dets, cams)
        ]
        names = [label_instances(d, lab) for d, lab in zip(dets, (rec.initial, rec.target))]
        yaw = [{o.instance: o.yaw_deg for o in lab.objects} for lab in (rec.initial, rec.target)]
        cls_of = {o.instance: o.cls for o in rec.initial.objects}
        for i, a in enumerate(names[0]):
            for j, b in enumerate(names[1]):
                if a is None or b is None or cls_of.get(a) != cls_of.get(b):
                    continue
                da, db = dets[0][i], dets[1][j]
                sa, sb = sigs[0][i], sigs[1][j]
                # as the matching reads it: both read as the labelled class, lying the
                # same way, each with a signature (a square box without a dark part has none)
                if da.cls != cls_of[a] or db.cls != cls_of[a]:
                    continue
                if lie(db.box_full) != lie(da.box_full) or sa is None or sb is None:
                    continue
                g = gap(sa, sb)
                if a == b:
                    same[cls_of[a]].append(g)
                elif _turned(yaw[0][a], yaw[1][b]):
                    turned[cls_of[a]].append(g)
    return {
        "classes": class_rows(same, turned),
        "min_separation": MIN_SEPARATION,
        "data": {
            "path": str(Path(ds.root)),
            "seed": ds.info.seed,
            "count": ds.info.count,
            "jitter": ds.info.jitter,
            "pairs": n,
        },
        "seconds": round(time.perf_counter() - t0, 1),
    }


def fit_shortfall(fit: dict, classes: list[str]) -> str | None:
    """Why a :func:`fit_headings` result is too thin to write, or None: at least one
    class must have had :data:`MIN_PAIRS` pairs of each kind to be fitted."""
    rows = fit.get("classes", {})
    if any("separation" in r for r in rows.values()):
        return None
    seen = ", ".join(f"{c} {r['pairs'][0]}/{r['pairs'][1]}" for c, r in rows.items()) or "none"
    pairs = fit.get("data", {}).get("pairs", "?")
    return (
        f"no class had {MIN_PAIRS} same and {MIN_PAIRS} turned pairs to fit the heading "
        f"({pairs} pairs used; same/turned per class: {seen})"
    )
