"""The look-ahead output: y + h y' = 0 exactly, and lateral errors die on lines."""

import warnings

import numpy as np
import pytest

from tsfmpc import TaylorMPC, figure_eight, limacon, line, simulate, unicycle
from tsfmpc.controllers import LookaheadTaylorMPC
from tsfmpc.references import spin


@pytest.mark.parametrize("b", [0.2, -0.3, 1.0])
def test_outputs_obey_the_taylor_identity(b, rng):
    """Central differences of y along the true motions give y + h y' = 0."""
    ref_of = figure_eight()
    ctrl = LookaheadTaylorMPC(h=0.3, lookahead=b)
    t = rng.uniform(0.1, 6.0, 200)
    ref = ref_of(t)
    q = ref.q + rng.normal(size=(200, 3)) * [0.5, 0.5, 0.5]
    u = ctrl(0.0, q, ref)
    dq = unicycle(0.0, q, u)
    d = 1e-5
    y = ctrl.outputs(q, ref)
    dy = (
        ctrl.outputs(q + d * dq, ref_of(t + d))
        - ctrl.outputs(q - d * dq, ref_of(t - d))
    ) / (2 * d)
    # central differences: O(d^2) ~ 1e-10 relative to |u| ~ 10
    np.testing.assert_allclose(y + 0.3 * dy, 0.0, atol=1e-7)


def test_a_lateral_offset_on_a_straight_line_is_removed():
    """The issue's test: from 1 m off a straight line to below 1 mm."""
    ref = line(speed=1.0)
    start = ref(0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # in particular: no straight-line warning
        res = simulate(
            LookaheadTaylorMPC(h=0.2, lookahead=0.2),
            ref,
            start.q + [0.0, 1.0, 0.0],
            t_final=10.0,
            dt=1e-3,
            record_every=10,
        )
    assert np.abs(res.e[0, 1]) == pytest.approx(1.0)
    assert np.abs(res.e[-1]).max() < 1e-3
    k = np.searchsorted(res.t, 5.0)
    assert np.abs(res.e[k:, 1]).max() < 1e-3


@pytest.mark.parametrize(
    ("reference", "q0", "t_final"),
    [
        (figure_eight(), (0.0, 2.0, np.pi / 4), 20.0),
        (limacon(), (-20.0, -5.0, np.pi / 3), 80.0),
    ],
    ids=["maneuver1", "maneuver2"],
)
def test_converges_on_the_paper_maneuvers(reference, q0, t_final):
    res = simulate(
        LookaheadTaylorMPC(h=0.1, lookahead=0.2),
        reference,
        q0,
        t_final=t_final,
        dt=1e-3,
        record_every=10,
    )
    assert np.abs(res.e[-200:, :2]).max() < 2e-3


def test_batch_equals_single_robots(rng):
    ctrl = LookaheadTaylorMPC(h=0.2)
    ref = limacon()(5.0)
    q = ref.q + rng.normal(size=(10, 3))
    np.testing.assert_allclose(
        ctrl(0.0, q, ref), np.stack([ctrl(0.0, qi, ref) for qi in q]), atol=1e-12
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"h": 0.1, "lookahead": 0.0}, "lookahead"),
        ({"h": 0.0}, "h"),
        ({"h": 0.1, "lookahead": float("inf")}, "lookahead"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LookaheadTaylorMPC(**kwargs)


def test_turning_on_the_spot():
    """v_r = 0, omega_r = 0.5 (RELIABILITY C7), from a 36 cm, 0.4 rad offset.

    The paper's law converges to round-off. The look-ahead point converges
    (2e-7 m), but the heading, no output, only algebraically: its restoring term
    is quadratic in e_theta at v_r = 0, so after 40 s it still lags ~0.09 rad
    (0.010 rad after 400 s, benchmarks/bench_real_robot.py).
    """
    ref = spin(center=(1.0, 2.0), heading=0.3, rate=0.5)
    q0 = ref(0.0).q + [0.2, -0.3, 0.4]
    paper = simulate(TaylorMPC(h=0.2), ref, q0, t_final=40.0, dt=1e-2)
    assert np.abs(paper.e[-1]).max() < 1e-8
    ctrl = LookaheadTaylorMPC(h=0.2, lookahead=0.2)
    ahead = simulate(ctrl, ref, q0, t_final=40.0, dt=1e-2)
    assert np.abs(ctrl.outputs(ahead.q[-1], ref(40.0))).max() < 1e-6
    assert 0.05 < abs(ahead.e[-1, 2]) < 0.15  # pinned: the heading lags
