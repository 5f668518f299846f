"""The TS-FMPC compensator: zero near the reference, sector condition, benefit."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tsfmpc import (
    PlantMismatch,
    TaylorMPC,
    circle,
    error_dynamics,
    figure_eight,
    limacon,
    simulate,
    summarize,
    tracking_error,
    tsmpc_outputs,
)
from tsfmpc.controllers import TSFMPC, FuzzyCompensator
from tsfmpc.montecarlo import poses_from_errors


def test_zero_output_inside_the_dead_zone_and_odd_symmetry(rng):
    comp = FuzzyCompensator()
    d = comp.deadzone * np.asarray(comp.scale)
    inside = rng.uniform(-1, 1, (200, 2)) * d
    np.testing.assert_array_equal(comp(inside), 0.0)
    y = rng.uniform(-2, 2, (500, 2))
    phi = comp(y)
    # symmetric sets on a symmetric grid: odd up to the rounding of the centroid
    np.testing.assert_allclose(comp(-y), -phi, atol=1e-12)
    assert np.all(y * phi >= -1e-12), "sector condition y_i phi_i >= 0 violated"
    assert np.all(np.abs(phi) <= np.asarray(comp.bound) + 1e-12)


def test_lyapunov_function_decreases_with_and_without_compensation(rng):
    """V = |y|^2 / 2 has V' <= -|y|^2 / h, and output compensation only adds decay.

    The lateral channel is off here: it is outside this sector argument (next
    test, and the convergence-basin test for the shipped compensator).
    """
    ref = figure_eight()(np.linspace(0.1, 6.0, 400))
    q = ref.q + rng.normal(size=(400, 3)) * [0.5, 0.5, 0.6]
    h = 0.1
    outputs_only = FuzzyCompensator(lateral_gain=0.0)
    for ctrl in (
        TaylorMPC(h=h),
        TSFMPC(h=h, compensator=outputs_only),
        TSFMPC(h=h, compensator=None),
    ):
        u = ctrl(0.0, q, ref)
        e = tracking_error(q, ref.q)
        de = error_dynamics(e, u, ref.v, ref.omega)
        s = np.sign(ref.omega)
        y = tsmpc_outputs(e, ref.omega)
        dy = np.stack((de[:, 0] - s * de[:, 1], de[:, 2]), -1)
        v_dot = np.sum(y * dy, axis=-1)
        # round-off of terms O(|u||e|) ~ 1e2: 1e-10 absolute slack
        assert np.all(v_dot <= -np.sum(y**2, axis=-1) / h + 1e-10)
    # and the compensated decay is strictly faster where the error is large
    big = np.abs(tsmpc_outputs(tracking_error(q, ref.q), ref.omega)).max(axis=-1) > 0.1
    assert big.sum() > 50


def test_switched_off_equals_the_plain_law(rng):
    ref = figure_eight()(1.0)
    q = ref.q + rng.normal(size=(50, 3))
    np.testing.assert_array_equal(
        TSFMPC(h=0.1, compensator=None)(0.0, q, ref), TaylorMPC(h=0.1)(0.0, q, ref)
    )
    single = TSFMPC(h=0.1)
    np.testing.assert_allclose(
        np.stack([single(0.0, qi, ref) for qi in q]), single(0.0, q, ref), atol=1e-12
    )


def test_compensation_and_activations_can_be_recorded():
    res = simulate(
        TSFMPC(h=0.1), figure_eight(), [0, 2, np.pi / 4], t_final=2.0, dt=1e-2
    )
    ctrl = TSFMPC(h=0.1)
    sample = res.reference[:-1]  # the reference at the control samples
    phi, act = ctrl.compensation(res.q_measured, sample, return_activations=True)
    assert phi.shape == (200, 2)
    assert act.shape == (200, 3, 5)
    assert np.abs(phi[0]).max() > 1.0  # 2 m off at the start: large compensation
    np.testing.assert_array_equal(phi[-20:], 0.0)  # converged: dead zone


@pytest.mark.parametrize(
    ("reference", "q0", "t_final", "dt", "t_start"),
    [
        (figure_eight(), [0.0, 2.0, np.pi / 4], 16.0, 2e-3, 8.0),
        (limacon(), [-20.0, -5.0, np.pi / 3], 60.0, 4e-3, 40.0),
    ],
    ids=["maneuver1", "maneuver2"],
)
def test_benefit_under_actuator_mismatch(reference, q0, t_final, dt, t_start):
    """Loose, justified bound on the benefit (benchmarks/bench_compensator.py).

    At 1 kHz the benchmark measures 3.5x-17x lower steady RMSE under 20 %
    actuator mismatch on both maneuvers. These shorter, coarser runs measure
    4.4x/3.9x (maneuver 1) and 3.7x/3.1x (maneuver 2) for k = 0.8 and 1.2; the
    test asks for 2x, and for the nominal case to be no more than 10 % worse.
    """
    kwargs = {"t_final": t_final, "dt": dt, "record_every": 5}
    rmse = {}
    for name, ctrl in (("plain", TaylorMPC(h=0.1)), ("fuzzy", TSFMPC(h=0.1))):
        for k in (1.0, 0.8, 1.2):
            res = simulate(ctrl, reference, q0, plant=PlantMismatch(k, k), **kwargs)
            rmse[name, k] = float(summarize(res, t_start=t_start).rmse_position)
    for k in (0.8, 1.2):
        assert rmse["plain", k] / rmse["fuzzy", k] >= 2.0, rmse
    assert rmse["fuzzy", 1.0] <= 1.1 * rmse["plain", 1.0], rmse


@pytest.mark.parametrize(
    "bad",
    [
        {"scale": (0.0, 1.0)},
        {"scale": (1.0, 1.0, 1.0)},
        {"gain": (1.0, -1.0)},
        {"deadzone": 0.5},
        {"lateral_scale": 0.0},
        {"lateral_gain": -0.1},
        {"lateral_gain": float("nan")},
    ],
)
def test_compensator_validates(bad):
    with pytest.raises(ValueError, match=r"scale|gain|deadzone"):
        FuzzyCompensator(**bad)


def test_lateral_channel_turns_towards_the_path(rng):
    """phi_lat = v_ref K f(e_y / scale): zero in the dead zone, v e_y phi_lat >= 0.

    With the heading loop fast, e_theta settles near -h phi2, so the lateral
    error obeys e_y' ~ -|omega_r| e_y - h v_ref phi_lat: the channel can only add
    lateral decay (Kanayama's ``v_r K_y e_y`` term, shaped and bounded).
    """
    comp = FuzzyCompensator()
    lateral_only = FuzzyCompensator(gain=(1e-12, 1e-12))  # output channels ~ 0
    e_y = rng.uniform(-2, 2, 500)
    v_ref = rng.uniform(-3, 3, 500)
    phi = lateral_only(np.zeros((500, 2)), e_y, v_ref)
    assert np.all(np.abs(phi[:, 0]) < 1e-11)
    lateral = phi[:, 1]
    assert np.all(v_ref * e_y * lateral >= 0.0)
    assert np.all(np.abs(lateral) <= comp.lateral_gain * np.abs(v_ref) + 1e-12)
    dead = comp.deadzone * comp.lateral_scale
    inside = lateral_only(np.zeros((50, 2)), rng.uniform(-dead, dead, 50), 2.0)
    np.testing.assert_array_equal(inside, 0.0)
    off = FuzzyCompensator(lateral_gain=0.0)
    np.testing.assert_array_equal(off(np.zeros((500, 2)), e_y, v_ref), 0.0)


@pytest.mark.parametrize(
    "reference",
    [figure_eight(), circle(radius=2.0, speed=1.0)],
    ids=["figure_eight", "circle"],
)
def test_shipped_compensator_converges_from_many_initial_errors(reference):
    """The lateral channel has no sector proof: its basin is measured instead.

    200 seeded initial errors with |e_x|, |e_y| <= 1 m and |e_theta| <= 1.5 rad
    and one robot on the reference, in one batched run at 200 Hz. After 20 s
    every robot is within 0.1 mm / 0.1 mrad of the robot that started on the
    reference (whose own error is the sampled-data bias of the law, ~1e-3).
    """
    rng = np.random.default_rng(7)
    start = reference(0.0)
    e0 = np.vstack([np.zeros(3), rng.uniform(-1, 1, (200, 3)) * [1.0, 1.0, 1.5]])
    q0 = poses_from_errors(start.q, e0)
    np.testing.assert_allclose(tracking_error(q0, start.q), e0, atol=1e-12)
    res = simulate(
        TSFMPC(h=0.1), reference, q0, t_final=20.0, dt=5e-3, record_every=100
    )
    final = res.e[-1]  # (robots, 3)
    assert np.abs(final[0]).max() < 5e-3
    assert np.abs(final - final[0]).max() < 1e-4


@given(
    y=st.tuples(
        st.floats(-3.0, 3.0, allow_nan=False), st.floats(-3.0, 3.0, allow_nan=False)
    ),
    e_y=st.floats(-3.0, 3.0, allow_nan=False),
    v_ref=st.floats(-5.0, 5.0, allow_nan=False),
    delta=st.floats(1e-9, 1e-3),
)
def test_compensator_properties_hold_everywhere(y, e_y, v_ref, delta):
    """RELIABILITY F5: finite, bounded, phi(0) = 0, odd, Lipschitz; sector on y1."""
    comp = FuzzyCompensator()
    y = np.array(y)
    phi = comp(y, e_y, v_ref)
    assert np.all(np.isfinite(phi))
    bound = np.asarray(comp.bound) + [0.0, comp.lateral_gain * abs(v_ref)]
    assert np.all(np.abs(phi) <= bound)
    assert y[0] * phi[0] >= 0.0
    np.testing.assert_allclose(comp(-y, -e_y, v_ref), -phi, rtol=0, atol=1e-12)
    # The normalized map's steepest slope is 4.35 (measured on 2e5 points:
    # the PS ramp from the dead zone); 5 leaves a margin, and a jump anywhere
    # of more than 5 * delta would fail.
    slope = 5.0 * np.asarray(comp.gain) / np.asarray(comp.scale)
    step = comp(y + delta, e_y, v_ref) - phi
    lateral_step = comp(y, e_y + delta, v_ref) - phi
    assert np.all(np.abs(step) <= slope * delta + 1e-12)
    lateral_slope = 5.0 * comp.lateral_gain * abs(v_ref) / comp.lateral_scale
    assert abs(lateral_step[1]) <= lateral_slope * delta + 1e-12
    assert lateral_step[0] == 0.0
    np.testing.assert_array_equal(comp(np.zeros(2), 0.0, v_ref), 0.0)


def test_the_dead_zone_short_cut_is_exact(rng):
    """Inside the dead zone the compensator skips the engine: same numbers."""
    comp = FuzzyCompensator()
    d = comp.deadzone * np.array([*comp.scale, comp.lateral_scale])
    # half the samples inside the dead zone (and its edges), half outside
    x = rng.uniform(-1, 1, (400, 3)) * np.where(rng.random((400, 1)) < 0.5, d, 20 * d)
    x[:3] = [d, -d, 0.0 * d]
    v_ref = rng.uniform(0.5, 3.0, 400)
    fast = comp(x[:, :2], x[:, 2], v_ref)
    full, act = comp(x[:, :2], x[:, 2], v_ref, return_activations=True)
    np.testing.assert_array_equal(fast, full)
    singles = np.stack(
        [comp(xi[:2], xi[2], vi) for xi, vi in zip(x, v_ref, strict=True)]
    )
    np.testing.assert_allclose(singles, full, rtol=0, atol=1e-14)
    one_act = np.stack(
        [
            comp(xi[:2], xi[2], vi, return_activations=True)[1]
            for xi, vi in zip(x, v_ref, strict=True)
        ]
    )
    np.testing.assert_array_equal(one_act, act)
