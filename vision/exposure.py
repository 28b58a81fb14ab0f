"""Whether an image is exposed well enough to perceive from (docs/architecture.md,
"Perception").

A white paper cup on a light table under a strong light is nearly the same pixels as
the table once most of the image is clipped: over the stand-in's strongest light jitter,
one initial image had 98.9 % of its pixels with a clipped channel, the table read (244,
255, 255) and the cup (246, 255, 255), and the detector found nothing there (pipeline
task 18 of 5 objects, seed 12). Perception cannot tell what it cannot see, but it can say that
the image is the reason, so that the operator lowers the light or the exposure and
captures again instead of correcting a draft that lacks objects.

What is left of such an image's tones it can still use: :func:`compensated` is the
image the detector reads, through a gamma curve that spreads the crowded end of the
tones. On that task's images it finds the cup and the spoon on it in both images (it
found them in the target image only, so the pair dropped them).
"""

from __future__ import annotations

import cv2
import numpy as np

from vision.appearance import CLIPPED

DARK = 12  # a pixel whose brightest channel is this dark shows no colour
BAD_SHARE = 0.5  # more of the image than this clipped (or dark) makes it unreliable


def exposure_problems(
    bgr: np.ndarray, name: str, shares: tuple[float, float] | None = None
) -> list[str]:
    """A sentence for image ``name`` when most of its pixels are clipped (a channel at
    :data:`~vision.appearance.CLIPPED` or more) or dark (every channel at :data:`DARK`
    or less); empty when it is exposed well enough. ``shares``: :func:`exposure_shares`
    of the image, where the caller has them already."""
    if bgr.size == 0:
        return [f"{name} image: empty"]
    clipped, dark = shares if shares is not None else exposure_shares(bgr)
    out = []
    if clipped > BAD_SHARE:
        out.append(
            f"{name} image: over-exposed ({clipped:.0%} of its pixels have a clipped "
            "channel): light objects on a light table may be missed; lower the light or "
            "the exposure and capture again"
        )
    if dark > BAD_SHARE:
        out.append(
            f"{name} image: under-exposed ({dark:.0%} of its pixels are nearly black): "
            "dark objects may be missed; add light or exposure and capture again"
        )
    return out


OVER_GAMMA = 2.0  # tone curve for an over-exposed image: light tones spread, 250 -> 245
UNDER_GAMMA = 0.5  # and for an under-exposed one: dark tones spread, 12 -> 55


def exposure_shares(bgr: np.ndarray) -> tuple[float, float]:
    """Shares of an image's pixels with a clipped channel and of nearly black ones."""
    # the brightest channel per pixel; np.maximum over the channel planes takes about
    # 1 ms a 640 x 640 image, ``max(axis=2)`` 15 ms
    top = np.maximum(np.maximum(bgr[..., 0], bgr[..., 1]), bgr[..., 2]) if bgr.ndim == 3 else bgr
    return float((top >= CLIPPED).mean()), float((top <= DARK).mean())


def compensated(bgr: np.ndarray, shares: tuple[float, float] | None = None) -> np.ndarray:
    """What the detector reads of an image that :func:`exposure_problems` calls over- or
    under-exposed (matching, relations and positions read the image itself: the curve
    on every stage was worse, docs/architecture.md "Perception"): the image through a
    gamma curve that spreads the crowded end of its tones back out (:data:`OVER_GAMMA`,
    :data:`UNDER_GAMMA`); the image itself when it is exposed well enough. Saturated
    channels (255) stay at 255: what they lost is lost, but the few levels between a
    light object and a light table become a few more. ``shares`` as for
    :func:`exposure_problems`."""
    if bgr.size == 0:
        return bgr
    clipped, dark = shares if shares is not None else exposure_shares(bgr)
    if clipped > BAD_SHARE:
        g = OVER_GAMMA
    elif dark > BAD_SHARE:
        g = UNDER_GAMMA
    else:
        return bgr
    lut = np.round(255.0 * np.linspace(0.0, 1.0, 256) ** g).astype(np.uint8)
    return cv2.LUT(bgr, lut)
