"""Carry insertion: it finds the ride a direct plan misses, and never breaks a plan."""

from __future__ import annotations

from planning.api import to_actions
from planning.carry import carry_candidates, improve_by_carrying
from planning.problem import compile_problem
from planning.simulate import simulate
from planning.state import Act
from planning.validate import validate

from .helpers import obj, tiny_scene, unrefined_mobile_plans


def _pair_scene(mode: str = "stationary"):
    # a spoon beside a bowl, both going to the far side of the table, side by side
    objs = [obj("spoon", "spoon", (2, 2), (37, 40)), obj("bowl", "bowl", (2, 4), (37, 38))]
    return tiny_scene(objs, grid=(40, 44), mode=mode)


def test_a_ride_beats_two_separate_trips_and_stays_valid():
    for mode in ("stationary", "mobile"):
        scene = _pair_scene(mode)
        p = compile_problem(scene, "ds")
        direct = [Act("move", 0, to=p.goal_pos[0]), Act("move", 1, to=p.goal_pos[1])]
        before = simulate(p, direct).total
        better = improve_by_carrying(p, direct)
        after = simulate(p, better).total
        assert after < before - 1e-6
        assert Act("stack", 0, on=1) in better  # the spoon rides in the bowl
        assert abs(validate(scene, to_actions(p, better)) - after) < 1e-9


def test_no_ride_under_static_or_no_stacking():
    scene = _pair_scene()
    for stacking in ("ss", "ns"):
        p = compile_problem(scene, stacking)
        direct = [Act("move", 0, to=p.goal_pos[0]), Act("move", 1, to=p.goal_pos[1])]
        assert improve_by_carrying(p, direct) == direct


def test_candidates_keep_every_other_action_and_add_exactly_one_ride():
    scene = _pair_scene()
    p = compile_problem(scene, "ds")
    acts = [
        Act("move", 1, to=(20, 20)),
        Act("move", 0, to=p.goal_pos[0]),
        Act("move", 1, to=p.goal_pos[1]),
    ]
    cands = carry_candidates(p, acts, 1, 1)
    assert cands
    for frm, cand in cands:
        assert cand[:frm] == acts[:frm]
        assert cand.count(Act("stack", 0, on=1)) == 1
        assert [a for a in cand if a.obj == 1] == [a for a in acts if a.obj == 1]


def test_lookahead_is_never_worse_and_always_valid():
    gains = 0
    for scene, p, acts in unrefined_mobile_plans(n=5, count=3, seed=4, planner="strap"):
        plain = improve_by_carrying(p, acts)
        deep = improve_by_carrying(p, acts, lookahead=5)
        c_plain, c_deep = simulate(p, plain).total, simulate(p, deep).total
        assert c_deep <= c_plain + 1e-9 <= simulate(p, acts).total + 1e-9
        assert abs(validate(scene, to_actions(p, deep)) - c_deep) < 1e-9
        gains += c_deep < simulate(p, acts).total - 1e-6
    assert gains  # the no-stacking plans of mobile scenes leave rides to find
