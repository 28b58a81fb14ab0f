"""Consensus and matching on constructed detections: duplicates, count mismatches,
confusable classes, and colour deciding between instances of one class."""

from __future__ import annotations

import numpy as np
import torch

from planning.catalogue import default_catalogue
from vision.consensus import cost_matrix, reconcile
from vision.decode import Detection, decode, suppress_cross_group
from vision.detector import REG_CHANNELS, STRIDE
from vision.preprocess import plan_resize
from vision.weights import catalogue_layout


def det(cls: str, score: float, at: tuple[float, float], half: float = 10.0, **other) -> Detection:
    scores = {cls: score, **other}
    box = (at[0] - half, at[1] - half, at[0] + half, at[1] + half)
    return Detection(cls, score, scores, at, box, box)


def test_cross_group_duplicate_is_one_object() -> None:
    a = det("apple", 0.9, (50, 50))
    b = det("paper-cup", 0.4, (51, 50))
    kept = suppress_cross_group([a, b], 0.7)
    assert len(kept) == 1 and kept[0].cls == "apple"
    assert set(kept[0].class_scores) == {"apple"} and set(kept[0].other_scores) == {"paper-cup"}
    # a stack (a small object on a large one) is two objects
    big = det("basket", 0.9, (50, 50), half=40)
    assert len(suppress_cross_group([a, big], 0.7)) == 2


def test_decode_merges_confusable_classes_and_reads_the_group_map() -> None:
    classes, groups, class_groups = catalogue_layout(default_catalogue())
    gidx = [groups.index(g) for g in class_groups]
    rs = plan_resize(64, 64, 64)
    heat = torch.full((12, 16, 16), -9.0)
    mug, bowl = classes.index("mug"), classes.index("bowl")
    heat[bowl, 5, 7] = 3.0  # a bowl ...
    heat[mug, 5, 7] = 0.0  # ... the mug channel half agrees at the same cell
    heat[mug, 5, 8] = -0.5  # and a weaker neighbouring mug peak (one object, not two)
    reg = torch.zeros((4, REG_CHANNELS, 16, 16))
    g = gidx[bowl]
    reg[g, :, 5, 7] = torch.tensor([0.5, 0.25, 2, 2, 2, 2, 1, 1, 1, 1])
    dets = decode(heat, reg, rs, classes, gidx, threshold=0.1)
    assert len(dets) == 1
    d = dets[0]
    assert d.cls == "bowl" and abs(d.class_scores["mug"] - 0.5) < 1e-6
    assert np.allclose(d.point, ((7 + 0.5) * STRIDE, (5 + 0.25) * STRIDE))
    assert np.allclose(d.box_full, (d.point[0] - 8, d.point[1] - 8, d.point[0] + 8, d.point[1] + 8))


def test_count_mismatch_drops_the_unpartnered_detection() -> None:
    a = [det("bowl", 0.95, (50, 50)), det("fork", 0.9, (100, 40)), det("mug", 0.6, (10, 10))]
    b = [det("fork", 0.92, (30, 70)), det("bowl", 0.9, (80, 80))]
    cons = reconcile(a, b, cost_matrix(a, b))
    got = sorted((m.cls, m.initial, m.target) for m in cons.objects)
    assert got == [("bowl", 0, 1), ("fork", 1, 0)]
    assert cons.dropped_initial == (2,) and cons.dropped_target == ()


def test_faint_detection_is_confirmed_by_the_other_image() -> None:
    a = [det("knife", 0.12, (50, 50))]
    b = [det("knife", 0.9, (60, 50))]
    cons = reconcile(a, b, cost_matrix(a, b), threshold=0.3)
    assert len(cons.objects) == 1
    # two faint ones are not an object
    b = [det("knife", 0.15, (60, 50))]
    assert reconcile(a, b, cost_matrix(a, b), threshold=0.3).objects == ()


def test_confusable_classes_share_a_vote() -> None:
    a = [det("apple", 0.8, (50, 50), pear=0.2)]
    b = [det("pear", 0.55, (70, 50), apple=0.45)]
    cons = reconcile(a, b, cost_matrix(a, b))
    assert len(cons.objects) == 1
    m = cons.objects[0]
    assert m.cls == "apple" and abs(sum(m.class_scores.values()) - 1) < 1e-9
    # classes never confused with each other are never paired
    c = [det("basket", 0.9, (70, 50))]
    assert reconcile(a, c, cost_matrix(a, c)).objects == ()


def test_colour_decides_between_instances_of_one_class() -> None:
    a = [det("bowl", 0.9, (50, 50)), det("bowl", 0.9, (150, 50))]
    b = [det("bowl", 0.9, (50, 50)), det("bowl", 0.9, (150, 50))]
    red, blue = np.array([50.0, 60.0, 40.0]), np.array([40.0, 10.0, -50.0])
    # positions say "stay", colours say "swapped": colour wins
    cost = cost_matrix(
        a,
        b,
        np.stack([red, blue]),
        np.stack([blue, red]),
        np.array([[0.2, 0.2], [0.8, 0.2]]),
        np.array([[0.2, 0.2], [0.8, 0.2]]),
    )
    cons = reconcile(a, b, cost)
    assert sorted((m.initial, m.target) for m in cons.objects) == [(0, 1), (1, 0)]
    assert all(m.match_confidence > 0.99 for m in cons.objects)
    # identical colours: the table distance decides, and the match is flagged as unsure
    same = np.stack([red, red])
    cost = cost_matrix(
        a, b, same, same, np.array([[0.2, 0.2], [0.8, 0.2]]), np.array([[0.8, 0.2], [0.2, 0.2]])
    )
    cons = reconcile(a, b, cost)
    assert sorted((m.initial, m.target) for m in cons.objects) == [(0, 1), (1, 0)]
    assert all(m.match_confidence < 0.7 for m in cons.objects)


def test_colour_descriptor_ignores_a_light_change_but_not_another_colour() -> None:
    from vision.appearance import colour_distance, descriptors

    img = np.full((80, 120, 3), (90, 120, 100), np.uint8)  # the table
    img[20:40, 20:40] = (40, 40, 200)  # a red cup
    img[20:40, 70:90] = (40, 60, 190)  # a slightly different red cup
    dets = [det("paper-cup", 0.9, (30, 30)), det("paper-cup", 0.9, (80, 30))]
    darker = (img.astype(float) * [0.85, 0.9, 0.88]).round().astype(np.uint8)  # gain, tint
    a, b = descriptors(img, dets), descriptors(darker, dets)
    cost = colour_distance(a, b)
    assert cost[0, 0] < 0.3 and cost[1, 1] < 0.3
    assert cost[0, 1] > 1.0 and cost[1, 0] > 1.0


def test_a_knife_laid_across_a_cup_is_left_out_of_the_cups_colour() -> None:
    from vision.appearance import descriptors

    cat = default_catalogue()
    img = np.full((120, 120, 3), (90, 120, 100), np.uint8)  # the table
    img[45:65, 45:65] = (60, 110, 170)  # a tan paper cup
    alone = descriptors(img, [det("paper-cup", 0.9, (55, 55))])[0]
    img[10:110, 52:58] = (245, 245, 245)  # a white knife across it (the larger box)
    cup = det("paper-cup", 0.9, (55, 55))
    knife = Detection("knife", 0.9, {"knife": 0.9}, (55, 60), (52, 10, 58, 110), (52, 10, 58, 110))
    blind = descriptors(img, [cup, knife])[0]  # a cover must be the smaller box
    seen = descriptors(img, [cup, knife], cat.can_stack)[0]  # or one that may stand on it
    assert np.abs(seen - alone).max() < 0.02
    assert np.abs(blind - alone).max() > 0.2


def test_one_image_drops_a_twin_of_a_class_that_cannot_share_its_place() -> None:
    from vision.pipeline import without_twins

    cat = default_catalogue()
    spoon = Detection(
        "spoon", 0.73, {"spoon": 0.73}, (132, 363), (120, 319, 144, 408), (120, 319, 144, 408)
    )
    banana = Detection(
        "banana", 0.35, {"banana": 0.35}, (132, 366), (115, 314, 149, 418), (115, 314, 149, 418)
    )
    fork = det("fork", 0.6, (300, 300))
    assert without_twins([banana, fork, spoon], cat) == [fork, spoon]  # order kept
    # a bowl in a pot may share its place: both stay, boxes 0.51 alike
    bowl, pot = det("bowl", 0.5, (50, 50), half=15), det("pot", 0.9, (50, 50), half=21)
    assert without_twins([bowl, pot], cat) == [bowl, pot]


def test_a_fork_and_a_spoon_that_trade_places_keep_their_classes(monkeypatch) -> None:
    import vision.consensus as consensus

    # start: spoon at A, fork at B; goal: spoon at B, fork at A (pipeline task 28). The
    # detector reads each right, but with flat scores (spoon 0.63, fork 0.36)
    a, b = np.array([0.43, 0.85]), np.array([0.76, 0.71])
    start = [
        det("spoon", 0.63, (10, 10), fork=0.36),
        det("fork", 0.58, (90, 90), spoon=0.19, knife=0.16),
    ]
    goal = [det("spoon", 0.6, (90, 90), fork=0.3), det("fork", 0.6, (10, 10), spoon=0.2)]
    xy_start, xy_goal = np.stack([a, b]), np.stack([b, a])
    # two grey utensils, each a little tinted by the base it lies on (0.7 nats apart)
    at_a, at_b = np.array([0.025, 0.0, -0.025]), np.array([0.0, 0.025, -0.025])
    col_start, col_goal = np.stack([at_a, at_b]), np.stack([at_b, at_a])

    def pairs() -> list[tuple[str, str]]:
        cost = cost_matrix(start, goal, col_start, col_goal, xy_start, xy_goal)
        cons = reconcile(start, goal, cost)
        return sorted((start[m.initial].cls, goal[m.target].cls) for m in cons.objects)

    assert pairs() == [("fork", "fork"), ("spoon", "spoon")]
    monkeypatch.setattr(consensus, "CLASS_SHARPNESS", 1.0)  # the plain normalised scores
    assert pairs() == [("fork", "spoon"), ("spoon", "fork")]


def test_mirrored_reading_is_averaged_back() -> None:
    from vision.pipeline import merge_readings, mirror

    cat = default_catalogue()
    direct = [det("bowl", 0.8, (50.0, 40.0)), det("fork", 0.6, (10.0, 10.0))]
    # the mirrored image of width 101 sees the bowl at x = 100 - 52 (2 px off) and no fork
    seen = [mirror(det("bowl", 0.9, (48.0, 40.0)), 101)]
    merged = merge_readings(direct, seen, cat)
    bowl = next(d for d in merged if d.cls == "bowl")
    assert np.allclose(bowl.point, (51.0, 40.0)) and abs(bowl.score - 0.85) < 1e-9
    fork = next(d for d in merged if d.cls == "fork")
    assert abs(fork.score - 0.3) < 1e-9


def test_a_group_confused_in_one_image_is_paired_on_all_classes() -> None:
    # the box is read as a bowl in the initial image (another group), as a box in the
    # target; each detection also carries the heat of the other groups' classes
    a = [
        Detection(
            "bowl",
            0.7,
            {"bowl": 0.7},
            (50, 50),
            (0, 0, 99, 99),
            (0, 0, 99, 99),
            {"box": 0.5, "fork": 0.01},
            (),
        )
    ]
    b = [
        Detection(
            "box",
            0.9,
            {"box": 0.9},
            (80, 50),
            (30, 0, 129, 99),
            (30, 0, 129, 99),
            {"bowl": 0.2},
            (),
        )
    ]
    cons = reconcile(a, b, cost_matrix(a, b))
    assert len(cons.objects) == 1 and cons.objects[0].cls == "box"
    # but a fork and a bowl (what a fork lying in a bowl leaves) stay apart
    c = [
        Detection(
            "fork",
            0.8,
            {"fork": 0.8},
            (50, 50),
            (40, 0, 60, 99),
            (40, 0, 60, 99),
            {"bowl": 0.02},
            (),
        )
    ]
    assert reconcile(c, a, cost_matrix(c, a)).objects == ()


def _long(cls: str, at: tuple[float, float], across: bool) -> Detection:
    """A utensil's detection: a 60 x 10 px box across the image or along it."""
    hx, hy = (30.0, 5.0) if across else (5.0, 30.0)
    box = (at[0] - hx, at[1] - hy, at[0] + hx, at[1] + hy)
    return Detection(cls, 0.9, {cls: 0.9}, at, box, box)


def test_a_long_object_is_not_paired_with_one_turned_a_quarter() -> None:
    """Two spoons moved far apart: by position alone each pairs with the other's new
    place, but the robot never turns an object, so the one lying across the image stays
    the one lying across it."""
    a = [_long("spoon", (100, 100), True), _long("spoon", (300, 100), False)]
    b = [_long("spoon", (290, 110), True), _long("spoon", (110, 90), False)]
    xy_a = np.array([[0.1, 0.1], [0.3, 0.1]])
    xy_b = np.array([[0.29, 0.11], [0.11, 0.09]])
    cons = reconcile(a, b, cost_matrix(a, b, xy_a=xy_a, xy_b=xy_b))
    assert sorted((m.initial, m.target) for m in cons.objects) == [(0, 0), (1, 1)]
    # round boxes say nothing about a turn: there position decides
    r = [det("bowl", 0.9, (100, 100)), det("bowl", 0.9, (300, 100))]
    s = [det("bowl", 0.9, (290, 110)), det("bowl", 0.9, (110, 90))]
    cons = reconcile(r, s, cost_matrix(r, s, xy_a=xy_a, xy_b=xy_b))
    assert sorted((m.initial, m.target) for m in cons.objects) == [(0, 1), (1, 0)]


def test_two_grey_forks_keep_their_order_of_lightness_across_the_images(monkeypatch) -> None:
    import vision.appearance as appearance

    # seed 9001 pair 252: a dark and a light grey fork, no chroma between them. The light
    # makes every fork of the target image lighter, so the dark fork there is as light
    # against the table as the light one was in the initial image; and the positions
    # favour the swap a little. Which is the lighter of the two stays the same.
    a = [det("fork", 0.7, (10, 10)), det("fork", 0.7, (90, 10))]
    b = [det("fork", 0.7, (10, 90)), det("fork", 0.7, (90, 90))]
    grey = np.array([1.0, 1.0, 1.0])
    col_a = np.stack([-0.3 * grey, 0.3 * grey])  # dark, light
    col_b = np.stack([0.3 * grey, 0.9 * grey])  # dark, light: both lighter
    xy_a = np.array([[0.2, 0.26], [0.48, 0.27]])
    xy_b = np.array([[0.47, 0.28], [0.2, 0.6]])  # the dark fork moved next to the light one

    def pairs() -> list[tuple[int, int]]:
        cons = reconcile(a, b, cost_matrix(a, b, col_a, col_b, xy_a, xy_b))
        return sorted((m.initial, m.target) for m in cons.objects)

    assert pairs() == [(0, 0), (1, 1)]
    monkeypatch.setattr(appearance, "RELATIVE_LIGHTNESS_WEIGHT", 0.0)  # lightness vs table only
    assert pairs() == [(0, 1), (1, 0)]
    # one fork of a class has no order to keep: the relative term is zero
    rel = appearance.class_relative(col_a[:1], a[:1], 0.3)
    assert np.all(rel == 0.0)


def test_two_cups_whose_lightness_order_the_light_turns_round_are_paired_by_chroma() -> None:
    # seed 4 pair 122 (the detector's own readings): two paper cups on the table in both
    # images. Their chroma pairs them right, but the light makes the darker cup of the
    # initial image the lighter one of the target; at 6 nats per log unit (the weight
    # before tools/matching_sweep.py) the relative lightness swapped them
    a = [det("paper-cup", 0.85, (300, 60)), det("paper-cup", 0.77, (60, 120))]
    b = [det("paper-cup", 0.88, (480, 420)), det("paper-cup", 0.75, (280, 30))]
    col_a = np.array([[0.343, -0.116, -0.391], [0.094, -0.314, -0.574]])
    col_b = np.array([[0.459, -0.035, -0.265], [0.701, 0.235, 0.032]])
    xy_a = np.array([[0.511, 0.096], [0.107, 0.192]])
    xy_b = np.array([[0.817, 0.702], [0.478, 0.044]])
    cons = reconcile(a, b, cost_matrix(a, b, col_a, col_b, xy_a, xy_b))
    assert sorted((m.initial, m.target) for m in cons.objects) == [(0, 0), (1, 1)]
