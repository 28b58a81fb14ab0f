"""The catalogue's rules on the relation network's answers: one object per base, groups
respected, no cycles, the most probable arrangement otherwise; and heights from it."""

from __future__ import annotations

import numpy as np

from planning.catalogue import Catalogue, ObjectClass, default_catalogue
from vision.geometry import heights, root_of
from vision.rules import enforce


def p(on: float, rev: float = 0.0) -> np.ndarray:
    return np.array([on, rev, 1.0 - on - rev])


def test_one_object_per_base_keeps_the_likelier() -> None:
    cat = default_catalogue()
    classes = ["bowl", "fork", "spoon"]
    st = enforce(classes, {(1, 0): p(0.7), (2, 0): p(0.9)}, cat)
    assert st.on == (None, None, 0)
    assert st.confidence[1] < 0.31  # the fork's "none" with the bowl had 0.3


def test_groups_are_respected() -> None:
    cat = default_catalogue()
    # "the box stands on the fork" is not allowed whatever the network says
    st = enforce(["fork", "box"], {(1, 0): p(0.95)}, cat)
    assert st.on == (None, None)
    # but the fork on the box is
    st = enforce(["fork", "box"], {(0, 1): p(0.95)}, cat)
    assert st.on == (1, None)


def test_a_three_level_stack_and_its_heights() -> None:
    cat = default_catalogue()
    classes = ["fork", "bowl", "basket"]
    pairs = {(0, 1): p(0.9), (1, 2): p(0.95), (0, 2): p(0.6)}  # fork/basket: tempting
    st = enforce(classes, pairs, cat)
    assert st.on == (1, 2, None)
    bottom, top = heights(classes, list(st.on), cat)
    basket, bowl, fork = (cat.get(c) for c in ("basket", "bowl", "fork"))
    # the bowl fits inside the basket; the 17 cm fork does not fit inside the 15 cm
    # bowl, so it lies across the rim
    assert bottom[1] == basket.rest and np.isclose(bottom[0], basket.rest + bowl.height)
    assert np.isclose(top[0], basket.rest + bowl.height + fork.height)
    _, top = heights(["apple", "bowl"], [1, None], cat)
    assert np.isclose(top[0], bowl.rest + cat.get("apple").height)
    assert root_of(list(st.on), 0) == 2


def test_cycles_are_broken_at_the_weakest_edge() -> None:
    # a catalogue where one group may stand on itself allows a cycle a -> b -> c -> a
    cls = ObjectClass("thing", 0, "g", (0.1, 0.1), 0.05, 0.05, "#000", "box")
    cat = Catalogue({"thing": cls}, {"g": frozenset({"g"})})
    pairs = {(0, 1): p(0.9), (1, 2): p(0.85), (2, 0): p(0.8)}
    st = enforce(["thing"] * 3, pairs, cat)
    assert st.on == (1, 2, None)


def test_nothing_to_decide() -> None:
    st = enforce(["apple", "pear"], {}, default_catalogue())
    assert st.on == (None, None) and st.confidence == (1.0, 1.0)


def test_position_from_the_full_box_recovers_the_footprint_centre() -> None:
    from planning.camera import look_at
    from vision.geometry import box_of, position_from_box

    cam = look_at((0.52, 0.47, 1.6), (0.5, 0.5, 0.0), (0, 1, 0), (640, 640), 38.0)
    for xy, fp, z0, z1 in (
        ((0.2, 0.8), (0.21, 0.21), 0.0, 0.13),
        ((0.7, 0.3), (0.17, 0.03), 0.09, 0.11),
    ):
        box = box_of(cam, np.array(xy), fp, z0, z1)
        got = position_from_box(cam, tuple(box), fp, z0, z1, np.array(xy) + [0.02, -0.015])
        assert np.allclose(got, xy, atol=1e-4)


def test_fitted_fusion_weight_prefers_the_better_reading() -> None:
    from vision.fusion import _fit_weight

    rng = np.random.default_rng(0)
    truth = rng.uniform(0, 1, (200, 2))
    point = truth + rng.normal(0, 0.001, (200, 2))
    box = truth + rng.normal(0, 0.004, (200, 2))
    assert _fit_weight(point, box, truth) > 0.85
    assert _fit_weight(box, point, truth) < 0.15
