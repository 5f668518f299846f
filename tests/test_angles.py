import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tsfmpc import wrap_angle


@pytest.mark.parametrize(
    ("a", "expected"),
    [
        (np.pi, np.pi),
        (-np.pi, np.pi),  # the interval is half-open: (-pi, pi]
        (np.nextafter(-np.pi, 0.0), np.nextafter(-np.pi, 0.0)),
        (np.finfo(float).eps, np.finfo(float).eps),
        (-np.finfo(float).eps, -np.finfo(float).eps),
        (0.0, 0.0),
        (10 * np.pi, 0.0),
        (3 * np.pi, np.pi),
        (-3 * np.pi, np.pi),
    ],
)
def test_wrap_angle_edges(a, expected):
    # 10 pi and 3 pi carry the representation error of pi times 10 or 3
    # (~4 ulp of 10 pi); values inside the interval must pass through exactly.
    atol = 0.0 if -np.pi < a <= np.pi else 1e-14
    np.testing.assert_allclose(wrap_angle(a), expected, rtol=0, atol=atol)


@given(st.floats(-1e6, 1e6), st.integers(-5, 5))
def test_wrap_angle_range_and_periodicity(a, k):
    w = wrap_angle(a)
    assert -np.pi < w <= np.pi
    # sin/cos are preserved; the error grows with |a| through the rounding of a
    # itself (|a| * eps), hence the scale-aware tolerance.
    tol = 4e-16 * max(1.0, abs(a)) + 1e-15
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=tol * 4)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=tol * 4)
    if abs(a) < 100:
        np.testing.assert_allclose(
            np.cos(wrap_angle(a + 2 * np.pi * k)), np.cos(w), atol=1e-13
        )


def test_wrap_angle_vectorized_and_shape():
    a = np.linspace(-20, 20, 24).reshape(2, 3, 4)
    w = wrap_angle(a)
    assert w.shape == a.shape
    np.testing.assert_array_equal(w, np.stack([wrap_angle(x) for x in a]))
