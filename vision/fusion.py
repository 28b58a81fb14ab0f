"""How much to trust each of an object's two position readings, per class.

Perception reads an object's table position twice: from the pixel its detector points
at (its top centre, at its own height) and from its full box (the position whose
projected 3-D box fits the box best). Which is better depends on the shape: a pear's
top leans to one side, a cup's outline is blurred by its lip. On data that was not
used for training (a validation seed), the weight ``w`` of the point reading that
minimises the squared error of ``w * point + (1 - w) * box`` is found per class in
closed form and written to the weights' sidecar (``position_fusion``), with the data
it came from.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace

import numpy as np

from vision.data import Dataset
from vision.evaluate import _pair_views
from vision.geometry import position_from_box
from vision.pipeline import Perceiver
from vision.preprocess import read_image

OUTLIER_M = 0.03  # readings further off than this are misdetections, not noise
MIN_READINGS = 10  # a class's point weight from fewer readings is noise, not a fit


def fit_fusion(perceiver: Perceiver, ds: Dataset, limit: int | None = None) -> dict:
    """Per-class point weights (0..1) and the errors before and after, from ``ds``."""
    side = dict(perceiver.p.sidecar)
    side["position_fusion"] = {"weights": {c: 1.0 for c in perceiver.p.classes}}
    # the raw point readings: no blend and no outline (vision.refine places containers
    # after the blend, so the blend is fitted without it)
    point_only = Perceiver(
        replace(perceiver.p, sidecar=side),
        perceiver.cat,
        replace(perceiver.settings, refine=False),
    )
    readings: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = defaultdict(list)
    n = len(ds) if limit is None else min(limit, len(ds))
    for k in range(n):
        rec = ds.pair(k)
        ps = point_only.perceive(
            read_image(rec.initial.image),
            read_image(rec.target.image),
            rec.initial.camera,
            rec.target.camera,
        )
        for view in ("initial", "target"):
            lab = rec.view(view)
            for p_i, t_i in _pair_views(ps, lab, view).items():
                o, t = ps.objects[p_i], lab.objects[t_i]
                if o.cls != t.cls:
                    continue
                v = o.view(view)
                h = perceiver.cat.get(o.cls).height
                point = np.array(v.xy)
                box = position_from_box(lab.camera, v.box_full, o.size, v.top_z - h, v.top_z, point)
                truth = np.array(t.table_xy)
                if max(np.hypot(*(point - truth)), np.hypot(*(box - truth))) < OUTLIER_M:
                    readings[o.cls].append((point, box, truth))
    weights: dict[str, float] = {}
    errors: dict[str, dict[str, float]] = {}
    for cls, rows in sorted(readings.items()):
        P, B, T = (np.array([r[i] for r in rows]) for i in range(3))
        w = _fit_weight(P, B, T)
        weights[cls] = round(w, 3)
        fused = w * P + (1 - w) * B
        errors[cls] = {
            "n": len(rows),
            "point_cm_median": round(float(np.median(np.hypot(*(P - T).T))) * 100, 3),
            "box_cm_median": round(float(np.median(np.hypot(*(B - T).T))) * 100, 3),
            "fused_cm_median": round(float(np.median(np.hypot(*(fused - T).T))) * 100, 3),
        }
    return {
        "weights": weights,
        "data": {"path": str(ds.root), "seed": ds.info.seed, "pairs": n},
        "errors": errors,
    }


def _fit_weight(P: np.ndarray, B: np.ndarray, T: np.ndarray) -> float:
    """argmin_w sum |w P + (1 - w) B - T|^2 in [0, 1] (0.5 when the readings agree)."""
    den = float(np.sum((P - B) ** 2))
    if den <= 0:
        return 0.5
    return float(np.clip(np.sum((B - T) * (B - P)) / den, 0.0, 1.0))


def fit_shortfall(fit: dict, classes: list[str]) -> str | None:
    """Why a :func:`fit_fusion` result is too thin to write, or None: every class of the
    weights needs :data:`MIN_READINGS` readings (a class left out would fall back to the
    default weight, silently dropping the one recorded)."""
    n = {cls: int(e.get("n", 0)) for cls, e in fit.get("errors", {}).items()}
    thin = [f"{c} ({n.get(c, 0)})" for c in classes if n.get(c, 0) < MIN_READINGS]
    if not thin:
        return None
    pairs = fit.get("data", {}).get("pairs", "?")
    return (
        f"too few position readings to fit (need {MIN_READINGS} per class, {pairs} pairs "
        f"used): {', '.join(thin)}"
    )
