"""The rectangle-test ``stack_fits_many`` and the one-base ``is_valid_base`` give the same
answers as the occupancy-grid check they replace (issue 14: the first plan at 100
objects), on random states of generated scenes with catalogue footprints and stacks."""

import numpy as np

from planning.expansion import expand, is_valid_base, valid_bases
from planning.freespace import is_free
from planning.generate import GenerateConfig, generate_scene
from planning.problem import Problem, compile_problem
from planning.simulate import legal
from planning.state import State, apply, extents_of, initial_state, root_of, stack_fits_many


def _grid_stack_fits(p: Problem, s: State, i: int, j: int) -> bool:
    """The former check: paint every other table-level stack into a grid, then ask
    whether the grown footprint of ``j``'s root is free there."""
    if not p.wide_children:
        return True
    ext = extents_of(p, s)
    r = root_of(s, j)
    grown = np.maximum(ext[r], ext[i])
    if (grown <= ext[r]).all():
        return True
    below = list(s.below)
    below[i] = -2
    occ = np.zeros(p.grid, dtype=np.int16)
    for k in range(p.n):
        if k == r or below[k] != -1:
            continue
        sx, sy = ext[k]
        x0, y0 = s.pos[k][0] - sx // 2, s.pos[k][1] - sy // 2
        occ[max(x0, 0) : x0 + sx, max(y0, 0) : y0 + sy] += 1
    return is_free(occ, s.pos[r], grown)


def _random_states(p: Problem, rng: np.random.Generator, walks: int, steps: int) -> list[State]:
    """States along random walks of legal sampled actions from the start."""
    out = []
    for _ in range(walks):
        s = initial_state(p)
        for _ in range(steps):
            acts = [a for a in expand(p, s, rng, 4) if legal(p, s, a)]
            if not acts:
                break
            s, _ = apply(p, s, acts[int(rng.integers(len(acts)))])
            out.append(s)
    return out


def test_stack_fits_many_and_is_valid_base_agree_with_the_grid_check():
    rng = np.random.default_rng(0)
    seen = {True: 0, False: 0}  # outcomes of the grown-footprint test itself
    for seed, (phi, n, grid) in enumerate([(0.3, 8, (40, 40)), (0.35, 12, (50, 50))]):
        for index in range(3):
            cfg = GenerateConfig(phi=phi, n=n, grid=grid, stacks=True, class_sizes=True)
            p = compile_problem(generate_scene(cfg, seed, index), "ds")
            assert p.wide_children
            for s in _random_states(p, rng, walks=3, steps=8):
                ext = extents_of(p, s)
                above = list(s.above())
                for i in range(p.n):
                    bases = list(range(p.n))
                    got = stack_fits_many(p, s, i, bases, ext)
                    want = [_grid_stack_fits(p, s, i, j) for j in bases]
                    assert got == want, (seed, index, s, i)
                    for j in bases:
                        r = root_of(s, j)
                        if not (np.maximum(ext[r], ext[i]) <= ext[r]).all():
                            seen[want[j]] += 1
                    vb = valid_bases(p, s, i, above)
                    assert [j for j in range(-1, p.n) if is_valid_base(p, s, i, j, above)] == vb
    # the samples reach both outcomes of the costly branch, so the comparison means something
    assert seen[True] > 20 and seen[False] > 20, seen
