"""The planner's fast paths give the same numbers as the plain formulas (issue 14)."""

import numpy as np
import pytest

from planning.cost import PaperRingMetric, RingMetric
from planning.problem import compile_problem
from planning.simulate import simulate, suffix_cost
from planning.state import Act, State, at_goal, carried_by, initial_state, is_goal
from tests.planning.helpers import obj, tiny_scene


def test_ring_lookup_table_equals_the_formula():
    for metric in (RingMetric(7, 11), PaperRingMetric(7, 11)):
        xs, ys = np.meshgrid(np.arange(7), np.arange(11), indexing="ij")
        pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
        assert (metric.index_many(pts) == metric._positions(pts)).all()
        assert all(
            metric.index((int(x), int(y))) == v for (x, y), v in zip(pts, metric.index_many(pts))
        )
        off = np.array([[-1, 3], [7, 0]])
        assert (metric.index_many(off) == metric._positions(off)).all()
        a = (2, 3)
        assert np.allclose(metric.d_many(a, pts), [metric.d(a, (int(x), int(y))) for x, y in pts])


def _stacked_scene():
    return tiny_scene(
        [
            obj("box", "box", (0, 0), (2, 3)),
            obj("bowl", "bowl", "box", (0, 3)),
            obj("apple", "apple", "bowl", "bowl"),
        ]
    )


def test_goal_test_and_carried_by_match_their_definitions():
    p = compile_problem(_stacked_scene(), "ds")
    s = initial_state(p)
    assert carried_by(s, 0) == [0, 1, 2] and carried_by(s, 1) == [1, 2] and carried_by(s, 2) == [2]
    goal = State(pos=((2, 3), (0, 3), (0, 3)), below=(-1, -1, 1), arm=(0, 3))
    for st in (s, goal):
        assert is_goal(p, st) == all(at_goal(p, st, i) for i in range(p.n))
    assert is_goal(p, goal)


def test_cost_only_precheck_equals_the_replay():
    p = compile_problem(_stacked_scene(), "ds")
    acts = [Act("move", 0, to=(2, 3)), Act("move", 1, to=(0, 3))]
    trace = simulate(p, acts)
    assert trace is not None
    assert suffix_cost(p, trace, acts, 1) == pytest.approx(trace.total, abs=1e-12)
    assert suffix_cost(p, trace, acts, 0, bound=trace.total) is None  # not below the bound
