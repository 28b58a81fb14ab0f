"""Saying when an image is too bright or too dark to perceive from (vision.exposure)."""

from __future__ import annotations

import numpy as np

from vision.exposure import exposure_problems


def test_clipped_and_dark_images_are_named_and_a_fair_one_is_not():
    fair = np.full((40, 40, 3), (120, 140, 130), np.uint8)
    assert exposure_problems(fair, "initial") == []
    washed = fair.copy()
    washed[:, :30] = (244, 255, 255)  # 75 % of the pixels with a clipped channel
    (said,) = exposure_problems(washed, "target")
    assert said.startswith("target image: over-exposed (75% of its pixels")
    dark = np.zeros((40, 40, 3), np.uint8)
    dark[:5] = 90
    (said,) = exposure_problems(dark, "initial")
    assert said.startswith("initial image: under-exposed (88% of its pixels")
    # a bright table under half the image is not yet a fault
    half = fair.copy()
    half[:, :20] = 255
    assert exposure_problems(half, "initial") == []


def test_an_over_exposed_image_is_read_through_a_curve_that_spreads_its_light_tones():
    from vision.exposure import compensated

    fair = np.full((40, 40, 3), (120, 140, 130), np.uint8)
    assert compensated(fair) is fair  # well exposed: read as it is
    washed = fair.copy()
    washed[:, :30] = (244, 255, 255)  # the table
    washed[10:20, 5:15] = (246, 255, 255)  # a white cup on it, two levels lighter
    seen = compensated(washed)
    assert seen[0, 0].tolist() == [233, 255, 255]  # clipped stays clipped
    assert int(seen[12, 8, 0]) - int(seen[0, 0, 0]) == 4  # two levels apart become four
    assert seen[0, 35].tolist() == [56, 77, 66]  # the rest darkens with the curve
    assert washed[0, 0].tolist() == [244, 255, 255]  # the image itself is not touched


def test_an_under_exposed_image_is_read_through_a_curve_that_spreads_its_dark_tones():
    from vision.exposure import compensated

    dark = np.full((40, 40, 3), 5, np.uint8)
    dark[:4] = 90
    dark[20:30, 20:30] = 10  # a dark object on a dark table
    seen = compensated(dark)
    assert int(seen[25, 25, 0]) - int(seen[0 + 10, 0, 0]) > 2 * (10 - 5)
    assert seen[0, 0].tolist() == [151, 151, 151]
