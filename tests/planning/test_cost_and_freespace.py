"""Metrics (true ring, the authors' ring) and the summed-area free-space query."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planning.cost import EuclideanMetric, PaperRingMetric, RingMetric
from planning.freespace import (
    chain_extents,
    fits_among,
    is_free,
    occupancy,
    summed_area,
    valid_centres,
)


def test_ring_projection_and_tie_order():
    r = RingMetric(100, 200)
    assert r.P == 2 * 99 + 2 * 199
    assert r.index((0, 50)) == 50  # top edge
    assert r.index((10, 199)) == 199 + 10  # right edge
    assert r.index((99, 150)) == 199 + 99 + 49  # bottom edge
    assert r.index((60, 0)) == r.P - 60  # left edge
    assert r.edge(5, 5) == 0  # tie between x = 0 and y = 0: the x = 0 edge wins
    assert r.d((0, 0), (0, 10)) == 10
    assert r.d((0, 5), (5, 0)) == 10  # across the corner, the short way


def test_authors_ring_is_one_cell_off_on_bottom_and_left():
    t, a = RingMetric(100, 100), PaperRingMetric(100, 100)
    assert a.index((99, 40)) == t.index((99, 40)) + 1
    assert a.index((50, 0)) == t.index((50, 0)) + 1
    assert a.index((0, 40)) == t.index((0, 40)) and a.index((40, 99)) == t.index((40, 99))


@settings(max_examples=100, deadline=None)
@given(
    st.tuples(st.integers(0, 29), st.integers(0, 49)),
    st.tuples(st.integers(0, 29), st.integers(0, 49)),
    st.tuples(st.integers(0, 29), st.integers(0, 49)),
)
def test_ring_is_a_metric(a, b, c):
    r = RingMetric(30, 50)
    assert r.d(a, b) == r.d(b, a) and r.d(a, a) == 0
    assert r.d(a, c) <= r.d(a, b) + r.d(b, c) + 1e-9
    pts = np.array([b, c])
    assert np.allclose(r.d_many(a, pts), [r.d(a, b), r.d(a, c)])
    e = EuclideanMetric()
    assert np.allclose(e.d_many(a, pts), [e.d(a, b), e.d(a, c)])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 5), st.integers(1, 5))
def test_summed_area_matches_brute_force(seed, sx, sy):
    rng = np.random.default_rng(seed)
    occ = (rng.random((12, 15)) < 0.15).astype(np.int16)
    mask = valid_centres(summed_area(occ), (sx, sy))
    for x in range(12):
        for y in range(15):
            assert mask[x, y] == is_free(occ, (x, y), (sx, sy))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000))
def test_rectangle_test_matches_occupancy_grid(seed):
    """fits_among (rectangle tests) answers like is_free on the occupancy grid, stacks and
    footprints of several sizes included."""
    rng = np.random.default_rng(seed)
    n, grid = 6, (14, 17)
    sizes = rng.integers(1, 6, size=(n, 2))
    pos = [tuple(int(v) for v in rng.integers(0, 14, size=2)) for _ in range(n)]
    below = [-1] * n
    below[1] = 0  # object 1 stands on 0: its stack is 0's, and it covers nothing itself
    ext = chain_extents(below, sizes)
    for i in (0, 2, 3):
        occ = occupancy(grid, pos, below, sizes, exclude=i, extents=ext)
        for x in range(grid[0]):
            for y in range(grid[1]):
                assert fits_among(grid, pos, below, ext, i, (x, y)) == is_free(occ, (x, y), ext[i])
