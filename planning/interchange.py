"""Interchangeable objects: groups of identical objects whose goals may be filled in any
order (docs/architecture.md, "Interchangeable objects").

A scene's goal is a picture of *slots*, one per object: slot ``s`` is where object ``s``
ends when nothing is interchanged. An *assignment* ``sigma`` maps each slot to the object
that fills it, a permutation within every group (identity elsewhere). The goal under
``sigma`` is the goal picture relabelled: object ``sigma[s]`` takes slot ``s``'s
placement, and a slot "on ``t``" means on ``sigma[t]`` (so a fork whose goal is on
``plate-1`` ends on whichever plate fills ``plate-1``'s slot). Group members share class
and footprint, so every relabelled goal is as valid as the original.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import replace

from planning.scene import Placement, Scene
from planning.scene import group_faults as group_faults  # re-exported

Assignment = dict[str, str]  # slot (the object id whose goal it was) -> the object filling it


def duplicate_groups(scene: Scene) -> tuple[tuple[str, ...], ...]:
    """Groups of look-alike duplicates: objects of one class and one footprint (what the
    console offers to treat as interchangeable)."""
    by_key: dict[tuple[str, tuple[int, int]], list[str]] = {}
    for o in scene.objects:
        by_key.setdefault((o.cls, o.size), []).append(o.id)
    return tuple(tuple(ids) for ids in by_key.values() if len(ids) > 1)


def count_assignments(scene: Scene) -> int:
    """How many assignments the groups allow (the product of the groups' factorials)."""
    return math.prod(math.factorial(len(g)) for g in scene.interchangeable)


def identity(scene: Scene) -> Assignment:
    return {o.id: o.id for o in scene.objects}


def assignments(scene: Scene) -> Iterator[Assignment]:
    """Every assignment, the identity first (groups in order, permutations in
    lexicographic order)."""
    base = identity(scene)
    groups = [list(g) for g in scene.interchangeable]
    for perms in itertools.product(*(itertools.permutations(g) for g in groups)):
        sigma = dict(base)
        for g, perm in zip(groups, perms):
            sigma.update(zip(g, perm))
        yield sigma


def relabel(scene: Scene, sigma: Assignment) -> Scene:
    """The scene whose goal is the goal under ``sigma``, with no groups left (a plan for
    it is a plan for ``scene`` that ends in ``sigma``)."""
    goals = {o.id: o.goal for o in scene.objects}
    new_goal: dict[str, Placement] = {}
    for slot, g in goals.items():
        filler = sigma.get(slot, slot)
        new_goal[filler] = g if g.on is None else Placement(on=sigma.get(g.on, g.on))
    objs = tuple(replace(o, goal=new_goal[o.id]) for o in scene.objects)
    return replace(scene, objects=objs, interchangeable=())


def moved(sigma: Assignment) -> Assignment:
    """Only the slots filled by another object than their own (what a report shows)."""
    return {s: o for s, o in sigma.items() if s != o}


def describe(sigma: Assignment) -> str:
    """``fork-2 in fork-1's place, fork-1 in fork-2's place`` (or ``as given``)."""
    swaps = moved(sigma)
    if not swaps:
        return "every object in its own goal"
    return ", ".join(f"{o} in {s}'s place" for s, o in sorted(swaps.items()))


def reached_assignment(
    scene: Scene, base: dict[str, str | None], table_pos: dict[str, tuple[int, int]]
) -> Assignment | None:
    """The assignment whose goal the arrangement (``base[i]``: what ``i`` stands on;
    ``table_pos``: the cells of the objects on the table) is, or None when it is none.

    Each slot has one candidate: for a table slot the group member on the table at the
    slot's cell (members share a footprint, so two cannot stand there), for a slot on
    ``t`` the member standing on the object filling ``t`` (one object per base). Slots
    are resolved from the table up; distinct slots get distinct objects, so the result
    is a permutation within each group."""
    group_of: dict[str, tuple[str, ...]] = {}
    for g in scene.interchangeable:
        for oid in g:
            group_of[oid] = g
    goals = {o.id: o.goal for o in scene.objects}
    sigma: Assignment = {}

    def fill(slot: str, depth: int = 0) -> str | None:
        if slot in sigma:
            return sigma[slot]
        if depth > len(goals):
            return None
        members = group_of.get(slot, (slot,))
        g = goals[slot]
        if g.on is None:
            at = (g.at[0], g.at[1]) if g.at is not None else None
            got = [m for m in members if base[m] is None and table_pos.get(m) == at]
        else:
            under = fill(g.on, depth + 1)
            if under is None:
                return None
            got = [m for m in members if base[m] == under]
        if len(got) != 1:
            return None
        sigma[slot] = got[0]
        return got[0]

    for slot in goals:
        if fill(slot) is None:
            return None
    return sigma
