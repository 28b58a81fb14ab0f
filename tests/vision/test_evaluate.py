"""The evaluation's look-alike rule: which two instances of a class count as identical
(either match right) and which must be told apart."""

from __future__ import annotations

import pytest

from vision.evaluate import look_alike


def _rgb(h: str) -> tuple[int, int, int]:
    return (int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16))


@pytest.mark.parametrize(
    "a, b",
    [
        ("#212121", "#1f1f1f"),
        ("#a9a9b2", "#a0a0a8"),
        ("#dcdcdc", "#e5e5e5"),
        ("#7f49a9", "#7c49aa"),
    ],
)
def test_colours_a_few_levels_apart_look_alike(a: str, b: str) -> None:
    assert look_alike(_rgb(a), _rgb(b))


@pytest.mark.parametrize(
    "a, b",
    [
        ("#d0d0d8", "#a5a5b3"),  # two greys a fifth apart in lightness
        ("#f8f8f8", "#c8a878"),  # white and beige
        ("#f1f1f1", "#f0f0e0"),  # a faint yellow tint
        ("#d8b73a", "#d0b233"),  # two yellows
        ("#202020", "#5a3a22"),  # black and brown
    ],
)
def test_colours_the_camera_resolves_do_not(a: str, b: str) -> None:
    assert not look_alike(_rgb(a), _rgb(b))
