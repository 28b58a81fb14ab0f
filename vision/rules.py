"""The catalogue's stacking rules enforced on the relation network's answers.

Each object stands on the table or on one base; a base carries at most one object;
a child's class must be allowed on the base's class (``Catalogue.can_stack``); no
cycles. Among all arrangements that keep these rules we take the one of highest
log-probability. Choosing "i on j" instead of "none" for the pair changes the
log-probability by ``log p(i on j) - log p(none)``, so the best arrangement is a
maximum-weight assignment of children to bases (Hungarian), with a cycle, where a
custom catalogue allows one, broken by forbidding its weakest edge and solving again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from planning.catalogue import Catalogue
from vision.relation import A_ON_B, B_ON_A, NONE

FORBIDDEN = -1e9
EPS = 1e-6


@dataclass(frozen=True)
class Stacking:
    """``on[i]``: the index of what object ``i`` stands on (None = the table);
    ``confidence[i]``: the least probability the network gave to any relation the
    arrangement implies for object ``i`` (1.0 when it had no candidate pair)."""

    on: tuple[int | None, ...]
    confidence: tuple[float, ...]


def _prob(pairs: dict[tuple[int, int], np.ndarray], child: int, base: int) -> tuple[float, float]:
    """(p(child on base), p(none)) for the pair, whichever order it was stored in."""
    if (child, base) in pairs:
        p = pairs[(child, base)]
        return float(p[A_ON_B]), float(p[NONE])
    p = pairs[(base, child)]
    return float(p[B_ON_A]), float(p[NONE])


def _cycle(on: list[int | None]) -> list[int] | None:
    for start in range(len(on)):
        seen = [start]
        cur = on[start]
        while cur is not None:
            if cur == start:
                return seen
            if cur in seen:
                break
            seen.append(cur)
            cur = on[cur]
    return None


def enforce(
    classes: list[str],
    pairs: dict[tuple[int, int], np.ndarray],
    catalogue: Catalogue,
) -> Stacking:
    """The most probable rule-abiding arrangement of objects ``classes`` given the
    probabilities of candidate pairs ``(a, b) -> [p(a on b), p(b on a), p(none)]``."""
    n = len(classes)
    gain = np.full((n, n), FORBIDDEN)
    for a, b in pairs:
        for child, base in ((a, b), (b, a)):
            if catalogue.can_stack(classes[child], classes[base]):
                p_on, p_none = _prob(pairs, child, base)
                gain[child, base] = math.log(p_on + EPS) - math.log(p_none + EPS)
    on: list[int | None] = [None] * n
    for _ in range(n * n + 1):
        # columns: n bases, then one "table" column per child (gain 0)
        table = np.full((n, n), FORBIDDEN)
        np.fill_diagonal(table, 0.0)
        cost = -np.concatenate([np.maximum(gain, FORBIDDEN), table], axis=1)
        rows, cols = linear_sum_assignment(cost)
        on = [None] * n
        for r, c in zip(rows, cols):
            if c < n and gain[r, c] > 0:
                on[r] = int(c)
        cyc = _cycle(on)
        if cyc is None:
            break
        weakest = min(cyc, key=lambda i: gain[i, on[i]])  # type: ignore[index]
        gain[weakest, on[weakest]] = FORBIDDEN  # type: ignore[index]
    conf = [1.0] * n
    for a, b in pairs:
        p = pairs[(a, b)]
        if on[a] == b:
            rel = A_ON_B
        elif on[b] == a:
            rel = B_ON_A
        else:
            rel = NONE
        for i in (a, b):
            conf[i] = min(conf[i], float(p[rel]))
    return Stacking(tuple(on), tuple(conf))
