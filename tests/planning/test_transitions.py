"""Property tests: random legal action sequences keep every invariant, and the
independent validator agrees with the planners' transition model."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planning.api import to_actions
from planning.catalogue import default_catalogue
from planning.freespace import occupancy
from planning.problem import compile_problem
from planning.scene import footprint_bounds
from planning.simulate import legal
from planning.state import Act, apply, initial_state, return_cost
from planning.validate import replay
from tests.planning.helpers import obj, tiny_scene

CLASSES = ["spoon", "apple", "mug", "bowl", "box", "pot", "basket", "paper-cup"]


def random_scene(seed: int, n: int):
    rng = np.random.default_rng(seed)
    H, W = 12, 12
    objs, placed = [], []
    for k in range(n):
        cls = CLASSES[int(rng.integers(len(CLASSES)))]
        size = (int(rng.integers(1, 4)), int(rng.integers(1, 4)))
        for _ in range(200):
            c = (int(rng.integers(0, H)), int(rng.integers(0, W)))
            b = footprint_bounds(c, size)
            if b[0] < 0 or b[2] < 0 or b[1] >= H or b[3] >= W:
                continue
            if any(not (b[1] < o[0] or o[1] < b[0] or b[3] < o[2] or o[3] < b[2]) for o in placed):
                continue
            placed.append(b)
            objs.append(obj(f"{cls}-{k}", cls, c, c, size=size))
            break
    return tiny_scene(objs, grid=(H, W))


def random_action(p, s, rng):
    H, W = p.grid
    for _ in range(50):
        i = int(rng.integers(p.n))
        if rng.random() < 0.4:
            a = Act("stack", i, on=int(rng.integers(p.n)))
        else:
            a = Act("move", i, to=(int(rng.integers(H)), int(rng.integers(W))))
        if legal(p, s, a):
            return a
    return None


def _root(s, k):
    while s.below[k] != -1:
        k = s.below[k]
    return k


def check_invariants(p, s):
    cat = default_catalogue()
    # one object per base, stable stacks, no cycles
    bases = [b for b in s.below if b != -1]
    assert len(bases) == len(set(bases))
    for i, b in enumerate(s.below):
        if b != -1:
            assert cat.can_stack(p.scene.objects[i].cls, p.scene.objects[b].cls)
        seen, k = set(), i
        while s.below[k] != -1:
            assert k not in seen
            seen.add(k)
            k = s.below[k]
        # carried objects share their root's cell
        assert s.pos[i] == s.pos[k]
    occ = occupancy(p.grid, s.pos, s.below, p.sizes)
    assert occ.max() <= 1  # no overlap (a stack takes the room of its widest member)
    roots = [i for i in range(p.n) if s.below[i] == -1]
    members = {r: [k for k in range(p.n) if _root(s, k) == r] for r in roots}
    table_area = sum(
        max(int(p.sizes[k][0]) for k in members[r]) * max(int(p.sizes[k][1]) for k in members[r])
        for r in roots
    )
    assert occ.sum() == table_area  # nothing off the table


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(2, 6),
    steps=st.integers(1, 25),
    stacking=st.sampled_from(["ds", "ss", "ns"]),
)
def test_random_sequences_keep_invariants(seed, n, steps, stacking):
    scene = random_scene(seed, n)
    p = compile_problem(scene, stacking)
    rng = np.random.default_rng(seed + 1)
    s = initial_state(p)
    acts, total = [], 0.0
    for _ in range(steps):
        a = random_action(p, s, rng)
        if a is None:
            break
        if stacking == "ss":
            assert s.above()[a.obj] == -1
        s, c = apply(p, s, a)
        acts.append(a)
        total += c
        check_invariants(p, s)
    rep = replay(scene, to_actions(p, acts), stacking=stacking, require_goal=False)
    assert abs(rep.cost - (total + return_cost(p, s))) < 1e-9
    final = rep.positions[-1] if rep.positions else None
    if final:
        assert all(final[oid] == s.pos[i] for i, oid in enumerate(scene.ids))


def test_a_wide_child_needs_room_for_the_whole_stack():
    """A spoon across a mug sticks out: the mug's stack takes the spoon's length, so the
    stack may not be built next to a neighbour it would reach, nor moved into a gap
    that only the mug fits."""
    scene = tiny_scene(
        [
            obj("spoon", "spoon", (1, 3), (1, 3), size=(1, 5)),
            obj("mug", "mug", (4, 4), (4, 4)),
            obj("pot", "pot", (4, 6), (4, 6)),
        ],
        grid=(6, 8),
    )
    p = compile_problem(scene, "ds")
    s = initial_state(p)
    assert not legal(p, s, Act("stack", 0, on=1))  # the spoon would reach over the pot
    s, _ = apply(p, s, Act("move", 1, to=(4, 2)))
    assert legal(p, s, Act("stack", 0, on=1))
    s, _ = apply(p, s, Act("stack", 0, on=1))
    assert not legal(p, s, Act("move", 1, to=(1, 6)))  # the spoon would hang off the table
    assert legal(p, s, Act("move", 1, to=(1, 3)))
    import pytest

    from planning.validate import PlanError

    with pytest.raises(PlanError, match="overlap 'pot'"):
        replay(scene, to_actions(p, [Act("stack", 0, on=1)]), require_goal=False)


def test_moving_a_base_carries_its_stack():
    scene = tiny_scene(
        [
            obj("spoon", "spoon", (0, 0), (0, 0)),
            obj("bowl", "bowl", (0, 2), (0, 2)),
            obj("box", "box", (2, 2), (2, 2)),
        ],
        grid=(4, 4),
    )
    p = compile_problem(scene, "ds")
    s = initial_state(p)
    s, _ = apply(p, s, Act("stack", 0, on=1))  # spoon into bowl
    s, _ = apply(p, s, Act("stack", 1, on=2))  # bowl (with spoon) onto box
    s, c = apply(p, s, Act("move", 2, to=(3, 0)))  # box carries both
    assert s.pos == ((3, 0), (3, 0), (3, 0))
    assert s.below == (1, 2, -1)
    # static stacking forbids moving a base that carries
    p_ss = compile_problem(scene, "ss")
    assert not legal(p_ss, s, Act("move", 2, to=(0, 0)))
    assert legal(p, s, Act("move", 2, to=(0, 0)))
