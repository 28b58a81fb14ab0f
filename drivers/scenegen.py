"""Seeded scenes that need dynamic buffers, each with a hand-built plan.

The plan is written first and the goal is where it leaves the objects, so every scene
exercises the three things the stand-in must get physically right: a stack is built
(sometimes three high), the base is carried with the stack riding on it, and the stack
is taken apart again (some stacks stay in the goal). Plans are checked with
``planning.validate`` before use.
"""

from __future__ import annotations

import contextlib
import random
from dataclasses import dataclass

from planning.catalogue import Catalogue, default_catalogue
from planning.plan import Action
from planning.scene import Placement, Scene, SceneObject
from planning.validate import validate

PRIMARY = ("box", "basket", "pot")
SECONDARY = ("bowl", "mug", "paper-cup")
LOW = ("fork", "spoon", "knife")
HIGH = ("apple", "pear", "banana")
GAP = 0.04  # m between footprints (room for the fingers)
EDGE = 0.03  # m from the table edge


@dataclass
class BufferTask:
    scene: Scene
    actions: list[Action]
    features: dict[str, int]  # stacks built, carried moves, unstacks, start stacks


class _Table:
    """Free-space bookkeeping in metres for table-level stacks (their widest member)."""

    def __init__(self, size: float, rng: random.Random) -> None:
        self.size = size
        self.rng = rng
        self.spots: dict[str, tuple[float, float, float, float]] = {}  # id -> x, y, half-x, half-y

    def fits(self, x, y, hx, hy, ignore=()) -> bool:
        if x - hx < EDGE or y - hy < EDGE or x + hx > self.size - EDGE or y + hy > self.size - EDGE:
            return False
        for oid, (ox, oy, ohx, ohy) in self.spots.items():
            if oid in ignore:
                continue
            if abs(x - ox) < hx + ohx + GAP and abs(y - oy) < hy + ohy + GAP:
                return False
        return True

    def free(
        self, hx, hy, ignore=(), far_from=None, tries: int = 4000
    ) -> tuple[float, float] | None:
        best = None
        for _ in range(tries):
            x = round(self.rng.uniform(hx + EDGE, self.size - hx - EDGE), 2)
            y = round(self.rng.uniform(hy + EDGE, self.size - hy - EDGE), 2)
            if not self.fits(x, y, hx, hy, ignore):
                continue
            if far_from is None:
                return (x, y)
            d = abs(x - far_from[0]) + abs(y - far_from[1])
            if best is None or d > best[0]:
                best = (d, (x, y))
            if d > 0.5 * self.size:
                return (x, y)
        return None if best is None else best[1]


def _half(cat: Catalogue, cls: str) -> tuple[float, float]:
    fp = cat.get(cls).footprint
    return fp[0] / 2, fp[1] / 2


def buffer_task(seed: int, catalogue: Catalogue | None = None, size: float = 1.0) -> BufferTask:
    """One scene + plan; raises RuntimeError if the random layout leaves no room (the
    caller moves on to the next seed)."""
    cat = catalogue or default_catalogue()
    rng = random.Random(seed)
    res = 0.01
    prim = rng.sample(PRIMARY, rng.choice((1, 2)))
    sec = rng.sample(SECONDARY, rng.choice((1, 2)))
    small = rng.sample(LOW, rng.choice((1, 2))) + rng.sample(HIGH, rng.choice((0, 1)))
    classes = prim + sec + small
    ids = {c: f"{c}-1" for c in classes}
    table = _Table(size, rng)
    # Widest member of each table-level stack decides its spot.
    width: dict[str, tuple[float, float]] = {ids[c]: _half(cat, c) for c in classes}
    start_at: dict[str, tuple[float, float]] = {}
    start_on: dict[str, str] = {}
    on: dict[str, str | None] = {}
    pos: dict[str, tuple[float, float]] = {}

    def stack_half(root: str) -> tuple[float, float]:
        hx, hy = width[root]
        cur = root
        while True:
            top = next((k for k, b in on.items() if b == cur), None)
            if top is None:
                return hx, hy
            hx, hy = max(hx, width[top][0]), max(hy, width[top][1])
            cur = top

    # Start: everything on the table, except (sometimes) one low-mass item already in a
    # secondary base, so the plan has to take a stack apart that it did not build.
    order = list(classes)
    rng.shuffle(order)
    if rng.random() < 0.5:
        lo = [c for c in small if c in LOW]
        if lo:
            start_on[ids[lo[0]]] = ids[sec[0]]
    for c in sorted(order, key=lambda c: -max(_half(cat, c))):
        oid = ids[c]
        if oid in start_on:
            continue
        hx, hy = stack_half(oid) if any(b == oid for b in start_on.values()) else width[oid]
        if oid in start_on.values():
            top = next(k for k, b in start_on.items() if b == oid)
            hx, hy = max(hx, width[top][0]), max(hy, width[top][1])
        spot = table.free(hx, hy)
        if spot is None:
            raise RuntimeError(f"seed {seed}: no room for {oid}")
        table.spots[oid] = (*spot, hx, hy)
        start_at[oid] = spot
        pos[oid] = spot
        on[oid] = None
    for child, base in start_on.items():
        on[child] = base
    actions: list[Action] = []
    feats = {"stacks built": 0, "carried moves": 0, "unstacks": 0, "start stacks": len(start_on)}

    def root_of(oid: str) -> str:
        while (b := on[oid]) is not None:
            oid = b
        return oid

    def top_of(oid: str) -> str | None:
        return next((k for k, b in on.items() if b == oid), None)

    def move(oid: str, far: bool = True) -> None:
        old_root = root_of(oid)
        if on[oid] is None:
            table.spots.pop(oid, None)
        hx, hy = stack_half(oid)
        spot = table.free(hx, hy, far_from=pos.get(old_root) if far else None)
        if spot is None:
            raise RuntimeError(f"seed {seed}: no free spot for {oid}")
        base = on[oid]
        if base is not None:
            feats["unstacks"] += 1
            on[oid] = None
            r = root_of(base)
            table.spots[r] = (*pos[r], *stack_half(r))
        if top_of(oid) is not None:
            feats["carried moves"] += 1
        on[oid] = None
        pos[oid] = spot
        table.spots[oid] = (*spot, hx, hy)
        actions.append(
            Action("move", oid, to=(int(round(spot[0] / res)), int(round(spot[1] / res))))
        )

    def stack(oid: str, base: str) -> None:
        if on[oid] is None:
            table.spots.pop(oid, None)
        else:
            feats["unstacks"] += 1
        on[oid] = base
        r = root_of(base)
        table.spots[r] = (*pos[r], *stack_half(r))
        feats["stacks built"] += 1
        actions.append(Action("stack", oid, on=base))

    # 1. take apart the start stack (the child moves away, or straight into a buffer)
    P = ids[prim[0]]
    for child in list(start_on):
        if rng.random() < 0.5 and cat.can_stack(child.rsplit("-", 1)[0], prim[0]):
            stack(child, P)
        else:
            move(child)
    # 2. build a buffer on the primary base: secondary (maybe carrying a utensil) or a fruit
    S = ids[sec[0]]
    lows = [ids[c] for c in small if c in LOW and on[ids[c]] is None]
    highs = [ids[c] for c in small if c in HIGH]
    if top_of(P) is None:
        if lows and rng.random() < 0.6 and top_of(S) is None:
            stack(lows[0], S)  # utensil into the bowl/cup...
            stack(S, P)  # ...and the bowl/cup, utensil riding, onto the base: three high
        elif highs and rng.random() < 0.5:
            stack(highs[0], P)
        else:
            stack(S, P)
    # 3. carry the whole stack across the table by moving its base
    move(P)
    # 4. take it apart again (partly: some stacks stay in the goal)
    upper = top_of(P)
    if upper is not None and rng.random() < 0.75:
        uppermost = top_of(upper)
        if uppermost is not None and rng.random() < 0.5:
            move(uppermost)
        else:
            move(upper)
    # 5. a second primary base (if any) takes something, and one plain move
    if len(prim) > 1:
        Q = ids[prim[1]]
        loose = [
            o
            for o in ids.values()
            if on[o] is None
            and o not in (P, Q)
            and top_of(o) is None
            and cat.can_stack(o.rsplit("-", 1)[0], prim[1])
        ]
        if loose and top_of(Q) is None:
            stack(rng.choice(loose), Q)
            move(Q)
    movable = [o for o in ids.values() if on[o] is None and top_of(o) is None]
    if movable:
        move(rng.choice(movable), far=False)

    objects = []
    for c in classes:
        oid = ids[c]
        fp = cat.get(c).footprint
        cells = (max(1, int(round(fp[0] / res))), max(1, int(round(fp[1] / res))))
        sp = (
            Placement(on=start_on[oid])
            if oid in start_on
            else Placement(
                at=(int(round(start_at[oid][0] / res)), int(round(start_at[oid][1] / res)))
            )
        )
        gp = (
            Placement(on=on[oid])
            if on[oid] is not None
            else Placement(at=(int(round(pos[oid][0] / res)), int(round(pos[oid][1] / res))))
        )
        objects.append(SceneObject(id=oid, cls=c, size=cells, start=sp, goal=gp))
    n = int(round(size / res))
    scene = Scene(
        name=f"buffers-{seed}", grid=(n, n), objects=tuple(objects), resolution=res, bodies=True
    )
    validate(scene, actions, catalogue=cat)
    return BufferTask(scene, actions, feats)


def buffer_tasks(count: int, seed: int = 0, catalogue: Catalogue | None = None) -> list[BufferTask]:
    """``count`` tasks from consecutive seeds (skipping layouts with no room)."""
    out: list[BufferTask] = []
    k = 0
    while len(out) < count:
        with contextlib.suppress(RuntimeError):
            out.append(buffer_task(seed * 100003 + k, catalogue))
        k += 1
        if k > 50 * count + 100:
            raise RuntimeError(f"could not lay out {count} buffer scenes from seed {seed}")
    return out
