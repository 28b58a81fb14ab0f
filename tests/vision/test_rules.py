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
    assert bottom[1] == basket.rest and bottom[0] == basket.rest + bowl.rest
    assert np.isclose(top[0], basket.rest + bowl.rest + fork.height)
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
