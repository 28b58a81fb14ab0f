"""The quadrant certificate is sound (checked by exhaustive search) and catches the
paper's infeasible dense scenes at once."""

from planning import load_scene, plan
from planning.feasibility import infeasibility_reason
from planning.problem import compile_problem
from planning.state import apply, initial_state, is_goal
from tests.planning.helpers import obj, successors, tiny_scene

N4 = "tests/data/paper_phi0.5_g100.100_n4.jsonl"


def reachable_goal(p) -> bool:
    start = initial_state(p)
    seen, stack = {start.key}, [start]
    while stack:
        s = stack.pop()
        if is_goal(p, s):
            return True
        for a in successors(p, s):
            s2, _ = apply(p, s, a)
            k = (s2.pos, s2.below)  # the arm does not matter for reachability
            if k not in seen:
                seen.add(k)
                stack.append(s2)
    return False


def four_fruit(goals):
    starts = [(1, 1), (1, 6), (6, 1), (6, 6)]
    classes = ["apple", "pear", "banana", "apple"]
    return tiny_scene(
        [obj(f"o{k}", classes[k], starts[k], goals[k], size=(3, 3)) for k in range(4)], grid=(8, 8)
    )


def test_certificate_matches_exhaustive_search():
    swapped = four_fruit([(1, 6), (1, 1), (6, 1), (6, 6)])  # o0 and o1 trade quadrants
    p = compile_problem(swapped, "ds")
    assert infeasibility_reason(p) is not None
    assert not reachable_goal(p)
    shifted = four_fruit([(2, 2), (1, 5), (5, 1), (6, 5)])  # everyone stays in its quadrant
    p = compile_problem(shifted, "ds")
    assert infeasibility_reason(p) is None
    assert reachable_goal(p)


def test_certificate_needs_no_stacking():
    scene = four_fruit([(1, 6), (1, 1), (6, 1), (6, 6)])
    objs = list(scene.objects)
    objs[3] = obj("o3", "box", (6, 6), (6, 6), size=(3, 3))  # fruit may stand on a box
    p = compile_problem(tiny_scene(objs, grid=(8, 8)), "ds")
    assert infeasibility_reason(p) is None
    assert infeasibility_reason(compile_problem(tiny_scene(objs, grid=(8, 8)), "ns")) is not None


def test_paper_dense_scenes():
    for k in (0, 1, 6, 8, 29):
        r = plan(load_scene(f"{N4}#{k}"), "strap+ds", time_limit=5)
        assert not r.solved and r.message.startswith("provably infeasible") and r.seconds < 1
    # scene 20 needs the knife stacked out of the way first
    r = plan(load_scene(f"{N4}#20"), "strap+ds", time_limit=30, budget=20, seed=0)
    assert r.solved


def three_in_a_row(goals):
    """Three 2 x 2 fruit on a 3 x 7 table: no two fit side by side (2 + 2 > 3) and the
    free length 7 - 6 = 1 is shorter than any of them."""
    starts = [(1, 1), (1, 3), (1, 5)]
    classes = ["apple", "pear", "banana"]
    objs = [obj(f"o{k}", classes[k], starts[k], goals[k], size=(2, 2)) for k in range(3)]
    return tiny_scene(objs, grid=(3, 7))


def test_corridor_certificate_matches_exhaustive_search():
    swapped = three_in_a_row([(1, 3), (1, 1), (1, 5)])  # o0 and o1 trade places in the row
    p = compile_problem(swapped, "ds")
    reason = infeasibility_reason(p)
    assert reason is not None and "row" in reason
    assert not reachable_goal(p)
    kept = three_in_a_row([(2, 1), (2, 3), (1, 6)])  # every object moves, the order stays
    p = compile_problem(kept, "ds")
    assert infeasibility_reason(p) is None
    assert reachable_goal(p)


def test_corridor_certificate_needs_its_conditions():
    # a wider table: two objects fit side by side, so they can pass each other
    objs = [
        obj(f"o{k}", c, s, g, size=(2, 2))
        for k, (c, s, g) in enumerate(
            [("apple", (1, 1), (1, 3)), ("pear", (1, 3), (1, 1)), ("banana", (1, 5), (1, 5))]
        )
    ]
    p = compile_problem(tiny_scene(objs, grid=(4, 7)), "ds")
    assert infeasibility_reason(p) is None
    assert reachable_goal(p)
    # a fruit that may stand on a box leaves the row: no certificate
    scene = three_in_a_row([(1, 3), (1, 1), (1, 5)])
    objs = list(scene.objects)
    objs[2] = obj("o2", "box", (1, 5), (1, 5), size=(2, 2))
    assert infeasibility_reason(compile_problem(tiny_scene(objs, grid=(3, 7)), "ds")) is None
