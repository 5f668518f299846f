"""Baselines (Kanayama 1990, gain-scheduled LQR): tested like the law."""

import numpy as np
import pytest
import scipy.linalg

from tsfmpc import (
    Kanayama,
    LQRTracker,
    circle,
    figure_eight,
    limacon,
    line,
    lqr_gain,
    simulate,
    tracking_error,
)
from tsfmpc.controllers import lqr_cost_to_go

BASELINES = [Kanayama(), LQRTracker()]
IDS = ["kanayama", "lqr"]
B = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])


@pytest.mark.parametrize("ctrl", BASELINES, ids=IDS)
def test_zero_error_gives_the_feed_forward(ctrl):
    ref = figure_eight()(np.linspace(0.0, 6.0, 50))
    np.testing.assert_allclose(
        ctrl(0.0, ref.q, ref), np.stack([ref.v, ref.omega], -1), atol=1e-12
    )
    one = ref[7]
    np.testing.assert_allclose(ctrl(0.0, one.q, one), [one.v, one.omega], atol=1e-12)


@pytest.mark.parametrize("ctrl", BASELINES, ids=IDS)
def test_batch_equals_single_robots(ctrl, rng):
    ref = limacon()(3.0)
    q = ref.q + rng.normal(size=(20, 3)) * [0.5, 0.5, 0.5]
    np.testing.assert_allclose(
        ctrl(0.0, q, ref), np.stack([ctrl(0.0, qi, ref) for qi in q]), atol=1e-12
    )


@pytest.mark.parametrize(("v", "w"), [(1.2, 0.3), (6.0, -1.5), (0.5, 0.0), (0.0, 2.0)])
def test_lqr_gain_matches_scipy_and_stabilizes(v, w):
    a = np.array([[0.0, w, 0.0], [-w, 0.0, v], [0.0, 0.0, 0.0]])
    q, r = np.diag([100.0, 100.0, 100.0]), np.eye(2)
    p = scipy.linalg.solve_continuous_are(a, B, q, r)
    k = lqr_gain(v, w)
    np.testing.assert_allclose(k, B.T @ p, rtol=1e-9, atol=1e-9)
    assert np.linalg.eigvals(a - B @ k).real.max() < 0.0


def test_lqr_refuses_an_unstabilizable_point_and_the_tracker_floors_the_speed():
    with pytest.raises(ValueError, match="not stabilizable"):
        lqr_gain(0.0, 0.0)
    ctrl = LQRTracker(min_speed=0.05)
    np.testing.assert_array_equal(ctrl.gain(0.0, 0.0), lqr_gain(0.05, 0.0))
    np.testing.assert_array_equal(ctrl.gain(-0.01, 0.0), lqr_gain(-0.05, 0.0))


@pytest.mark.parametrize("ctrl", BASELINES, ids=IDS)
@pytest.mark.parametrize(
    ("reference", "q0", "t_final"),
    [
        (figure_eight(), (0.0, 2.0, np.pi / 4), 10.0),
        (limacon(), (-20.0, -5.0, np.pi / 3), 40.0),
    ],
    ids=["maneuver1", "maneuver2"],
)
def test_converges_from_the_paper_poses(ctrl, reference, q0, t_final):
    """From 2 m / 20 m away down to the sampled-data floor, which is O(Ts).

    Measured over the last 2 s: 1.0e-3 / 7.0e-4 (maneuver 1) and 2.5e-5 (maneuver
    2) at 1 ms, twice that at 2 ms (ratio 2.00-2.01): what remains is the
    zero-order hold's first-order error, not a transient.
    """
    tails = []
    for dt in (2e-3, 1e-3):
        res = simulate(
            ctrl, reference, q0, t_final=t_final, dt=dt, record_every=round(0.02 / dt)
        )
        tails.append(np.abs(res.e[res.t >= t_final - 2.0]).max())
    assert tails[1] < 1.5e-3
    assert tails[0] / tails[1] == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize("ctrl", BASELINES, ids=IDS)
def test_lateral_offset_on_a_straight_line_is_removed(ctrl):
    """Unlike the paper's law, both control e_y where omega_r = 0 (no warning)."""
    ref = line(speed=1.0)
    start = ref(0.0)
    q0 = start.q + [0.0, 1.0, 0.0]  # 1 m to the left of a line along +x
    assert tracking_error(q0, start.q)[1] == pytest.approx(-1.0)
    res = simulate(ctrl, ref, q0, t_final=15.0, dt=2e-3, record_every=10)
    assert np.abs(res.e[-1]).max() < 1e-3


def test_kanayama_lateral_rate_matches_its_linearization():
    """On a circle at v_r = 1 the lateral loop's double pole is -k_theta v_r / 2."""
    ctrl = Kanayama(k_x=10.0, k_y=1.0, k_theta=2.0)
    ref = circle(radius=50.0, speed=1.0)  # omega_r = 0.02: nearly straight
    start = ref(0.0)
    c, s = np.cos(start.q[2]), np.sin(start.q[2])
    q0 = start.q - 0.01 * np.array([-s, c, 0.0])  # 1 cm lateral offset
    res = simulate(ctrl, ref, q0, t_final=12.0, dt=1e-3, record_every=10)
    ey = np.abs(res.e[:, 1])
    # a critically damped pair at -1/s decays like (1 + t) exp(-t)
    k = np.searchsorted(res.t, [6.0, 10.0])
    rate = -np.log(ey[k[1]] / ey[k[0]]) / 4.0
    expected = 1.0 - np.log((1 + 10.0) / (1 + 6.0)) / 4.0
    assert rate == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Kanayama(k_x=0.0), "k_x"),
        (lambda: Kanayama(k_y=-1.0), "k_y"),
        (lambda: Kanayama(k_theta=float("nan")), "k_theta"),
        (lambda: LQRTracker(q_weights=(1.0, 1.0)), "3 and 2 entries"),
        (lambda: LQRTracker(r_weights=(1.0, 0.0)), "r_weights"),
        (lambda: LQRTracker(min_speed=0.0), "min_speed"),
    ],
)
def test_bad_parameters_raise(build, match):
    with pytest.raises((ValueError, TypeError), match=match):
        build()


@pytest.mark.parametrize("ctrl", BASELINES, ids=IDS)
def test_bad_pose_raises(ctrl):
    ref = figure_eight()(1.0)
    with pytest.raises(ValueError, match="shape"):
        ctrl(0.0, [1.0, 2.0], ref)
    with pytest.raises(ValueError, match="finite"):
        ctrl(0.0, [1.0, np.nan, 0.0], ref)


@pytest.mark.parametrize(("v", "w"), [(1.2, 0.3), (6.0, -1.5), (0.5, 0.0)])
def test_lqr_cost_to_go_is_scipys_riccati_solution(v, w):
    a = np.array([[0.0, w, 0.0], [-w, 0.0, v], [0.0, 0.0, 0.0]])
    q, r = np.diag([100.0, 50.0, 10.0]), np.diag([1.0, 2.0])
    p = scipy.linalg.solve_continuous_are(a, B, q, r)
    # 1e-7: at omega_r = 0 the Hamiltonian's spectrum is nearly repeated and its
    # eigenvectors (the route both functions share) lose ~1e-8 relative there
    np.testing.assert_allclose(
        lqr_cost_to_go(v, w, (100.0, 50.0, 10.0), (1.0, 2.0)), p, rtol=1e-7, atol=1e-9
    )
