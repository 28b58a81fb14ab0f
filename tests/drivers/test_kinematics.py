"""Delta kinematics: forward and inverse are exact inverses over the workspace."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.kinematics import DeltaGeometry, forward, inverse
from drivers.profile import default_profile

PROFILE = default_profile()
G = PROFILE.geometry


@settings(max_examples=300, deadline=None)
@given(st.floats(-500, 500), st.floats(-500, 500), st.floats(-1250, -800))
def test_inverse_then_forward_returns_the_point(x, y, z):
    ang = inverse(G, x, y, z)
    if np.all(np.isfinite(ang)):
        np.testing.assert_allclose(forward(G, ang), [x, y, z], atol=1e-6)


@settings(max_examples=300, deadline=None)
@given(st.floats(-50, 90), st.floats(-50, 90), st.floats(-50, 90))
def test_forward_then_inverse_returns_the_angles(a, b, c):
    p = forward(G, [a, b, c])
    if np.all(np.isfinite(p)):
        np.testing.assert_allclose(inverse(G, *p), [a, b, c], atol=1e-6)


def test_symmetric_point_gives_equal_angles_and_known_height():
    ang = inverse(G, 0.0, 0.0, -1000.0)
    assert np.allclose(ang, ang[0])
    # equal angles theta put the effector on the axis: check one value by hand.
    g = DeltaGeometry(400, 100, 500, 1100, tool_offset=0)
    th = np.radians(30.0)
    r = (400 - 100) / (2 * np.sqrt(3)) + 500 * np.cos(
        th
    )  # horizontal elbow-to-effector-joint offset
    z = -500 * np.sin(th) - np.sqrt(1100**2 - r**2)
    np.testing.assert_allclose(forward(g, [30.0, 30.0, 30.0]), [0, 0, z], atol=1e-9)


def test_far_point_is_unreachable():
    assert np.isnan(inverse(G, 3000.0, 0.0, -1000.0)).any()


def test_arrays_vectorise():
    pts = np.array([[0, 0, -1000], [100, -200, -1100], [5000, 0, -1000]], float)
    ang = inverse(G, pts[:, 0], pts[:, 1], pts[:, 2])
    assert ang.shape == (3, 3)
    assert np.all(np.isfinite(ang[:2])) and np.isnan(ang[2]).any()
    np.testing.assert_allclose(forward(G, ang[:2]), pts[:2], atol=1e-6)
