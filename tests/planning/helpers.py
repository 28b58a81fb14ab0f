"""Small scene builders and an exhaustive optimal solver for tiny scenes (tests only)."""

from __future__ import annotations

import heapq
import itertools
import json
import random

from planning.api import from_actions, plan
from planning.freespace import occupancy, summed_area, valid_centres
from planning.generate import GenerateConfig, generate_scenes
from planning.problem import Problem, compile_problem
from planning.scene import Placement, Scene, SceneObject
from planning.scene_io import scene_to_dict
from planning.state import (
    Act,
    State,
    apply,
    initial_state,
    is_goal,
    may_pick,
    may_stack,
    remaining,
    return_cost,
)


def obj(oid: str, cls: str, start, goal, size=(1, 1)) -> SceneObject:
    def pl(v):
        return Placement(on=v) if isinstance(v, str) else Placement(at=tuple(v))

    return SceneObject(oid, cls, tuple(size), pl(start), pl(goal))


def tiny_scene(objects, grid=(3, 4), mode="stationary", name="tiny") -> Scene:
    return Scene(name=name, grid=grid, objects=tuple(objects), mode=mode)


def successors(p: Problem, s: State):
    """Every legal action from ``s`` (all free cells, all valid bases)."""
    H, W = p.grid
    above = s.above()
    for i in range(p.n):
        if not may_pick(p, s, i, above):
            continue
        occ = occupancy(p.grid, s.pos, s.below, p.sizes, exclude=i)
        free = valid_centres(summed_area(occ), p.sizes[i])  # is_free at every cell at once
        for x, y in itertools.product(range(H), range(W)):
            if s.below[i] == -1 and s.pos[i] == (x, y):
                continue
            if free[x, y]:
                yield Act("move", i, to=(x, y))
        for j in range(p.n):
            if may_stack(p, s, i, j, above):
                yield Act("stack", i, on=j)


_TABLES: dict[tuple, dict] = {}  # one exhaustive search per problem per test process


def optimal_costs(p: Problem) -> dict[tuple, tuple[State, float]]:
    """h*(s) for every state reachable from the start (see :func:`_optimal_costs`), searched
    once per problem in a test process: the heuristic's and the bound's tests check
    against the same tables (tests/planning/conftest.py keeps them on one worker). The
    table is shared: callers read it, never change it."""
    key = (
        json.dumps(scene_to_dict(p.scene), sort_keys=True),
        p.stacking,
        p.c_pp,
        p.nu,
        p.metric.name,  # the paper's ring numbers cells apart from the true ring
        p.home,
    )
    if key not in _TABLES:
        _TABLES[key] = _optimal_costs(p)
    return _TABLES[key]


def _optimal_costs(p: Problem) -> dict[tuple, tuple[State, float]]:
    """Reverse Dijkstra over the full graph of states reachable from the start. States
    are numbered as they are found, so the search hashes each state key once."""
    start = initial_state(p)
    ids: dict[tuple, int] = {start.key: 0}
    states = [start]
    rev: list[list[tuple[int, float]]] = [[]]  # rev[k2]: (k, cost) for every edge k -> k2
    k = 0
    while k < len(states):  # breadth first over the numbered states
        s = states[k]
        for a in successors(p, s):
            s2, c = apply(p, s, a)
            k2 = ids.get(s2.key)
            if k2 is None:
                k2 = ids[s2.key] = len(states)
                states.append(s2)
                rev.append([])
            rev[k2].append((k, c))
        k += 1
    dist = [float("inf")] * len(states)
    heap = []
    for k, s in enumerate(states):
        if is_goal(p, s):
            dist[k] = return_cost(p, s)
            heap.append((dist[k], k))
    heapq.heapify(heap)
    while heap:
        dk, k = heapq.heappop(heap)
        if dk > dist[k]:
            continue
        for k0, c in rev[k]:
            if dk + c < dist[k0]:
                dist[k0] = dk + c
                heapq.heappush(heap, (dk + c, k0))
    return {s.key: (s, d) for s, d in zip(states, dist, strict=True)}


def unrefined_mobile_plans(n: int, count: int, seed: int, planner: str = "strap+ds"):
    """``(scene, problem, acts)`` for generated mobile scenes, each with a short
    unrefined plan (30 expansions): plans that refinement steps still have room to improve."""
    cfg = GenerateConfig(phi=0.2, n=n, grid=(101, 201), mode="mobile")
    for scene in generate_scenes(cfg, count, seed=seed):
        p = compile_problem(scene, "ds")
        raw = plan(scene, planner, time_limit=5, seed=0, budget=30, refine=False)
        yield scene, p, from_actions(p, raw.plan.actions)


def sampled_states(scenes, per: int, stackings=("ds", "ss", "ns")):
    """``(p, state, cost-to-go)`` for up to ``per`` reachable states of each of
    ``scenes`` (``(seed, scene)`` pairs; the seed shuffles the states) under each stacking
    mode, leaving out goal states and those from which no plan exists: the states the
    bounds' every-state checks run on."""
    for seed, scene in scenes:
        for stacking in stackings:
            p = compile_problem(scene, stacking)
            table = list(optimal_costs(p).values())
            random.Random(seed).shuffle(table)
            for s, opt in table[:per]:
                if remaining(p, s) and opt != float("inf"):
                    yield p, s, opt
