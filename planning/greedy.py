"""Cost-aware greedy completion, the fast goal attempter of our A*.

At every step: if some objects can go straight to their goal, take the one
whose action costs least from where the arm is; otherwise clear one blocker of
a blocked goal, choosing among free cells and valid bases the buffer with the
smallest ``d(arm, pick) + d(pick, buffer) + d(buffer, final)`` that does not
cover another object's goal (and never a cell that still covers the goal it
blocks: sliding a blocker within its own spot is no progress). When no blocker
can be parked, stack any object on a valid base to make room and keep it there
until something else reaches its goal. ``noise`` perturbs the scores
multiplicatively so repeated attempts explore different completions.
"""

from __future__ import annotations

import numpy as np

from planning.expansion import FreeSpace, _cells, is_valid_base, valid_bases
from planning.mcts import _footprints_overlap, topmost
from planning.problem import Problem
from planning.state import Act, State, apply, at_goal


def _off_goal(p: Problem, b: int, k: int) -> np.ndarray:
    """Centres for ``b`` whose footprint stays off object ``k``'s goal footprint."""
    H, W = p.grid
    goal = p.goal_pos[k]
    assert goal is not None  # asked only for objects whose goal is on the table
    (gx, gy), (kx, ky) = goal, p.sizes[k]
    bx, by = int(p.sizes[b][0]), int(p.sizes[b][1])
    g0x, g0y = gx - kx // 2, gy - ky // 2
    cx, cy = np.arange(H) - bx // 2, np.arange(W) - by // 2
    ox = (cx <= g0x + kx - 1) & (g0x <= cx + bx - 1)
    oy = (cy <= g0y + ky - 1) & (g0y <= cy + by - 1)
    return ~np.outer(ox, oy)


def best_buffer(
    p: Problem,
    s: State,
    b: int,
    fs: FreeSpace,
    rng: np.random.Generator,
    noise: float = 0.0,
    above: list[int] | None = None,
    blocked: int | None = None,
) -> tuple[float, Act] | None:
    """Cheapest place to park blocker ``b`` (a free cell or a base), with its score.
    A cell that still covers the goal of ``blocked`` (the object ``b`` is in the way
    of) is no progress and is never offered."""
    above = above if above is not None else s.above()
    d = p.d
    arm, pick, final = s.arm, s.pos[b], p.final_pos[b]
    base_cost = d(arm, pick)
    options: list[tuple[float, Act]] = []
    mask = fs.mask(b)
    if blocked is not None and blocked != b and p.goal_below[blocked] == -1:
        mask = mask & _off_goal(p, b, blocked)
    if mask.any():
        clear = mask & fs.goal_clear(b)
        use = clear if clear.any() else mask
        flat = np.flatnonzero(use.ravel())
        cells = _cells(p.grid)[flat]
        score = p.metric.d_many(pick, cells) + p.metric.d_many(final, cells)
        if noise:
            score = score * (1.0 + noise * rng.random(score.size))
        k = int(np.argmin(score))
        penalty = 0.0 if use is clear else 0.5 / p.nu
        options.append(
            (
                base_cost + float(score[k]) + penalty,
                Act("move", b, to=(int(cells[k, 0]), int(cells[k, 1]))),
            )
        )
    for j in valid_bases(p, s, b, above):
        q = s.pos[j]
        sc = base_cost + d(pick, q) + d(q, final)
        if noise:
            sc *= 1.0 + noise * rng.random()
        options.append((sc, Act("stack", b, on=j)))
    if not options:
        return None
    return min(options, key=lambda t: t[0])


def goal_actions(p: Problem, s: State, fs: FreeSpace, above: list[int]) -> list[tuple[float, Act]]:
    """Every action that puts an object directly into its goal now, with its travel."""
    out = []
    d = p.d
    for k in range(p.n):
        if at_goal(p, s, k) or (p.stacking != "ds" and above[k] != -1):
            continue
        gb = p.goal_below[k]
        pk = s.pos[k]
        if gb == -1:
            goal = p.goal_pos[k]
            assert goal is not None  # goal_below == -1: the goal is a table cell
            if fs.free(k, goal):
                out.append((d(s.arm, pk) + d(pk, goal), Act("move", k, to=goal)))
        elif is_valid_base(p, s, k, gb, above):
            out.append((d(s.arm, pk) + d(pk, s.pos[gb]), Act("stack", k, on=gb)))
    return out


def blockers(p: Problem, s: State, k: int, above: list[int]) -> list[int]:
    """Objects that must move before ``k`` can reach its goal."""
    if p.stacking != "ds" and above[k] != -1:
        return [topmost(s, k, above)]
    gb = p.goal_below[k]
    if gb == -1:
        goal = p.goal_pos[k]
        assert goal is not None
        out = [
            j
            for j in range(p.n)
            if j != k
            and s.below[j] == -1
            and _footprints_overlap(p, goal, p.sizes[k], s.pos[j], p.sizes[j])
        ]
        if p.stacking != "ds":
            out = [topmost(s, j, above) for j in out]
        return out
    if above[gb] != -1:
        return [topmost(s, gb, above) if p.stacking != "ds" else above[gb]]
    return [k]  # goal base sits in k's own stack: lift k off


def _make_room(
    p: Problem, s: State, above: list[int], rng: np.random.Generator, noise: float
) -> tuple[float, Act] | None:
    """When no blocker can be parked, free table space by stacking any object on a
    valid base (the cheapest such stack); dense scenes often need exactly this."""
    d = p.d
    options = []
    for o in range(p.n):
        if s.below[o] != -1:
            continue
        for j in valid_bases(p, s, o, above):
            c = d(s.arm, s.pos[o]) + d(s.pos[o], s.pos[j])
            if noise:
                c *= 1.0 + noise * rng.random()
            options.append((c, Act("stack", o, on=j)))
    return min(options, key=lambda t: t[0]) if options else None


def greedy_complete(
    p: Problem,
    start: State,
    rng: np.random.Generator,
    noise: float = 0.0,
    max_steps: int | None = None,
) -> list[Act] | None:
    """A complete plan from ``start``, or ``None`` if the greedy rule gets stuck."""
    s = start
    acts: list[Act] = []
    limit = max_steps or (3 * p.n + 6)
    last_buffered: dict[int, int] = {}
    held: set[int] = set()
    for step in range(limit):
        rem = [i for i in range(p.n) if not at_goal(p, s, i)]
        if not rem:
            return acts
        fs = FreeSpace(p, s)
        above = s.above()
        cands = [(c, a) for c, a in goal_actions(p, s, fs, above) if a.obj not in held]
        if cands:
            if noise:
                cands = [(c * (1.0 + noise * rng.random()), a) for c, a in cands]
            a = min(cands, key=lambda t: t[0])[1]
            held.clear()
        else:
            best: tuple[float, Act] | None = None
            seen: set[tuple[int, int]] = set()
            for k in rem:
                for b in blockers(p, s, k, above):
                    if (b, k) in seen or last_buffered.get(b, -10) == step - 1:
                        continue
                    seen.add((b, k))
                    opt = best_buffer(p, s, b, fs, rng, noise, above, blocked=k)
                    if opt is not None and (best is None or opt[0] < best[0]):
                        best = opt
            if best is None:
                best = _make_room(p, s, above, rng, noise)
                if best is not None:
                    held.add(best[1].obj)  # keep it out of the way until something else lands
            if best is None:
                return None
            a = best[1]
            last_buffered[a.obj] = step
        s, _ = apply(p, s, a)
        acts.append(a)
    return acts if all(at_goal(p, s, i) for i in range(p.n)) else None
