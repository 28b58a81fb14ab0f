"""What a JSON value must be to stand for a number in the project's files: the checks the
scene, plan, catalogue, weights and report readers share, so that each names a bad field
the same way (``true`` and ``"3"`` are not numbers; ``inf`` and ``nan`` are not finite)."""

from __future__ import annotations

import math


def is_number(value: object) -> bool:
    """A finite int or float, not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def is_whole(value: object) -> bool:
    """A whole number: ``3`` or ``3.0``, not ``3.5``, ``inf`` or ``True``."""
    return is_number(value) and float(value).is_integer()  # type: ignore[arg-type]
