"""Model, tracking error and error dynamics (Eqs. 2-6)."""

import numpy as np
import pytest

from tsfmpc import (
    error_dynamics,
    tracking_error,
    unicycle,
    unicycle_from_wheel_speeds,
    wheel_speeds_from_unicycle,
)


def rotate(q, angle, shift):
    c, s = np.cos(angle), np.sin(angle)
    x = c * q[..., 0] - s * q[..., 1] + shift[0]
    y = s * q[..., 0] + c * q[..., 1] + shift[1]
    return np.stack((x, y, q[..., 2] + angle), -1)


def test_unicycle_values():
    np.testing.assert_allclose(
        unicycle(0.0, [1.0, 2.0, 0.0], [2.0, -0.5]), [2.0, 0.0, -0.5], rtol=0, atol=0
    )


def test_unicycle_broadcasts_batch_against_one_input(rng):
    q = rng.normal(size=(5, 3))
    u = np.array([1.0, 0.2])
    out = unicycle(0.0, q, u)
    assert out.shape == (5, 3)
    np.testing.assert_array_equal(out, np.stack([unicycle(0.0, qi, u) for qi in q]))


def test_tracking_error_is_reference_in_robot_frame():
    # robot at origin facing +y; reference 1 m ahead: e_x = 1, e_y = 0
    e = tracking_error([0.0, 0.0, np.pi / 2], [0.0, 1.0, np.pi / 2])
    np.testing.assert_allclose(e, [1.0, 0.0, 0.0], atol=1e-15)


def test_tracking_error_invariant_under_rigid_motion(rng):
    q = rng.normal(size=(200, 3)) * [3, 3, 2]
    q_ref = rng.normal(size=(200, 3)) * [3, 3, 2]
    angle, shift = 0.7, (5.0, -2.0)
    e1 = tracking_error(q, q_ref)
    e2 = tracking_error(rotate(q, angle, shift), rotate(q_ref, angle, shift))
    # positions of size ~10 carry ~1e-15 relative rounding through the rotation
    np.testing.assert_allclose(e2, e1, atol=1e-13)


def test_tracking_error_wraps_heading(rng):
    q = rng.normal(size=(100, 3))
    q_ref = rng.normal(size=(100, 3))
    for k in (-5, -1, 1, 5):
        shifted = q + [0.0, 0.0, 2 * np.pi * k]
        np.testing.assert_allclose(
            tracking_error(shifted, q_ref), tracking_error(q, q_ref), atol=1e-13
        )
    assert np.all(np.abs(tracking_error(q, q_ref)[:, 2]) <= np.pi)


def test_error_dynamics_matches_finite_difference_of_tracking_error(rng):
    """Eq. (6) is the time derivative of Eq. (3) along both trajectories."""
    for _ in range(20):
        q, q_ref = rng.normal(size=3), rng.normal(size=3)
        u = rng.normal(size=2)
        v_ref, w_ref = rng.normal(), rng.normal()
        u_ref = np.array([v_ref, w_ref])
        d = 1e-6
        e_plus = tracking_error(
            q + d * unicycle(0, q, u), q_ref + d * unicycle(0, q_ref, u_ref)
        )
        e_minus = tracking_error(
            q - d * unicycle(0, q, u), q_ref - d * unicycle(0, q_ref, u_ref)
        )
        numeric = (e_plus - e_minus) / (2 * d)
        # central difference: O(d^2) ~ 1e-12 truncation, eps/d ~ 1e-10 round-off
        np.testing.assert_allclose(
            error_dynamics(tracking_error(q, q_ref), u, v_ref, w_ref),
            numeric,
            atol=1e-8,
        )


def test_wheel_speed_round_trip(rng):
    u = rng.normal(size=(50, 2))
    w = wheel_speeds_from_unicycle(u, wheel_radius=0.033, track=0.16)
    back = unicycle_from_wheel_speeds(w, wheel_radius=0.033, track=0.16)
    # two roundings each way plus the cancellation v +- omega l / 2: a few ulp
    np.testing.assert_allclose(back, u, rtol=1e-13, atol=1e-14)
    # spin on the spot: wheels opposite
    w0 = wheel_speeds_from_unicycle([0.0, 1.0], wheel_radius=0.5, track=2.0)
    np.testing.assert_allclose(w0, [-2.0, 2.0])


@pytest.mark.parametrize("name", ["wheel_radius", "track"])
@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan])
def test_wheel_parameters_validated(name, bad):
    kwargs = {"wheel_radius": 0.1, "track": 0.3, name: bad}
    with pytest.raises(ValueError, match=name):
        wheel_speeds_from_unicycle([1.0, 0.0], **kwargs)


def test_track_has_one_name_and_the_old_one_warns():
    """`track`, as ActuatorLimits spells it; `track_width` still works, warned."""
    new = unicycle_from_wheel_speeds([1.0, 2.0], wheel_radius=0.1, track=0.3)
    with pytest.warns(DeprecationWarning, match="pass `track`") as record:
        old = unicycle_from_wheel_speeds([1.0, 2.0], wheel_radius=0.1, track_width=0.3)
    assert record[0].filename == __file__  # points at the caller
    np.testing.assert_array_equal(old, new)
    with pytest.raises(TypeError, match="give `track` only"):
        wheel_speeds_from_unicycle([1, 0], wheel_radius=0.1, track=0.3, track_width=0.3)
    with pytest.raises(TypeError, match="missing the keyword argument `track`"):
        wheel_speeds_from_unicycle([1, 0], wheel_radius=0.1)
