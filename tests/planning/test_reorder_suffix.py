"""Reordering replays a candidate only from its first changed action, after a cost-only
pre-check (issue 14: time per expansion at 100 objects). It must agree with the full
replay it replaced: on random reordered candidates, and in the plans it returns."""

import numpy as np
import pytest

from planning.generate import GenerateConfig, generate_scene
from planning.greedy import greedy_complete
from planning.problem import Problem, compile_problem
from planning.refine import EPS, prune, reorder
from planning.simulate import simulate, suffix_cost
from planning.state import Act, initial_state


def _reference_reorder(
    p: Problem, acts: list[Act], max_passes: int, widths: tuple[int, ...], two_opt: bool
) -> list[Act]:
    """The former reorder: a full replay of every candidate."""

    def cost(a: list[Act]) -> float | None:
        t = simulate(p, a)
        return None if t is None else t.total

    best = cost(acts)
    assert best is not None
    for _ in range(max_passes):
        improved = False
        for width in widths:
            for i in range(len(acts) - width + 1):
                block = acts[i : i + width]
                rest = acts[:i] + acts[i + width :]
                choice = None
                for j in range(len(rest) + 1):
                    if j == i:
                        continue
                    cand = rest[:j] + block + rest[j:]
                    c = cost(cand)
                    if c is not None and c < best - EPS:
                        best, choice = c, cand
                if choice is not None:
                    acts, improved = choice, True
        for i in range(len(acts) - 1 if two_opt else 0):
            for j in range(i + 2, len(acts) + 1):
                cand = acts[:i] + acts[i:j][::-1] + acts[j:]
                c = cost(cand)
                if c is not None and c < best - EPS:
                    acts, best, improved = cand, c, True
        if not improved:
            break
    return acts


def _plans(count: int) -> list[tuple[Problem, list[Act]]]:
    """Greedy first plans (often far from a good order) on generated scenes with catalogue
    footprints and start / goal stacks, stationary and mobile."""
    out = []
    cfgs = [
        GenerateConfig(phi=0.3, n=7, grid=(40, 40), stacks=True, class_sizes=True),
        GenerateConfig(phi=0.2, n=9, grid=(41, 81), mode="mobile", stacks=True, class_sizes=True),
    ]
    for k in range(count):
        cfg = cfgs[k % len(cfgs)]
        p = compile_problem(generate_scene(cfg, 5, k), "ds")
        acts = greedy_complete(p, initial_state(p), np.random.default_rng(k), noise=0.3)
        if acts is not None and len(acts) >= 4:
            out.append((p, acts))
    return out


def test_suffix_replay_agrees_with_the_full_replay_on_random_candidates():
    rng = np.random.default_rng(1)
    legal = illegal = 0
    for p, acts in _plans(8):
        trace = simulate(p, acts)
        assert trace is not None
        for _ in range(60):
            cand = list(acts)
            i, j = sorted(int(x) for x in rng.choice(len(acts) + 1, size=2, replace=False))
            if rng.random() < 0.5:
                cand[i:j] = cand[i:j][::-1]
            else:
                block = cand.pop(i)
                cand.insert(int(rng.integers(len(cand) + 1)), block)
            frm = next((k for k, (a, b) in enumerate(zip(acts, cand)) if a != b), len(acts))
            full = simulate(p, cand)
            got = suffix_cost(p, trace, cand, frm)
            if full is None:
                assert got is None
                illegal += 1
            else:
                assert got == pytest.approx(full.total, abs=1e-9)
                legal += 1
                # the pre-check's bound: not below it means None, whatever the legality
                assert suffix_cost(p, trace, cand, frm, bound=full.total - 1e-6) is None
                assert suffix_cost(p, trace, cand, frm, bound=full.total + 1e-6) is not None
    assert legal > 50 and illegal > 50, (legal, illegal)  # both kinds were exercised


@pytest.mark.parametrize("widths, two_opt", [((1,), False), ((1, 2), True)])
def test_reorder_returns_the_plans_of_the_full_replay(widths, two_opt):
    changed = 0
    for p, acts in _plans(6):
        want = _reference_reorder(p, acts, 2, widths, two_opt)
        got = reorder(p, acts, max_passes=2, widths=widths, two_opt=two_opt)
        assert got == want
        changed += got != acts
    assert changed >= 2  # reordering did something on these plans


def _reference_prune(p: Problem, acts: list[Act]) -> list[Act]:
    """The former single-removal loop of prune: a full replay of every candidate (the
    plans here have no two consecutive actions on one object, so the merge is a no-op)."""

    def cost(a: list[Act]) -> float | None:
        t = simulate(p, a)
        return None if t is None else t.total

    best = cost(acts)
    assert best is not None
    changed = True
    while changed:
        changed = False
        for k in range(len(acts)):
            cand = acts[:k] + acts[k + 1 :]
            c = cost(cand)
            if c is not None and c < best - EPS:
                acts, best, changed = cand, c, True
                break
    return acts


def test_prune_returns_the_plans_of_the_full_replay():
    changed = 0
    for p, acts in _plans(10):
        acts = [a for k, a in enumerate(acts) if k == 0 or acts[k - 1].obj != a.obj]
        if simulate(p, acts) is None:
            continue
        want = _reference_prune(p, acts)
        assert prune(p, acts) == want
        changed += want != acts
    assert changed >= 1


def test_later_moves_share_their_prefix_and_agree_with_suffix_cost_bit_for_bit():
    from planning.refine import _Later

    seen = {"none": 0, "cost": 0}
    for p, acts in _plans(8):
        trace = simulate(p, acts)
        assert trace is not None
        for width in (1, 2):
            for i in range(len(acts) - width + 1):
                block, rest = acts[i : i + width], acts[:i] + acts[i + width :]
                later = _Later(p, trace, i, rest)
                for j in range(i + 1, len(rest) + 1):
                    cand = rest[:j] + block + rest[j:]
                    # twice per j (no bound, then the plan's cost): the shared prefix
                    # must not advance twice
                    for bound in (float("inf"), trace.total):
                        want = suffix_cost(p, trace, cand, i, bound=bound)
                        got = later.cost(cand, block, j, bound)
                        assert got == want, (i, j, width)
                        seen["none" if want is None else "cost"] += 1
    assert seen["none"] > 50 and seen["cost"] > 50, seen
