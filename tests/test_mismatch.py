"""Plant mismatch and measurement delay against their closed forms (P1, P2, T3)."""

import warnings

import numpy as np
import pytest

from tsfmpc import PlantMismatch, TaylorMPC, circle, line, simulate
from tsfmpc.controllers import SampledTaylorMPC

H, V_R, W_R = 0.5, 0.5, 0.5  # |omega_r| h = 0.25
# RELIABILITY P2's robot: wheel radii 5 cm +-1 %, track 0.3 m
UNEQUAL_WHEELS = PlantMismatch.from_wheels(
    0.0495, 0.0505, 0.3, nominal_radius=0.05, nominal_track=0.3
)


def settled_error(plant, t_final=40.0):
    """Error at the end of a run on a circle of radius 1 at 0.5 m/s.

    On a circle (constant v_r, omega_r) the held plain law settles on the
    continuous-time biases to 1e-8 at any step (measured at 0.5-2 ms). The
    mid-sample variant does not: its prediction assumes the nominal plant, which
    adds an O(Ts) bias (6.4e-4 relative at 2 ms, 3.2e-4 at 1 ms).
    """
    ref = circle(radius=V_R / W_R, speed=V_R)
    ctrl = TaylorMPC(h=H)
    res = simulate(
        ctrl, ref, ref(0.0).q, t_final=t_final, dt=2e-3, plant=plant, record_every=100
    )
    return res.e[-1]


@pytest.mark.parametrize("k_v", [0.9, 1.1])
@pytest.mark.parametrize("k_omega", [0.9, 1.0, 1.1])
def test_steady_biases_match_the_closed_forms(k_v, k_omega):
    """RELIABILITY P1: the steady biases on a circle.

    e_theta = h w (1 - k_w) / k_w; with k_w = 1, e_x = 0 and
    |e_y| = h (1 - k_v) v / (k_v + h (1 - k_v) |w|).
    """
    e = settled_error(PlantMismatch(k_v, k_omega))
    assert e[2] == pytest.approx(H * W_R * (1 - k_omega) / k_omega, rel=1e-6)
    if k_omega == 1.0:
        z = H * (1 - k_v) * V_R / (k_v + H * (1 - k_v) * W_R)
        assert abs(e[0]) < 1e-9
        assert abs(e[1]) == pytest.approx(abs(z), rel=1e-6)


def test_checked_figures_of_the_catalogue():
    """P1's two checked numbers: k_w = 1.1 gives -0.0227 rad, k_v = 1.1 0.02326 m."""
    assert settled_error(PlantMismatch(1.0, 1.1))[2] == pytest.approx(-0.0227, abs=5e-5)
    assert abs(settled_error(PlantMismatch(1.1, 1.0))[1]) == pytest.approx(
        0.02326, abs=5e-6
    )


def test_the_mid_sample_variant_adds_a_first_order_bias_under_mismatch():
    """Its mid-sample prediction uses the nominal plant: 2x the step, 2x the bias."""
    z = H * 0.1 * V_R / (1.1 - H * 0.1 * W_R)
    ref = circle(radius=V_R / W_R, speed=V_R)
    excess = []
    for dt in (2e-3, 1e-3):
        res = simulate(
            SampledTaylorMPC(h=H, period=dt),
            ref,
            ref(0.0).q,
            t_final=40.0,
            dt=dt,
            plant=PlantMismatch(1.1, 1.0),
            record_every=100,
        )
        excess.append(abs(res.e[-1, 1]) / z - 1)
    assert 0 < excess[1] < 1e-3
    assert excess[0] / excess[1] == pytest.approx(2.0, rel=0.05)


def test_from_wheels_reduces_to_the_gains_for_equal_wheels():
    p = PlantMismatch.from_wheels(
        0.055, 0.055, 0.33, nominal_radius=0.05, nominal_track=0.3
    )
    assert p.k_v == pytest.approx(1.1)
    assert p.k_omega == pytest.approx(1.1 * 0.3 / 0.33)
    assert p.omega_per_v == 0.0
    assert p.v_per_omega == 0.0


def test_unequal_wheels_make_e_y_drift_on_a_straight_line():
    """RELIABILITY P2: a yaw bias that integrates on straight lines.

    +-1 % radii give omega_act = omega + b with b = v (r_R - r_L) / (r_hat l);
    e_theta settles at -h b / k_w and e_y then grows at v_r sin(e_theta)
    (8.3 mm/s here), since the law has no lateral feedback there (C1).
    """
    plant = UNEQUAL_WHEELS
    b = plant.omega_per_v * V_R
    ref = line(speed=V_R)
    with pytest.warns(UserWarning, match="straight"):
        res = simulate(
            TaylorMPC(h=H),
            ref,
            ref(0.0).q,
            t_final=60.0,
            dt=1e-2,
            plant=plant,
            record_every=10,
        )
    e_theta = -H * b / plant.k_omega
    assert res.e[-1, 2] == pytest.approx(e_theta, rel=1e-3)
    late = res.t >= 20.0
    slope = np.polyfit(res.t[late], res.e[late, 1], 1)[0]
    assert slope == pytest.approx(V_R * np.sin(e_theta), rel=0.05)
    assert abs(slope) == pytest.approx(8.3e-3, rel=0.02)


def test_unequal_wheels_leave_a_bounded_offset_on_a_circle():
    ref = circle(radius=V_R / W_R, speed=V_R)
    res = simulate(
        TaylorMPC(h=H),
        ref,
        ref(0.0).q,
        t_final=60.0,
        dt=1e-2,
        plant=UNEQUAL_WHEELS,
        record_every=10,
    )
    k30, k60 = np.searchsorted(res.t, [30.0, 60.0])
    assert abs(res.e[k60, 1]) > 1e-3  # a real offset ...
    assert res.e[k60, 1] == pytest.approx(res.e[k30, 1], rel=1e-3)  # ... that stays


def heading_run(ratio, delay, samples=4000):
    """Heading error alone on a straight line (omega_r = 0): e_k+1 = e_k - a e_k-d."""
    h = 0.2
    ref = line(speed=1.0)
    period = ratio * h
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the sampling-bound warning
        return simulate(
            TaylorMPC(h=h),
            ref,
            ref(0.0).q + [0.0, 0.0, 0.1],
            t_final=samples * period,
            dt=period,
            measurement_delay=delay,
            divergence_bound=1e6,
            ignore_errors=True,
        )


@pytest.mark.parametrize("delay", [0, 1, 2, 3, 4])
def test_delay_bound_on_the_heading_loop(delay):
    """RELIABILITY T3: stable iff Ts/h < 2 sin(pi / (2 (2 d + 1))).

    That is 2, 1, 0.618, 0.445 and 0.347 for d = 0..4.
    """
    bound = 2 * np.sin(np.pi / (2 * (2 * delay + 1)))
    below = heading_run(0.95 * bound, delay)
    assert abs(below.e[-1, 2]) < 1e-6
    above = heading_run(1.05 * bound, delay)
    assert abs(above.e[-1, 2]) > 0.1 or not above.success


def test_delay_one_sample_halves_the_allowed_period():
    """T3's test: with d = 1, converges at Ts/h = 0.95 and diverges at 1.05."""
    assert abs(heading_run(0.95, 1).e[-1, 2]) < 1e-6
    assert abs(heading_run(1.05, 1).e[-1, 2]) > 0.1


def test_delay_is_validated_and_recorded():
    ref = line(speed=1.0)
    for bad in (-1, 1.5, True, "1"):
        with pytest.raises(ValueError, match="measurement_delay"):
            simulate(
                TaylorMPC(h=0.2),
                ref,
                ref(0.0).q,
                t_final=0.1,
                dt=0.01,
                measurement_delay=bad,
            )
    res = simulate(
        TaylorMPC(h=0.2),
        ref,
        ref(0.0).q + [0, 0, 0.1],
        t_final=0.1,
        dt=0.01,
        measurement_delay=2,
    )
    assert res.metadata["measurement_delay"] == 2
    # the controller saw the first measurement for the first 3 samples
    np.testing.assert_array_equal(res.q_measured[:3], np.repeat(res.q[:1], 3, 0))
    np.testing.assert_array_equal(res.q_measured[3], res.q[1])


def test_per_robot_plants_in_one_batch_equal_separate_runs():
    """A sweep over mismatch is one batched simulation: gains of shape (N,)."""
    ref = circle(radius=V_R / W_R, speed=V_R)
    k_v, k_omega = np.array([0.8, 1.0, 1.2]), np.array([1.1, 0.9, 1.0])
    q0 = np.repeat(ref(0.0).q[None, :], 3, axis=0)
    batch = simulate(
        TaylorMPC(h=H), ref, q0, t_final=5.0, dt=1e-2, plant=PlantMismatch(k_v, k_omega)
    )
    for i in range(3):
        one = simulate(
            TaylorMPC(h=H),
            ref,
            q0[i],
            t_final=5.0,
            dt=1e-2,
            plant=PlantMismatch(float(k_v[i]), float(k_omega[i])),
        )
        np.testing.assert_allclose(batch.e[:, i], one.e, rtol=0, atol=1e-12)
    assert batch.metadata["plant"]["k_v"] == [0.8, 1.0, 1.2]
    with pytest.raises(ValueError, match="per-robot gains"):
        simulate(
            TaylorMPC(h=H),
            ref,
            q0[0],
            t_final=1.0,
            dt=1e-2,
            plant=PlantMismatch(k_v, k_omega),
        )
    with pytest.raises(ValueError, match="1-d array"):
        PlantMismatch(np.ones((2, 2)))
