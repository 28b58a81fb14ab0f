"""Consensus across the two images, and instance matching (Hungarian).

Both images show the same objects (only their places differ), so the two detection
lists must be reconciled into one set:

- every detection of the initial image is paired with at most one of the target
  image by one assignment (``scipy.optimize.linear_sum_assignment``) whose cost is
  infinite between classes that the detector never confused (so, in effect, one
  assignment per group of confusable classes), and otherwise the class disagreement
  (``-log`` of the chance that both detections are of one class), the colour distance
  (chroma over lightness, both relative to the table), the lightness relative to the
  other instances of the class in the same image (the light shifts them alike), as in
  the paper the distance
  between the box centres on the table, a penalty for pairing a long box with one
  turned a quarter from it (the robot never turns an object), and, for the classes
  whose heading shows, one for pairing two that point different ways
  (:mod:`vision.heading`);
- a paired object exists when the mean of its two detection scores passes the
  threshold (a shared vote: a faint detection in one image is confirmed by a clear one
  in the other), and takes the class with the highest summed score of both images;
- a detection left without a partner is dropped (a duplicate, a false detection, or an
  object the other image does not show) and reported, so both images yield one set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from vision.appearance import class_relative, colour_distance, relative_lightness_distance
from vision.decode import Detection
from vision.heading import lie

INCOMPATIBLE = 1e6
KEEP = 0.3  # mean score of a pair's two detections for it to be an object (Settings.keep)
UNMATCHED_COST = 12.0
COLOUR_CAP = 8.0  # nats: below UNMATCHED_COST, so one class's last two always pair
COLOUR_WEIGHT = 1.0  # the colour distance is already in nats (vision.appearance)
DISTANCE_WEIGHT = 0.5  # per metre between box centres on the table
CLASS_EPS = 1e-3
# The heatmap peaks are flatter than the classes are uncertain: a spoon the detector reads
# right scores spoon 0.63 and fork 0.36. Normalised as they are, the class term was too
# weak against the distance: a fork and a spoon that trade bases between the images were
# paired each with the other, staying put (pipeline task 28, 10 objects, seed 12). Scores
# raised to this power before normalising: on the validation seeds 5, 7 and 8, powers 3 to
# 8 gave the same figures, better than 1 and 2 (seed 8: scene accuracy 0.70 -> 0.717).
CLASS_SHARPNESS = 3.0
# A robot without a wrist never turns an object, so an object lies the same way in both
# images: two long boxes (vision.heading.lie), one across and one along the image, are
# not one object
TURNED_COST = 6.0  # nats for pairing a long box with one turned a quarter from it
ACROSS_CLASS_COST = -math.log(0.2)  # across groups, the classes must agree this well


@dataclass(frozen=True)
class MatchedObject:
    """One object both images agree on: indices into each image's detections, the
    voted class, its scores (mean of both images, normalised), the existence score and
    how sure the match is (the assignment's margin, as a probability)."""

    initial: int
    target: int
    cls: str
    class_scores: dict[str, float]
    score: float
    match_confidence: float


@dataclass(frozen=True)
class Consensus:
    objects: tuple[MatchedObject, ...]
    dropped_initial: tuple[int, ...]
    dropped_target: tuple[int, ...]


def class_cost(a: Detection, b: Detection) -> float:
    """``-log`` of the chance that two detections are of one class (infinite when no
    class has a score in both), on the sharpened class scores (:data:`CLASS_SHARPNESS`)."""
    pa, pb = a.probabilities(CLASS_SHARPNESS), b.probabilities(CLASS_SHARPNESS)
    common = sum(pa[c] * pb[c] for c in pa.keys() & pb.keys())
    if common <= 0:
        return INCOMPATIBLE
    return -math.log(common + CLASS_EPS)


def cost_matrix(
    dets_a: list[Detection],
    dets_b: list[Detection],
    colour_a: np.ndarray | None = None,
    colour_b: np.ndarray | None = None,
    xy_a: np.ndarray | None = None,
    xy_b: np.ndarray | None = None,
    keep: float = KEEP,
    heading: np.ndarray | None = None,
) -> np.ndarray:
    """Pairing costs ``(len(a), len(b))``; colours, table positions and the heading
    costs (:meth:`vision.heading.HeadingModel.costs`) are optional. ``keep``: the score a
    detection needs to count among its class's instances for the relative lightness (the
    threshold it needs to become an object)."""
    cost = np.array([[class_cost(a, b) for b in dets_b] for a in dets_a], float).reshape(
        len(dets_a), len(dets_b)
    )
    if colour_a is not None and colour_b is not None and len(dets_a) and len(dets_b):
        # colour sorts instances of a class but never vetoes a pair on its own (a base's
        # colour may be half hidden by what stands on it in one image only)
        cost = cost + np.minimum(COLOUR_WEIGHT * colour_distance(colour_a, colour_b), COLOUR_CAP)
        rel_a, rel_b = (
            class_relative(colour_a, dets_a, keep),
            class_relative(colour_b, dets_b, keep),
        )
        cost = cost + np.minimum(relative_lightness_distance(rel_a, rel_b), COLOUR_CAP)
    if xy_a is not None and xy_b is not None and len(dets_a) and len(dets_b):
        cost = cost + DISTANCE_WEIGHT * np.linalg.norm(xy_a[:, None] - xy_b[None], axis=2)
    if len(dets_a) and len(dets_b):
        la, lb = _lie(dets_a), _lie(dets_b)
        cost = cost + TURNED_COST * ((la[:, None] * lb[None, :]) < 0)
    if heading is not None and len(dets_a) and len(dets_b):
        cost = cost + heading
    return cost


def _lie(dets: list[Detection]) -> np.ndarray:
    """:func:`vision.heading.lie` of each full box, as floats."""
    return np.array([lie(d.box_full) for d in dets], float)


def reconcile(
    dets_a: list[Detection],
    dets_b: list[Detection],
    cost: np.ndarray,
    threshold: float = KEEP,
) -> Consensus:
    """Pair the detections of the two images and keep the objects both agree on."""
    na, nb = len(dets_a), len(dets_b)
    big = np.full((na + nb, nb + na), 0.0)
    big[:na, :nb] = cost
    big[:na, nb:] = INCOMPATIBLE
    big[na:, :nb] = INCOMPATIBLE
    # leaving a detection without a partner costs in proportion to its score: a faint
    # peak is readily dropped, a clear one only when nothing in the other image fits
    big[np.arange(na), nb + np.arange(na)] = [UNMATCHED_COST * d.score for d in dets_a]
    big[na + np.arange(nb), np.arange(nb)] = [UNMATCHED_COST * d.score for d in dets_b]
    rows, cols = linear_sum_assignment(big)
    objects: list[MatchedObject] = []
    used_a, used_b = set(), set()
    for r, c in zip(rows, cols):
        if r >= na or c >= nb or cost[r, c] >= UNMATCHED_COST:
            continue
        a, b = dets_a[r], dets_b[c]
        score = (a.score + b.score) / 2
        if score < threshold:
            continue
        votes: dict[str, float] = {}
        for d in (a, b):
            for k, v in d.class_scores.items():
                votes[k] = votes.get(k, 0.0) + v / 2
        cls = max(votes, key=votes.__getitem__)
        total = sum(votes.values()) or 1.0
        objects.append(
            MatchedObject(
                r,
                c,
                cls,
                {k: v / total for k, v in votes.items()},
                score,
                _margin(cost, r, c),
            )
        )
        used_a.add(r)
        used_b.add(c)
    left_a = [i for i in range(na) if i not in used_a and dets_a[i].score >= threshold / 2]
    left_b = [j for j in range(nb) if j not in used_b and dets_b[j].score >= threshold / 2]
    for r, c in _across_groups(dets_a, dets_b, cost, left_a, left_b):
        a, b = dets_a[r], dets_b[c]
        score = (a.score + b.score) / 2
        if score < threshold:
            continue
        votes: dict[str, float] = {}
        for d in (a, b):
            for k, v in (d.other_scores | d.class_scores).items():
                votes[k] = votes.get(k, 0.0) + v / 2
        cls = max(votes, key=votes.__getitem__)
        total = sum(votes.values()) or 1.0
        objects.append(
            MatchedObject(r, c, cls, {k: v / total for k, v in votes.items()}, score, 0.5)
        )
        used_a.add(r)
        used_b.add(c)
    return Consensus(
        tuple(objects),
        tuple(i for i in range(na) if i not in used_a),
        tuple(j for j in range(nb) if j not in used_b),
    )


def _across_groups(dets_a, dets_b, cost, left_a, left_b) -> list[tuple[int, int]]:
    """Second chance for detections left without a partner: the two images may disagree
    about the group (a box read as a bowl in one of them). Pair them on the classes of
    all groups (each detection's heat for every class at its cell) plus the colour and
    distance part of the first pass, with the same threshold for leaving one alone."""
    if not left_a or not left_b:
        return []
    sub = np.zeros((len(left_a), len(left_b)))
    for i, r in enumerate(left_a):
        for j, c in enumerate(left_b):
            a, b = dets_a[r], dets_b[c]
            extra = cost[r, c] - class_cost(a, b)  # the colour and distance part
            cls_cost = _full_class_cost(a, b)
            sub[i, j] = (cls_cost if cls_cost < ACROSS_CLASS_COST else INCOMPATIBLE) + max(
                0.0, extra
            )
    rows, cols = linear_sum_assignment(sub)
    return [(left_a[i], left_b[j]) for i, j in zip(rows, cols) if sub[i, j] < UNMATCHED_COST]


def _full_class_cost(a: Detection, b: Detection) -> float:
    pa, pb = a.other_scores | a.class_scores, b.other_scores | b.class_scores
    ta, tb = sum(pa.values()) or 1.0, sum(pb.values()) or 1.0
    common = sum(pa[c] / ta * pb[c] / tb for c in pa.keys() & pb.keys())
    return -math.log(common + CLASS_EPS) if common > 0 else INCOMPATIBLE


def _margin(cost: np.ndarray, r: int, c: int) -> float:
    """How much more likely the chosen partner is than any other, both ways, as a
    probability (softmax over the row and over the column; the lower of the two)."""
    row = np.exp(-(cost[r] - cost[r, c]))
    col = np.exp(-(cost[:, c] - cost[r, c]))
    return float(min(1.0 / row.sum(), 1.0 / col.sum()))
