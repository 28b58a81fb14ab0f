"""The paper's benchmark measures, as pure functions.

``ESC(n) = mean cost over solved scenes / success rate``;
``OPS = mean ESC over n = 4..8`` (``n = 5..8`` at ``phi = 0.5``);
``PIR(B over A) = (OPS_A - OPS_B) / OPS_A``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

TIE_TOL = 1e-6


def esc(costs_solved: Sequence[float], total: int) -> float | None:
    """Expected solution cost of one ``n``; None when nothing was solved."""
    if total <= 0 or not costs_solved:
        return None
    rate = len(costs_solved) / total
    return float(np.mean(costs_solved)) / rate


def ops_range(phi: float) -> tuple[int, ...]:
    """The ``n`` the paper averages ESC over: 5..8 at phi = 0.5, else 4..8."""
    return (5, 6, 7, 8) if math.isclose(phi, 0.5) else (4, 5, 6, 7, 8)


def ops(esc_by_n: Mapping[int, float | None], ns: Iterable[int]) -> tuple[float | None, bool]:
    """``(OPS, complete)``: the mean ESC over ``ns`` that have one; ``complete`` is False when
    some ``n`` of the range is missing or unsolved (the value then covers fewer ``n``)."""
    ns = list(ns)
    vals = [v for n in ns if (v := esc_by_n.get(n)) is not None]
    if not vals:
        return None, False
    return float(np.mean(vals)), len(vals) == len(ns)


def pir(ops_a: float | None, ops_b: float | None) -> float | None:
    """Performance improvement ratio of B over A."""
    if ops_a is None or ops_b is None or ops_a == 0:
        return None
    return (ops_a - ops_b) / ops_a


def compare(ours: float | None, theirs: float | None, tol: float = TIE_TOL) -> str:
    """``win`` / ``tie`` / ``loss`` / ``both-unsolved`` for one scene (None: unsolved; lower
    cost wins; a solved run beats an unsolved one)."""
    if ours is None and theirs is None:
        return "both-unsolved"
    if theirs is None:
        return "win"
    if ours is None:
        return "loss"
    if abs(ours - theirs) <= tol:
        return "tie"
    return "win" if ours < theirs else "loss"


def incumbent_at(history: Sequence[Sequence[float]], times: np.ndarray) -> np.ndarray:
    """Incumbent cost at each time (NaN before the first plan); ``history`` is
    ``[(seconds, cost), ...]`` in time order."""
    out = np.full(len(times), np.nan)
    if not history:
        return out
    h = np.asarray(sorted(history, key=lambda p: p[0]), dtype=float)
    idx = np.searchsorted(h[:, 0], times, side="right") - 1
    ok = idx >= 0
    # the incumbent only improves: take the running minimum
    best = np.minimum.accumulate(h[:, 1])
    out[ok] = best[idx[ok]]
    return out


def mean_curve(
    histories: Sequence[Sequence[Sequence[float]]], times: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean incumbent over the runs that hold a plan at each time, and how many do."""
    if not histories:
        return np.full(len(times), np.nan), np.zeros(len(times), dtype=int)
    m = np.vstack([incumbent_at(h, times) for h in histories])
    have = np.sum(~np.isnan(m), axis=0)
    with np.errstate(invalid="ignore"):
        mean = np.where(have > 0, np.nansum(m, axis=0) / np.maximum(have, 1), np.nan)
    return mean, have
