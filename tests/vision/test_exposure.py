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
