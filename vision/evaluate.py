"""Measuring perception against the renderer's truth (``dbrp vision eval``).

Per image, perceived objects are paired with true ones by one assignment on box
overlap (visible boxes; IoU at least 0.5, class-blind), and every figure is counted
from that pairing:

- object F1: a perceived object is a true positive when paired with a visible true
  object of its class (objects the renderer shows no pixel of are left out of F1);
- class accuracy: share of paired objects with the right class;
- position error: distance between an object's own perceived footprint centre and
  the true one (cm), over paired objects;
- relation accuracy: share of all pairs of true objects, per image, whose relation
  (a on b, b on a, none) is perceived right (a pair with an undetected member is wrong);
- matching accuracy: share of true instances whose perceived object in the initial
  image is the same perceived object in the target image; where two instances look
  identical either counts, and such cases are counted. Two instances of a class look
  identical when their true colours differ by less than one instance's own colour
  differs between the two images of a pair (``LOOKALIKE``, measured on validation
  data); the strict figure, where only exactly equal colours count either way, is
  reported beside it;
- scene accuracy: share of pairs perceived exactly: the same objects and classes,
  every match and relation right, every table-level position within 1 cm; every pair
  that is not is tallied by cause (:data:`CAUSES`) and class, for the report's table;
- seconds per pair: the pipeline's own time (image files already read).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment

from planning.catalogue import default_catalogue
from vision.appearance import colour_distance, descriptors
from vision.data import Dataset, ImageLabels, PairRecord
from vision.decode import Detection, box_iou
from vision.perceived import PerceivedScene
from vision.pipeline import Perceiver
from vision.preprocess import read_image

IOU = 0.5
POSITION_TOLERANCE = 0.01  # m, for scene accuracy
IDENTICAL = 0.3  # measured colour costs below this (vision.appearance) look identical
# Labelled colours closer than this (vision.appearance.colour_distance on log RGB, nats)
# look identical: the median distance between one and the same instance's descriptors in
# the two images of a pair is 0.63 on the validation data (seed 5, 60 pairs, true boxes;
# tools/colour_spread.py), i.e. the camera does not resolve a smaller difference.
LOOKALIKE = 0.6
JSON_KEYS = (
    "object_f1",
    "class_accuracy",
    "position_error_cm_median",
    "position_error_cm_p95",
    "relation_accuracy",
    "matching_accuracy",
    "scene_accuracy",
    "seconds_per_pair",
    "pairs",
)


@dataclass
class Counts:
    tp: int = 0
    fp: int = 0
    fn: int = 0
    paired: int = 0
    class_right: int = 0
    rel_pairs: int = 0
    rel_right: int = 0
    edges_true: int = 0
    edges_pred: int = 0
    edges_right: int = 0
    instances: int = 0
    matched_right: int = 0
    identical: int = 0
    matched_right_strict: int = 0
    identical_strict: int = 0
    hidden: int = 0
    scenes_right: int = 0
    errors_m: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    stage_seconds: dict[str, list[float]] = field(default_factory=dict)
    confusion: dict[tuple[str, str], int] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    # why pairs failed, over all pairs: (cause, class) -> objects, cause -> pairs
    causes: dict[tuple[str, str], int] = field(default_factory=dict)
    failed_by: dict[str, int] = field(default_factory=dict)


# what can make a pair not exact, in the order the report lists them, with what is
# counted for each; an object not found in one image is a miss (or, what was found
# instead, a phantom) only, not also a wrong match or a wrong relation
CAUSES: dict[str, str] = {
    "missed": "a true object not found (objects per image, by true class)",
    "phantom": "an object found where there is none (per image, by the class read)",
    "class": "an object of the wrong class (per image, by true class)",
    "position": "a table-level object more than 1 cm off (per image, by true class)",
    "relation": "two found objects stacked wrongly (pairs per image, by their classes)",
    "match": "an instance matched to another found one (per instance, by class)",
}


def _assign(iou: np.ndarray) -> dict[int, int]:
    """Row -> column of one assignment that maximises the overlap, pairs of at least
    :data:`IOU` only."""
    rows, cols = linear_sum_assignment(-iou)
    return {int(r): int(c) for r, c in zip(rows, cols) if iou[r, c] >= IOU}


def _pair_views(ps: PerceivedScene, lab: ImageLabels, view: str) -> dict[int, int]:
    """Perceived object index -> true object index (IoU >= 0.5, one assignment)."""
    if not ps.objects or not lab.objects:
        return {}
    iou = np.zeros((len(ps.objects), len(lab.objects)))
    for i, o in enumerate(ps.objects):
        v = o.view(view)
        for j, t in enumerate(lab.objects):
            iou[i, j] = (
                box_iou(v.box, t.box_visible)
                if t.box_visible is not None
                else box_iou(v.box_full, t.box_full)
            )
    return _assign(iou)


def label_instances(dets: list[Detection], labels: ImageLabels) -> list[str | None]:
    """The labelled instance of each raw detection (visible boxes, IoU >= 0.5, one
    assignment; labels with no visible pixel take none), None for a detection of
    nothing: the heading fit and ``tools/matching_sweep.py`` name detections by it."""
    out: list[str | None] = [None] * len(dets)
    seen = [(o.instance, o.box_visible) for o in labels.objects if o.box_visible is not None]
    if not dets or not seen:
        return out
    iou = np.array([[box_iou(d.box_visible, box) for _, box in seen] for d in dets])
    for r, c in _assign(iou).items():
        out[r] = seen[c][0]
    return out


def _twins(rec: PairRecord, strict: bool = False) -> dict[str, set[str]]:
    """Instances that look identical to another of their class: labelled colours closer
    than ``LOOKALIKE`` (``strict``: the same colour), else measured descriptors closer
    than ``IDENTICAL`` (data without colour labels)."""
    objs = rec.initial.objects
    if all(o.colour is not None for o in objs):
        if strict:
            colour = {o.instance: np.array(o.colour, float) for o in objs}
            same, measured = 0.5, False
        else:
            colour = {o.instance: _log_rgb(o.colour) for o in objs if o.colour is not None}
            same, measured = LOOKALIKE, True
    else:
        img = read_image(rec.initial.image)
        vis = [o for o in objs if o.box_visible is not None]
        fake = [
            Detection(o.cls, 1.0, {o.cls: 1.0}, o.top_px, o.box_full, o.box_visible)  # type: ignore[arg-type]
            for o in vis
        ]
        d = descriptors(img, fake, default_catalogue().can_stack)
        colour = {o.instance: d[k] for k, o in enumerate(vis)}
        same, measured = IDENTICAL, True
    out: dict[str, set[str]] = {o.instance: set() for o in objs}
    for a in objs:
        for b in objs:
            if a is b or a.cls != b.cls or a.instance not in colour or b.instance not in colour:
                continue
            if _colour_gap(colour[a.instance], colour[b.instance], measured) < same:
                out[a.instance].add(b.instance)
    return out


def _log_rgb(colour: tuple[int, int, int]) -> np.ndarray:
    """A labelled colour (0-255 channels) in the descriptors' log units."""
    return np.log(np.array(colour, float) + 1.0)


def look_alike(a: tuple[int, int, int], b: tuple[int, int, int]) -> bool:
    """Whether two labelled colours are closer than the camera resolves (``LOOKALIKE``)."""
    return _colour_gap(_log_rgb(a), _log_rgb(b), True) < LOOKALIKE


def _colour_gap(a: np.ndarray, b: np.ndarray, measured: bool) -> float:
    if measured:
        return float(colour_distance(a[None], b[None])[0, 0])
    return float(np.abs(a - b).max())


def _relation(on_a: str | None, on_b: str | None, a: str, b: str) -> int:
    return 0 if on_a == b else 1 if on_b == a else 2


def score_pair(ps: PerceivedScene, rec: PairRecord, classes: list[str], c: Counts) -> bool:
    """Add one pair's counts; True when the whole scene was perceived right."""
    ok = True
    why: list[str] = []
    kinds: set[str] = set()

    def fail(kind: str, cls: str, text: str) -> None:
        why.append(text)
        kinds.add(kind)
        c.causes[(kind, cls)] = c.causes.get((kind, cls), 0) + 1

    pairing = {}
    for view in ("initial", "target"):
        lab = rec.view(view)
        pv = _pair_views(ps, lab, view)
        pairing[view] = pv
        inv = {t: p for p, t in pv.items()}
        true_objs = lab.objects
        c.hidden += sum(1 for t in true_objs if t.box_visible is None)
        for p_i, o in enumerate(ps.objects):
            t_i = pv.get(p_i)
            if t_i is None:
                c.fp += 1
                c.confusion[("background", o.cls)] = c.confusion.get(("background", o.cls), 0) + 1
                ok = False
                fail("phantom", o.cls, f"{view}: {o.id} matches no true object")
                continue
            t = true_objs[t_i]
            c.paired += 1
            c.class_right += int(o.cls == t.cls)
            if t.box_visible is not None:
                if o.cls == t.cls:
                    c.tp += 1
                else:
                    c.fp += 1
                    c.fn += 1
                c.confusion[(t.cls, o.cls)] = c.confusion.get((t.cls, o.cls), 0) + 1
            if o.cls != t.cls:
                ok = False
                fail("class", t.cls, f"{view}: {t.instance} seen as {o.cls}")
            v = o.view(view)
            err = float(np.hypot(v.xy[0] - t.table_xy[0], v.xy[1] - t.table_xy[1]))
            c.errors_m.append(err)
            if t.on is None and err > POSITION_TOLERANCE:
                ok = False
                fail("position", t.cls, f"{view}: {t.instance} {100 * err:.1f} cm off")
        for t_i, t in enumerate(true_objs):
            if t_i not in inv:
                if t.box_visible is not None:
                    c.fn += 1
                    c.confusion[(t.cls, "missed")] = c.confusion.get((t.cls, "missed"), 0) + 1
                ok = False
                fail("missed", t.cls, f"{view}: {t.instance} missed")
        # relations over all pairs of true objects
        pred_on = {}
        for t_i in range(len(true_objs)):
            p_i = inv.get(t_i)
            if p_i is None:
                continue
            base = ps.objects[p_i].view(view).on
            base_p = next((k for k, o in enumerate(ps.objects) if o.id == base), None)
            pred_on[t_i] = pv.get(base_p) if base_p is not None else None
        index = {t.instance: k for k, t in enumerate(true_objs)}
        true_on = {k: (index[t.on] if t.on is not None else None) for k, t in enumerate(true_objs)}
        for a in range(len(true_objs)):
            for b in range(a + 1, len(true_objs)):
                c.rel_pairs += 1
                truth = 0 if true_on[a] == b else 1 if true_on[b] == a else 2
                if a in pred_on and b in pred_on:
                    got = 0 if pred_on[a] == b else 1 if pred_on[b] == a else 2
                    if got == truth:
                        c.rel_right += 1
                        continue
                if truth != 2 or (a in pred_on and b in pred_on):
                    ok = False
                    text = f"{view}: relation {true_objs[a].instance}/{true_objs[b].instance}"
                    if a in pred_on and b in pred_on:
                        fail(
                            "relation", "/".join(sorted((true_objs[a].cls, true_objs[b].cls))), text
                        )
                    else:  # one of the two was not found: the miss is the cause
                        why.append(text)
        c.edges_true += sum(1 for v in true_on.values() if v is not None)
        c.edges_pred += sum(1 for o in ps.objects if o.view(view).on is not None)
        c.edges_right += sum(1 for k, v in pred_on.items() if v is not None and v == true_on[k])
    # matching
    twins = _twins(rec)
    exact = _twins(rec, strict=True)
    c.identical += sum(1 for v in twins.values() if v)
    c.identical_strict += sum(1 for v in exact.values() if v)
    t_of_init = {p: rec.initial.objects[t].instance for p, t in pairing["initial"].items()}
    t_of_targ = {p: rec.target.objects[t].instance for p, t in pairing["target"].items()}
    by_inst = {inst: p for p, inst in t_of_init.items()}
    for o in rec.initial.objects:
        c.instances += 1
        p = by_inst.get(o.instance)
        got = t_of_targ.get(p) if p is not None else None
        if got is not None and (got == o.instance or got in exact[o.instance]):
            c.matched_right_strict += 1
        if got is not None and (got == o.instance or got in twins[o.instance]):
            c.matched_right += 1
        elif got is None:  # not found in one image: counted as missed (or phantom) there
            ok = False
            why.append(f"match: {o.instance} -> None")
        else:
            ok = False
            fail("match", o.cls, f"match: {o.instance} -> {got}")
    if len(ps.objects) != len(rec.initial.objects):
        ok = False  # never alone: an unpaired object is a miss or a phantom above
    for kind in kinds:
        c.failed_by[kind] = c.failed_by.get(kind, 0) + 1
    if ok:
        c.scenes_right += 1
    elif len(c.failures) < 40:
        c.failures.append(f"{rec.name}: " + "; ".join(dict.fromkeys(why))[:300])
    return ok


def evaluate(
    perceiver: Perceiver,
    ds: Dataset,
    limit: int | None = None,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Every figure of the module docstring over the data set's pairs."""
    c = Counts()
    n = len(ds) if limit is None else min(limit, len(ds))
    t0 = time.perf_counter()
    for k in range(n):
        rec = ds.pair(k)
        imgs = [read_image(rec.initial.image), read_image(rec.target.image)]
        ps = perceiver.perceive(imgs[0], imgs[1], rec.initial.camera, rec.target.camera)
        c.seconds.append(ps.timings["total"])
        for st, v in ps.timings.items():
            c.stage_seconds.setdefault(st, []).append(v)
        score_pair(ps, rec, perceiver.p.classes, c)
        if log and (k + 1) % 50 == 0:
            log(f"  {k + 1}/{n} pairs ({time.perf_counter() - t0:.0f} s)")
    return summarise(c, n, perceiver.p.classes)


def summarise(c: Counts, n: int, classes: list[str]) -> dict:
    prec = c.tp / max(1, c.tp + c.fp)
    rec = c.tp / max(1, c.tp + c.fn)
    f1 = 2 * prec * rec / max(1e-12, prec + rec)
    err_cm = np.array(c.errors_m) * 100
    out = {
        "object_f1": round(f1, 5),
        "class_accuracy": round(c.class_right / max(1, c.paired), 5),
        # null, not NaN, when no object was paired: NaN is not valid JSON
        "position_error_cm_median": round(float(np.median(err_cm)), 4) if len(err_cm) else None,
        "position_error_cm_p95": round(float(np.percentile(err_cm, 95)), 4)
        if len(err_cm)
        else None,
        "relation_accuracy": round(c.rel_right / max(1, c.rel_pairs), 5),
        "matching_accuracy": round(c.matched_right / max(1, c.instances), 5),
        "scene_accuracy": round(c.scenes_right / max(1, n), 5),
        "seconds_per_pair": round(float(np.mean(c.seconds)) if c.seconds else 0.0, 4),
        "pairs": n,
        "details": {
            "precision": round(prec, 5),
            "recall": round(rec, 5),
            "true_positives": c.tp,
            "false_positives": c.fp,
            "false_negatives": c.fn,
            "hidden_objects": c.hidden,
            "relation_pairs": c.rel_pairs,
            "stack_edges_true": c.edges_true,
            "stack_edges_perceived": c.edges_pred,
            "stack_edges_right": c.edges_right,
            "instances": c.instances,
            "identical_looking_instances": c.identical,
            "matching_accuracy_strict": round(c.matched_right_strict / max(1, c.instances), 5),
            "identical_colour_instances": c.identical_strict,
            "scenes_right": c.scenes_right,
            "seconds_per_pair_p95": round(float(np.percentile(c.seconds, 95)), 4)
            if c.seconds
            else 0.0,
            "stage_seconds_mean": {
                k: round(float(np.mean(v)), 4) for k, v in c.stage_seconds.items()
            },
            "failures": c.failures,
            "failure_causes": {
                "pairs": {k: c.failed_by[k] for k in CAUSES if k in c.failed_by},
                "objects": [[k, cls, count] for (k, cls), count in sorted(c.causes.items())],
            },
            "threads": torch.get_num_threads(),
        },
        "confusion": {
            "classes": classes,
            "counts": [[t, p, k] for (t, p), k in sorted(c.confusion.items())],
        },
    }
    return out


def json_figures(result: dict) -> dict:
    """The one-line ``--json`` object."""
    return {k: result[k] for k in JSON_KEYS}
