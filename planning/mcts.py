"""MCTS for feasibility (after Labbé et al.), with stacking primitives.

A tree action picks an object. If its goal is available the object goes
there; otherwise one blocker is moved: to its own goal if free, else (with
stacking, half of the time) onto a random valid base, else to a random free
cell. Reward is the fraction of objects at goal; UCB constant 0.1; depth cap
``2N + 2``; the search stops at the first complete plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from planning.expansion import FreeSpace, is_valid_base, valid_bases
from planning.problem import Problem
from planning.state import Act, State, apply, at_goal


def _footprints_overlap(p: Problem, a: tuple[int, int], sa, b: tuple[int, int], sb) -> bool:
    ax0, ay0 = a[0] - sa[0] // 2, a[1] - sa[1] // 2
    bx0, by0 = b[0] - sb[0] // 2, b[1] - sb[1] // 2
    return not (
        ax0 + sa[0] - 1 < bx0
        or bx0 + sb[0] - 1 < ax0
        or ay0 + sa[1] - 1 < by0
        or by0 + sb[1] - 1 < ay0
    )


def topmost(s: State, i: int, above: list[int]) -> int:
    while above[i] != -1:
        i = above[i]
    return i


def labbe_action(
    p: Problem, s: State, k: int, rng: np.random.Generator, fs: FreeSpace | None = None
) -> Act | None:
    """The MCTS primitive for object ``k``: to its goal, or clear one blocker."""
    fs = fs or FreeSpace(p, s)
    above = s.above()
    gb = p.goal_below[k]
    if p.stacking != "ds" and above[k] != -1:
        return _clear(p, s, topmost(s, k, above), rng, fs, above)
    if gb == -1:
        goal = p.goal_pos[k]
        assert goal is not None  # goal_below == -1: the goal is a table cell
        if fs.free(k, goal):
            return Act("move", k, to=goal)
        blockers = [
            j
            for j in range(p.n)
            if j != k
            and s.below[j] == -1
            and _footprints_overlap(p, goal, p.sizes[k], s.pos[j], p.sizes[j])
        ]
        if not blockers:
            return None
        b = blockers[int(rng.integers(len(blockers)))]
        return _clear(p, s, b, rng, fs, above)
    if is_valid_base(p, s, k, gb, above):
        return Act("stack", k, on=gb)
    if above[gb] != -1:
        return _clear(p, s, topmost(s, gb, above), rng, fs, above)
    if s.below[k] == gb:
        return None
    # the goal base is inside k's own stack: lift k's stack off it first
    return _clear(p, s, k, rng, fs, above)


def _clear(
    p: Problem, s: State, b: int, rng: np.random.Generator, fs: FreeSpace, above: list[int]
) -> Act | None:
    """Move blocker ``b`` out of the way."""
    if p.stacking != "ds" and above[b] != -1:
        b = topmost(s, b, above)
    gb, goal = p.goal_below[b], p.goal_pos[b]
    if gb == -1 and goal is not None and fs.free(b, goal):
        return Act("move", b, to=goal)
    if gb != -1 and is_valid_base(p, s, b, gb, above):
        return Act("stack", b, on=gb)
    if p.stacking != "ns" and rng.random() < 0.5:
        bases = valid_bases(p, s, b, above)
        if bases:
            return Act("stack", b, on=bases[int(rng.integers(len(bases)))])
    flat = np.flatnonzero(fs.mask(b).ravel())
    if flat.size:
        c = int(flat[int(rng.integers(flat.size))])
        return Act("move", b, to=divmod(c, p.grid[1]))
    if p.stacking != "ns":
        bases = valid_bases(p, s, b, above)
        if bases:
            return Act("stack", b, on=bases[int(rng.integers(len(bases)))])
    return None


def _score(p: Problem, s: State) -> float:
    return sum(at_goal(p, s, i) for i in range(p.n)) / p.n


@dataclass
class _Node:
    state: State
    depth: int
    parent: _Node | None = None
    act: Act | None = None
    children: dict[int, _Node] = field(default_factory=dict)
    tried: set[int] = field(default_factory=set)
    visits: int = 0
    value: float = 0.0


@dataclass
class MCTSResult:
    actions: list[Act] | None
    iterations: int


def mcts_solve(
    p: Problem,
    start: State,
    rng: np.random.Generator,
    deadline: float | None = None,
    max_iterations: int | None = None,
    c_ucb: float = 0.1,
) -> MCTSResult:
    """First complete plan found from ``start`` (or ``None`` within the limits)."""
    cap = 2 * p.n + 2
    root = _Node(start, 0)
    it = 0
    while True:
        if max_iterations is not None and it >= max_iterations:
            break
        if deadline is not None and time.perf_counter() > deadline:
            break
        it += 1
        node = root
        # selection
        while True:
            rem = [i for i in range(p.n) if not at_goal(p, node.state, i)]
            if not rem or node.depth >= cap:
                break
            untried = [i for i in rem if i not in node.tried]
            if untried:
                break
            if not node.children:
                break
            logn = math.log(node.visits + 1)
            node = max(
                node.children.values(),
                key=lambda c: (
                    c.value / (c.visits + 1e-9) + c_ucb * math.sqrt(logn / (c.visits + 1e-9))
                ),
            )
        # expansion
        rem = [i for i in range(p.n) if not at_goal(p, node.state, i)]
        if not rem:
            return MCTSResult(_path(node), it)
        if node.depth < cap:
            untried = [i for i in rem if i not in node.tried]
            if untried:
                k = untried[int(rng.integers(len(untried)))]
                node.tried.add(k)
                a = labbe_action(p, node.state, k, rng)
                if a is not None:
                    s2, _ = apply(p, node.state, a)
                    child = _Node(s2, node.depth + 1, node, a)
                    node.children[k] = child
                    node = child
        # rollout
        s = node.state
        tail: list[Act] = []
        depth = node.depth
        while depth < cap:
            rem = [i for i in range(p.n) if not at_goal(p, s, i)]
            if not rem:
                break
            k = rem[int(rng.integers(len(rem)))]
            a = labbe_action(p, s, k, rng)
            if a is None:
                depth += 1
                continue
            s, _ = apply(p, s, a)
            tail.append(a)
            depth += 1
        reward = _score(p, s)
        if reward >= 1.0:
            return MCTSResult(_path(node) + tail, it)
        # backpropagation
        up: _Node | None = node
        while up is not None:
            up.visits += 1
            up.value += reward
            up = up.parent
    return MCTSResult(None, it)


def _path(node: _Node) -> list[Act]:
    out: list[Act] = []
    parent = node.parent
    while parent is not None:
        assert node.act is not None  # only the root has no action
        out.append(node.act)
        node, parent = parent, parent.parent
    return out[::-1]
