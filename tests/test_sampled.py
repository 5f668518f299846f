"""Sampled control: the mid-sample variant and the sampled stability bound."""

import warnings

import numpy as np
import pytest

from tsfmpc import Capabilities, TaylorMPC, circle, figure_eight, simulate, summarize
from tsfmpc.controllers import SampledTaylorMPC, max_stable_ratio

# RELIABILITY T2, computed there on an independent implementation
T2_TABLE = {
    0.0: 2.00,
    0.01: 1.98,
    0.05: 1.90,
    0.1: 1.81,
    0.25: 1.58,
    0.5: 1.29,
    1.0: 0.93,
    2.0: 0.59,
}


@pytest.mark.parametrize(("omega_h", "bound"), T2_TABLE.items())
def test_plain_bound_reproduces_the_t2_table(omega_h, bound):
    assert max_stable_ratio(omega_h) == pytest.approx(bound, abs=0.01)


@pytest.mark.parametrize(
    ("k_v", "k_omega", "bound"),
    [(1.1, 1.0, 1.44), (0.9, 0.9, 1.76), (1.2, 1.5, 1.31)],
)
def test_bound_under_actuator_mismatch_matches_p1(k_v, k_omega, bound):
    """RELIABILITY P1's checked values at |omega_r| h = 0.25 (to 0.01)."""
    assert max_stable_ratio(0.25, k_v=k_v, k_omega=k_omega) == pytest.approx(
        bound, abs=0.01
    )


def test_on_straight_lines_the_bound_is_two_over_the_larger_gain():
    """With omega_r = 0 the e_x and e_theta channels decouple.

    Each is e+ = (1 - k a) e: stable for a < 2 / k_v and a < 2 / k_omega.
    """
    for k_v, k_omega in ((1.0, 0.8), (1.0, 1.25), (1.0, 2.0), (1.6, 1.0)):
        expected = min(2.0 / k_v, 2.0 / k_omega)
        got = max_stable_ratio(0.0, k_v=k_v, k_omega=k_omega)
        assert got == pytest.approx(expected, abs=1e-6)


PASSES = {"plain": 0, "midpoint": 1}


def circle_run(ctrl, omega_h, ratio, h=0.5, samples=300):
    """Run a circle with |omega_r| h = omega_h, 1 cm lateral start, Ts = ratio h."""
    ref = circle(radius=h / omega_h, speed=1.0)
    start = ref(0.0)
    q0 = start.q + [0.0, 0.0, 0.0]
    q0[0] += 0.01 * np.cos(start.q[2] + np.pi / 2)
    q0[1] += 0.01 * np.sin(start.q[2] + np.pi / 2)
    period = ratio * h
    with warnings.catch_warnings():
        warnings.simplefilter(
            "ignore", UserWarning
        )  # the bound warning is tested below
        return simulate(
            ctrl(period),
            ref,
            q0,
            t_final=samples * period,
            dt=period / 4,
            control_period=period,
            record_every=4,
            divergence_bound=10.0,
            ignore_errors=True,
        )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("variant", "ctrl", "omega_h"),
    [
        ("plain", lambda p: TaylorMPC(h=0.5), 0.25),
        ("plain", lambda p: TaylorMPC(h=0.5), 1.0),
        ("midpoint", lambda p: SampledTaylorMPC(h=0.5, period=p), 0.25),
        ("midpoint", lambda p: SampledTaylorMPC(h=0.5, period=p), 1.0),
    ],
)
def test_the_nonlinear_loop_agrees_with_the_bound(variant, ctrl, omega_h):
    """5 % below the bound the error dies out; 5 % above it grows without bound."""
    bound = max_stable_ratio(omega_h, passes=PASSES[variant])
    below = circle_run(ctrl, omega_h, 0.95 * bound)
    assert below.success
    assert np.abs(below.e[-1]).max() < 1e-6
    above = circle_run(ctrl, omega_h, 1.05 * bound)
    assert not above.success or np.abs(above.e[-1]).max() > 0.1


def test_simulate_warns_above_the_bound():
    ref = circle(radius=2.0, speed=1.0)  # |omega_r| h = 0.25 at h = 0.5
    for ctrl, bound in (
        (TaylorMPC(h=0.5), 1.58),
        (SampledTaylorMPC(h=0.5, period=0.8), 1.45),
    ):
        bound_s = ctrl.largest_stable_period(ref(np.linspace(0.0, 1.6, 17)))
        assert bound_s == pytest.approx(bound * 0.5, abs=0.005)
        with pytest.warns(UserWarning, match="exceeds the largest stable period"):
            simulate(ctrl, ref, ref(0.0).q, t_final=1.6, dt=0.1, control_period=0.8)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(
            TaylorMPC(h=0.5), ref, ref(0.0).q, t_final=1.4, dt=0.1, control_period=0.7
        )


def test_the_deprecated_ratio_function_warns_and_agrees():
    from tsfmpc import max_stable_period

    for variant, passes in PASSES.items():
        with pytest.warns(DeprecationWarning, match="max_stable_ratio"):
            old = max_stable_period(0.5, variant)
        assert old == max_stable_ratio(0.5, passes=passes)


@pytest.mark.parametrize(
    ("rate", "plain_max", "target"),
    [(1000, 1e-3, 2e-5), (50, 2e-2, 5e-3)],
    ids=["1kHz", "50Hz"],
)
def test_mid_sample_variant_meets_the_accuracy_targets(rate, plain_max, target):
    """Maneuver 1, h = 0.1, steady state (t >= 10 s), no noise.

    The plain law measures 7.7e-4 m at 1 kHz and 1.5e-2 m at 50 Hz; the issue's
    targets for the variant are 2e-5 and 5e-3 m (measured: 1.0e-6 and 4.0e-4).
    """
    period = 1.0 / rate
    rmse = {}
    for name, ctrl in (
        ("plain", TaylorMPC(h=0.1)),
        ("mid", SampledTaylorMPC(h=0.1, period=period)),
    ):
        res = simulate(
            ctrl,
            figure_eight(),
            [0.0, 2.0, np.pi / 4],
            t_final=20.0,
            dt=min(period, 1e-3),
            control_period=period,
            record_every=round(period / min(period, 1e-3)),
        )
        rmse[name] = float(summarize(res, t_start=10.0).rmse_position)
    assert rmse["plain"] < plain_max
    assert rmse["mid"] < target, rmse


def test_the_variant_is_second_order_in_the_period():
    """Halving Ts halves the plain law's error but quarters the variant's.

    Maneuver 1 at 50 and 100 Hz: first order against second order.
    """
    errors = {}
    for name, build in (
        ("plain", lambda p: TaylorMPC(h=0.1)),
        ("mid", lambda p: SampledTaylorMPC(h=0.1, period=p)),
    ):
        errors[name] = []
        for period in (0.02, 0.01):
            res = simulate(
                build(period),
                figure_eight(),
                [0.0, 2.0, np.pi / 4],
                t_final=20.0,
                dt=1e-3,
                control_period=period,
                record_every=10,
            )
            errors[name].append(float(summarize(res, t_start=10.0).rmse_position))
    plain_order = np.log2(errors["plain"][0] / errors["plain"][1])
    mid_order = np.log2(errors["mid"][0] / errors["mid"][1])
    assert plain_order == pytest.approx(1.0, abs=0.2), errors
    assert mid_order == pytest.approx(2.0, abs=0.3), errors


def test_on_the_reference_the_variant_returns_the_feed_forward():
    """On a circle the mid-sample prediction is exact: zero error stays zero."""
    ref = circle(radius=2.0, speed=1.5)
    ctrl = SampledTaylorMPC(h=0.2, period=0.05)
    start, mid = ref(0.0), ref(0.025)
    np.testing.assert_allclose(ctrl(0.0, start.q, mid), [1.5, 0.75], atol=1e-12)
    res = simulate(ctrl, ref, start.q, t_final=2.0, dt=0.05)
    # what remains is the simulator's RK4 error at dt = 50 ms (~1e-11 per step)
    assert np.abs(res.e).max() < 1e-9


def test_simulate_passes_the_reference_half_a_sample_ahead():
    seen = []

    class Recorder:
        """A user's controller that declares a lead through the protocol."""

        def capabilities(self):
            return Capabilities(reference_lead=0.05)

        def largest_stable_period(self, reference):
            return None

        def __call__(self, t, q, ref):
            seen.append((t, float(ref.t)))
            return np.array([float(ref.v), float(ref.omega)])

    simulate(Recorder(), circle(), [1.0, 0.0, np.pi / 2], t_final=0.5, dt=0.1)
    np.testing.assert_allclose([s for _, s in seen], [t + 0.05 for t, _ in seen])


def test_batch_equals_single_robots(rng):
    ctrl = SampledTaylorMPC(h=0.1, period=0.02)
    ref = figure_eight()(1.01)
    q = ref.q + rng.normal(size=(10, 3)) * 0.3
    np.testing.assert_allclose(
        ctrl(1.0, q, ref), np.stack([ctrl(1.0, qi, ref) for qi in q]), atol=1e-12
    )


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: SampledTaylorMPC(h=0.1, period=0.0), "period"),
        (lambda: SampledTaylorMPC(h=-0.1, period=0.01), "h"),
        (lambda: SampledTaylorMPC(h=0.1, period=0.01, passes=0), "passes"),
        (lambda: max_stable_ratio(-0.1), "omega_h"),
        (lambda: max_stable_ratio(0.1, passes=-1), "passes"),
    ],
)
def test_bad_arguments_raise(build, match):
    with pytest.raises(ValueError, match=match):
        build()
