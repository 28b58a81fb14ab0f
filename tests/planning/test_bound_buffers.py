"""Every never-carried buffer priced at once (``planning.bound_buffers``): the buffer
point's terms are minimised exactly, and the DP stays below the optimum at every
reachable state of tiny scenes while beating the one-at-a-time tracking on some."""

import dataclasses
import math
import random
from pathlib import Path

import numpy as np
import pytest

from planning.bound import _dp_load, _dp_tracked, _Events, _events, _with_load, lower_bound
from planning.bound_buffers import buffers_dp, weber
from planning.bound_load import LoadBound
from planning.problem import compile_problem
from planning.scene_io import load_scene
from planning.state import initial_state, remaining
from tests.planning.helpers import optimal_costs, sampled_states
from tools.bound_check import random_scene

DENSE_N4 = Path(__file__).parents[1] / "data" / "paper_phi0.5_g100.100_n4.jsonl"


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


def _without_rides(ev: _Events) -> _Events:
    """The same events with objects that may be carried priced as before the rides: two
    point events and one extra."""
    return dataclasses.replace(ev, rides=None)


@pytest.mark.parametrize(("mode", "seed"), [("stationary", 12), ("stationary", 37), ("mobile", 18)])
def test_objects_that_may_be_carried_are_priced_and_stay_below_the_optimum(mode, seed):
    """Scenes where an object that may stand on another must move twice: the rides and
    buffers of such objects are priced (above the old point events by at least one
    extra's worth here), and the shipped bound stays at or below the optimum."""
    p = compile_problem(random_scene(seed, mode, 3), "ds")
    s = initial_state(p)
    rem = remaining(p, s)
    ev = _events(p, s, rem)
    plane = mode == "stationary"
    assert any(ev.rides.parkable[i] and not ev.never_carried[i] for i in range(len(rem)))
    new, old = buffers_dp(ev, plane), buffers_dp(_without_rides(ev), plane)
    assert new > old + 0.9 * ev.cpp
    opt = optimal_costs(p)[s.key][1]
    assert p.c_pp * len(rem) + p.nu * new <= opt + 1e-9


@pytest.mark.parametrize("mode", ["stationary", "mobile"])
def test_rides_stay_below_the_optimum_at_every_reachable_state(mode):
    """From sampled states of tiny scenes chosen for objects that may be carried (any arm
    position and stack, some objects already at their goal, so that a base outside the
    objects to move occurs), the DPs with rides (this one, per branch set with the load
    bound, and ``_dp_tracked``) are at most the exact cost-to-go, and tighter than
    without them at some."""
    checked = tighter = 0
    scenes = [(seed, random_scene(seed, mode, 3)) for seed in (12, 37, 67, 18)]
    for p, s, opt in sampled_states(scenes, per=60, stackings=("ds",)):
        rem = remaining(p, s)
        ev = _events(p, s, rem)
        plane = mode == "stationary"
        value = buffers_dp(ev, plane)
        tracked = _dp_tracked(ev)  # the same rides, lighter (no revisit), up to 8 objects
        load = LoadBound(p, s, rem, ev.never_carried)
        joint = _with_load(ev, load, lambda o, ev=ev, plane=plane: buffers_dp(ev, plane, o))
        assert joint >= value - 1e-9
        for v in (value, tracked, joint):
            assert p.c_pp * len(rem) + p.nu * v <= opt + 1e-9, (p.scene.name, s.key, opt)
        tighter += value > buffers_dp(_without_rides(ev), plane) + 1e-9
        checked += 1
    assert checked > 150 and tighter >= 5


def test_the_one_buffer_dp_prices_rides_too():
    """``_dp_tracked`` (up to 8 objects) prices the buffer and the first placement of an
    object that may be carried, tighter than without on some of the authors' dense
    scenes; the shipped bound takes the larger of the two."""
    lifted = 0
    for k in range(10):
        p = compile_problem(load_scene(f"{DENSE_N4}#{k}", mode="stationary"), "ds")
        s = initial_state(p)
        rem = remaining(p, s)
        ev = _events(p, s, rem)
        with_rides, without = _dp_tracked(ev), _dp_tracked(_without_rides(ev))
        lifted += with_rides > without + 1.0
        tracked = dict(lower_bound(p).parts)["tracked"]
        assert tracked == pytest.approx(p.c_pp * len(rem) + p.nu * max(with_rides, without))
    assert lifted >= 2
