"""Exact ordering finds the cheapest interleaving (checked by brute force), and buffer
insertion never breaks or worsens a plan while it does find gains."""

from __future__ import annotations

import itertools

from planning.api import from_actions, plan, to_actions
from planning.astar import SearchConfig
from planning.generate import GenerateConfig, generate_scenes
from planning.insertion import improve_by_inserting, insertion_candidates
from planning.order import best_order
from planning.problem import compile_problem
from planning.simulate import simulate
from planning.state import Act
from planning.validate import validate

from .helpers import obj, tiny_scene, unrefined_mobile_plans


def interleavings(acts: list[Act]):
    """Every order of ``acts`` that keeps each object's own actions in order."""
    objs = [a.obj for a in acts]
    per = {o: [a for a in acts if a.obj == o] for o in set(objs)}
    for pattern in set(itertools.permutations(objs)):
        nxt = {o: iter(v) for o, v in per.items()}
        yield [next(nxt[o]) for o in pattern]


def test_best_order_equals_brute_force():
    cfg = GenerateConfig(phi=0.2, n=4, grid=(101, 201), mode="mobile")
    checked = gains = 0
    for scene in generate_scenes(cfg, 12, seed=11):
        p = compile_problem(scene, "ds")
        raw = plan(
            scene,
            "strap+ds",
            time_limit=5,
            seed=0,
            budget=10,
            refine=False,
            config=SearchConfig(refine_incumbents=False),
        )
        acts = from_actions(p, raw.plan.actions)
        if len(acts) > 7:
            continue
        costs = [t.total for t in (simulate(p, c) for c in interleavings(acts)) if t is not None]
        got = simulate(p, best_order(p, acts)).total
        assert abs(got - min(costs)) < 1e-9
        checked += 1
        gains += got < simulate(p, acts).total - 1e-9
    assert checked >= 8 and gains >= 2  # unrefined plans leave better orders to find


def test_best_order_puts_the_stack_before_its_base_travels():
    # a spoon beside a bowl, both going to the far side: stacked first, the spoon rides
    scene = tiny_scene(
        [obj("spoon", "spoon", (2, 2), (37, 40)), obj("bowl", "bowl", (2, 4), (37, 38))],
        grid=(40, 44),
    )
    p = compile_problem(scene, "ds")
    late = [
        Act("move", 1, to=p.goal_pos[1]),
        Act("stack", 0, on=1),
        Act("move", 0, to=p.goal_pos[0]),
    ]
    ordered = best_order(p, late)
    assert ordered == [late[1], late[0], late[2]]
    assert simulate(p, ordered).total < simulate(p, late).total - 0.5


def test_best_order_keeps_a_plan_it_cannot_beat():
    scene = tiny_scene([obj("apple", "apple", (2, 2), (30, 30))], grid=(40, 44))
    p = compile_problem(scene, "ds")
    acts = [Act("move", 0, to=(10, 10)), Act("move", 0, to=(20, 20)), Act("move", 0, to=(30, 30))]
    assert best_order(p, acts) is acts


def test_insertion_adds_one_buffer_before_a_later_action_of_the_same_object():
    scene = tiny_scene(
        [obj("apple", "apple", (2, 2), (30, 30)), obj("box", "box", (30, 2), (2, 30))],
        grid=(40, 44),
    )
    p = compile_problem(scene, "ds")
    acts = [Act("move", 1, to=(20, 20)), Act("move", 0, to=(30, 30)), Act("move", 1, to=(2, 30))]
    cands = list(insertion_candidates(p, acts, simulate(p, acts)))
    assert cands
    for k, cand in cands:
        assert len(cand) == len(acts) + 1
        assert cand[:k] + cand[k + 1 :] == acts  # exactly one action added, before action k
        o = cand[k].obj
        assert o != acts[k].obj and any(a.obj == o for a in cand[k + 1 :])  # a buffer, left again
        if cand[k].kind == "stack":
            assert p.can_stack[o, cand[k].on]
    assert any(cand[k].kind == "move" for k, cand in cands)


def test_insertion_is_never_worse_always_valid_and_finds_gains():
    gains = 0
    for scene, p, acts in unrefined_mobile_plans(n=6, count=4, seed=3):
        better = improve_by_inserting(p, acts)
        before, after = simulate(p, acts).total, simulate(p, better).total
        assert after <= before + 1e-9
        assert abs(validate(scene, to_actions(p, better)) - after) < 1e-9
        gains += after < before - 1e-6
    assert gains
