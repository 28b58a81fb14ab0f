"""Every never-carried buffer priced at once (``planning.bound_buffers``): the buffer
point's terms are minimised exactly, and the DP stays below the optimum at every
reachable state of tiny scenes while beating the one-at-a-time tracking on some."""

import math
import random

import numpy as np
import pytest

from planning.bound import _dp_load, _dp_tracked, _Events, _events, lower_bound
from planning.bound_buffers import buffers_dp, weber
from planning.bound_load import LoadBound
from planning.problem import compile_problem
from planning.state import initial_state, remaining
from tests.planning.helpers import optimal_costs, sampled_states
from tools.bound_check import random_scene


def _plane_events(points: list[tuple[float, float]]) -> _Events:
    pts = np.asarray(points, dtype=float)
    dist = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    return _Events([tuple(q) for q in points], dist, dist[0], [], [], [], [], 0.0)


def _grid_min(points, step: float = 0.05) -> float:
    pts = np.asarray(points, dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    xs = np.arange(lo[0], hi[0] + step, step)
    ys = np.arange(lo[1], hi[1] + step, step)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    total = sum(np.hypot(gx - x, gy - y) for x, y in pts)
    return float(total.min())


def test_weber_of_known_shapes():
    tri = [(0.0, 0.0), (1.0, 0.0), (0.5, math.sqrt(3) / 2)]
    assert weber(_plane_events(tri), [0, 1, 2], plane=True) == pytest.approx(math.sqrt(3))
    obtuse = [(0.0, 0.0), (4.0, 0.0), (2.0, 0.5)]  # the least is at the obtuse corner
    assert weber(_plane_events(obtuse), [0, 1, 2], plane=True) == pytest.approx(
        2 * math.hypot(2.0, 0.5)
    )
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert weber(_plane_events(square), [0, 1, 2, 3], plane=True) == pytest.approx(2 * math.sqrt(2))
    inner = [(0.0, 0.0), (6.0, 0.0), (3.0, 5.0), (3.0, 1.5)]  # the last inside the others
    at_inner = sum(math.dist(inner[3], q) for q in inner[:3])
    assert weber(_plane_events(inner), [0, 1, 2, 3], plane=True) == pytest.approx(at_inner)


@pytest.mark.parametrize("count", [3, 4])
def test_weber_matches_a_fine_search_on_random_points(count):
    """Never above any point's sum (so a valid lower bound is not claimed too high), and
    within a grid step of the least sum found by searching the plane."""
    rng = random.Random(count)
    for _ in range(25):
        pts = [(rng.uniform(0, 4), rng.uniform(0, 4)) for _ in range(count)]
        value = weber(_plane_events(pts), list(range(count)), plane=True)
        search = _grid_min(pts)
        assert value <= search + 1e-9
        assert value >= search - 0.1 * count


@pytest.mark.parametrize(("seed", "stacking"), [(18, "ns"), (27, "ds"), (49, "ns")])
def test_tighter_than_tracking_one_buffer_at_a_time(seed, stacking):
    p = compile_problem(random_scene(seed, "stationary", 3), stacking)
    s = initial_state(p)
    rem = remaining(p, s)
    ev = _events(p, s, rem)
    others = max(_dp_tracked(ev), _dp_load(ev, LoadBound(p, s, rem, ev.never_carried)))
    assert buffers_dp(ev, plane=True) > others + 0.3
    opt = optimal_costs(p)[s.key][1]
    value = lower_bound(p).value
    assert p.c_pp * len(rem) + p.nu * others + 1e-3 < value <= opt + 1e-9


@pytest.mark.parametrize("mode", ["stationary", "mobile"])
def test_below_the_optimum_at_every_reachable_state(mode):
    """From sampled states of tiny scenes (any arm position and stack), under each
    stacking mode and either metric, the buffers DP is at most the exact cost-to-go."""
    checked = tighter = 0
    scenes = [(seed, random_scene(seed, mode, 3)) for seed in (18, 27, 49)]
    for p, s, opt in sampled_states(scenes, per=40):
        rem = remaining(p, s)
        ev = _events(p, s, rem)
        value = p.c_pp * len(rem) + p.nu * buffers_dp(ev, plane=mode == "stationary")
        assert value <= opt + 1e-9, (p.scene.name, p.stacking, s.key, value, opt)
        tighter += value > p.c_pp * len(rem) + p.nu * _dp_tracked(ev) + 1e-9
        checked += 1
    assert checked > 100 and tighter > 0
