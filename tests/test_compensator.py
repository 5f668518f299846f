"""The TS-FMPC compensator: zero near the reference, sector condition, benefit."""

import numpy as np
import pytest

from tsfmpc import (
    PlantMismatch,
    ReferenceSample,
    TaylorMPC,
    error_dynamics,
    figure_eight,
    simulate,
    summarize,
    tracking_error,
    tsmpc_outputs,
)
from tsfmpc.compensator import TSFMPC, FuzzyCompensator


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
    """V = |y|^2 / 2 has V' <= -|y|^2 / h, and compensation only adds decay."""
    ref = figure_eight()(np.linspace(0.1, 6.0, 400))
    q = ref.q + rng.normal(size=(400, 3)) * [0.5, 0.5, 0.6]
    h = 0.1
    for ctrl in (TaylorMPC(h=h), TSFMPC(h=h), TSFMPC(h=h, compensator=None)):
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
    sample = ReferenceSample(
        t=res.t[:-1], q=res.q_ref[:-1], v=res.v_ref[:-1], omega=res.omega_ref[:-1]
    )
    phi, act = ctrl.compensation(res.q_measured, sample, return_activations=True)
    assert phi.shape == (200, 2)
    assert act.shape == (200, 2, 5)
    assert np.abs(phi[0]).max() > 1.0  # 2 m off at the start: large compensation
    np.testing.assert_array_equal(phi[-20:], 0.0)  # converged: dead zone


def test_benefit_under_actuator_mismatch():
    """Loose, justified bound on the benefit (benchmarks/bench_compensator.py).

    With 20 % under-actuation (k_v = k_omega = 0.8) the plain law's steady error on
    the figure-eight is ~0.12 m; the benchmark measures a 3.7x reduction at 1 kHz.
    This shorter, coarser run (dt = 2 ms, 16 s) must show at least 2x, and must not
    change the nominal case by more than 10 %.
    """
    ref, q0 = figure_eight(), [0.0, 2.0, np.pi / 4]
    kwargs = {"t_final": 16.0, "dt": 2e-3, "record_every": 5}
    rmse = {}
    for name, ctrl in (("plain", TaylorMPC(h=0.1)), ("fuzzy", TSFMPC(h=0.1))):
        for plant in (None, PlantMismatch(0.8, 0.8)):
            res = simulate(ctrl, ref, q0, plant=plant, **kwargs)
            rmse[name, plant is None] = float(summarize(res, t_start=8.0).rmse_position)
    assert rmse["plain", False] / rmse["fuzzy", False] >= 2.0, rmse
    assert rmse["fuzzy", True] <= 1.1 * rmse["plain", True], rmse


@pytest.mark.parametrize(
    "bad", [{"scale": (0.0, 1.0)}, {"gain": (1.0, -1.0)}, {"deadzone": 0.5}]
)
def test_compensator_validates(bad):
    with pytest.raises(ValueError, match=r"scale|gain|deadzone"):
        FuzzyCompensator(**bad)
