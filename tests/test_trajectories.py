"""References: analytic feed-forward, user curves, splines, refused headings."""

import numpy as np
import pytest

from tsfmpc import (
    ReferenceSample,
    circle,
    figure_eight,
    from_curve,
    from_waypoints,
    limacon,
    line,
    tracking_error,
    unicycle,
)

T = np.linspace(0.0, 30.0, 3001)


def finite_difference_pose_rate(ref, t, d=1e-5):
    qp, qm = ref(t + d).q, ref(t - d).q
    dq = (qp - qm) / (2 * d)
    dq[..., 2] = np.angle(np.exp(1j * (qp[..., 2] - qm[..., 2]))) / (2 * d)
    return dq


@pytest.mark.parametrize(
    "ref",
    [
        figure_eight(),
        limacon(),
        circle(radius=2.0, speed=1.0),
        line(heading=0.3),
        figure_eight(period=40.0),
        circle(clockwise=True),
    ],
    ids=["figure_eight", "limacon", "circle", "line", "slow_eight", "cw_circle"],
)
def test_feedforward_is_consistent_with_unicycle(ref):
    """The reference pose moves as a unicycle driven by (v_ref, omega_ref)."""
    s = ref(T)
    u_ref = np.stack((s.v, s.omega), -1)
    expected = unicycle(0.0, s.q, u_ref)
    # central differences with d = 1e-5: truncation ~ d^2 |q'''| ~ 1e-8 for the
    # limacon's and figure-eight's scales, round-off ~ eps |q| / d ~ 1e-9
    np.testing.assert_allclose(finite_difference_pose_rate(ref, T), expected, atol=5e-7)


def test_paper_initial_poses():
    np.testing.assert_allclose(figure_eight()(0.0).q, [0, 0, np.arctan(2)], atol=1e-15)
    np.testing.assert_allclose(limacon()(0.0).q, [0, 0, np.pi / 2], atol=1e-13)


def test_sample_shapes():
    s = figure_eight()(np.zeros((4, 5)))
    assert s.q.shape == (4, 5, 3)
    assert s.v.shape == s.omega.shape == (4, 5)
    assert figure_eight()(1.0).q.shape == (3,)
    np.testing.assert_array_equal(figure_eight()(T)[7].q, figure_eight()(T[7]).q)


def test_circle_constant_feedforward():
    s = circle(radius=2.0, speed=0.5)(T)
    np.testing.assert_allclose(s.v, 0.5, rtol=1e-14)
    np.testing.assert_allclose(s.omega, 0.25, rtol=1e-13)
    assert np.all(line()(T).omega == 0.0)


def test_from_curve_numeric_derivatives_match_analytic():
    analytic = figure_eight()
    numeric = from_curve(analytic.position)
    a, n = analytic(T), numeric(T)
    # fourth-order differences at step 1e-3 (see from_curve's docstring)
    np.testing.assert_allclose(n.v, a.v, rtol=1e-10)
    np.testing.assert_allclose(n.omega, a.omega, atol=1e-7)
    np.testing.assert_allclose(tracking_error(n.q, a.q), 0.0, atol=1e-10)


def test_from_curve_uses_given_derivatives_exactly():
    analytic = figure_eight()
    given = from_curve(
        analytic.position,
        velocity=analytic.velocity,
        acceleration=analytic.acceleration,
    )
    np.testing.assert_array_equal(given(T).omega, analytic(T).omega)


def test_from_waypoints_passes_through_points_and_is_smooth():
    pts = np.array([[0, 0], [2, 0], [4, 1], [6, 3], [8, 3]], dtype=float)
    ref = from_waypoints(pts, speed=0.5)
    times = np.concatenate(([0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T)) / 0.5))
    np.testing.assert_allclose(ref(times).q[:, :2], pts, atol=1e-12)
    s = ref(np.linspace(0, ref.t_max, 500))
    assert np.all(np.isfinite(s.omega))
    with pytest.raises(ValueError, match="t_max"):
        ref(ref.t_max + 1.0)


def test_vanishing_speed_is_refused_not_nan():
    # x = t^2 has zero speed at t = 0: heading undefined
    ref = from_curve(lambda t: np.stack((t**2, 0 * t), -1))
    with pytest.raises(ValueError, match="heading"):
        ref(np.array([-1.0, 0.0, 1.0]))
    assert np.all(np.isfinite(ref(np.array([1.0, 2.0])).q))


def test_reference_sample_validates():
    with pytest.raises(ValueError, match="finite"):
        ReferenceSample(t=0.0, q=[0.0, np.nan, 0.0], v=1.0, omega=0.0)
    with pytest.raises(ValueError, match="shape"):
        ReferenceSample(t=0.0, q=[0.0, 0.0, 0.0], v=[1.0, 2.0], omega=0.0)
