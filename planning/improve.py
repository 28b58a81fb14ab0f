"""Large-neighbourhood improvement of the incumbent plan.

Cut the incumbent at a random action, take one sampled successor there
(Algorithm 1, so stacks and buffers are both tried), finish with a noisy
cost-aware greedy completion, and hand the result back as a candidate. It
runs inside A*'s time budget and shares its incumbent: A* keeps its search
and its optimality test; this only finds better incumbents sooner.
"""

from __future__ import annotations

import numpy as np

from planning.expansion import expand
from planning.greedy import greedy_complete
from planning.problem import Problem
from planning.state import Act, State, apply


def lns_candidate(
    p: Problem,
    acts: list[Act],
    states: list[State],
    rng: np.random.Generator,
    n_buf: int = 4,
    max_noise: float = 0.4,
) -> list[Act] | None:
    """One neighbour of the plan ``acts`` (whose replayed states are ``states``)."""
    if not acts:
        return None
    k = int(rng.integers(0, len(acts)))
    s = states[k]
    head: list[Act] = []
    if rng.random() < 0.8:
        succ = expand(p, s, rng, n_buf, last_obj=acts[k - 1].obj if k else -1)
        if succ:
            a = succ[int(rng.integers(len(succ)))]
            s, _ = apply(p, s, a)
            head.append(a)
    tail = greedy_complete(p, s, rng, noise=float(rng.uniform(0.0, max_noise)))
    if tail is None:
        return None
    return acts[:k] + head + tail
