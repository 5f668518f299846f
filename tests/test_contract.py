"""The controller contract: periods, mid-sample composition, stability, failures."""

import warnings

import numpy as np
import pytest

import tsfmpc as T
from tsfmpc import (
    TSFMPC,
    Capabilities,
    FuzzyCompensator,
    Kanayama,
    LookaheadTaylorMPC,
    LQRTracker,
    MidSample,
    PlantMismatch,
    SimulationError,
    Status,
    TaylorMPC,
    circle,
    figure_eight,
    simulate,
    summarize,
)
from tsfmpc.protocols import DeclaresCapabilities, capabilities_of

PAPER_POSE = [0.0, 2.0, np.pi / 4]

BUILT_INS = [
    lambda **kw: TaylorMPC(h=0.1, **kw),
    lambda **kw: TSFMPC(h=0.1, **kw),
    lambda **kw: LookaheadTaylorMPC(h=0.1, **kw),
    lambda **kw: Kanayama(**kw),
    lambda **kw: LQRTracker(**kw),
]
NAMES = ["taylor", "tsfmpc", "lookahead", "kanayama", "lqr"]


def steady_rmse(ctrl, control_period=None, reference=None, q0=PAPER_POSE, **kw):
    res = simulate(
        ctrl,
        reference or figure_eight(),
        q0,
        t_final=20.0,
        dt=1e-3,
        control_period=control_period,
        **kw,
    )
    return float(summarize(res, t_start=10.0).rmse_position), res


@pytest.mark.parametrize("build", BUILT_INS, ids=NAMES)
def test_every_built_in_declares_its_period_and_lead(build):
    plain, sampled = build(), build(period=0.05)
    assert isinstance(plain, DeclaresCapabilities)
    assert capabilities_of(plain).period is None
    assert capabilities_of(plain).reference_lead == 0.0
    assert capabilities_of(sampled).period == 0.05
    assert capabilities_of(sampled).reference_lead == 0.025


@pytest.mark.parametrize("build", BUILT_INS, ids=NAMES)
def test_a_controller_with_a_period_refuses_another_rate(build):
    ref = figure_eight()
    with pytest.raises(ValueError, match=r"0\.01 s differs .* period 0\.02 s"):
        simulate(
            build(period=0.02), ref, PAPER_POSE, t_final=1.0, dt=1e-3,
            control_period=0.01,
        )  # fmt: skip


def test_without_control_period_simulate_uses_the_controllers():
    res = simulate(
        TaylorMPC(h=0.1, period=0.05), figure_eight(), PAPER_POSE, t_final=1.0, dt=1e-3
    )
    assert res.metadata["control_period"] == 0.05
    # the command is held over each 50 ms sample
    assert np.all(res.u[1:50] == res.u[0])
    assert np.any(res.u[50] != res.u[0])


@pytest.mark.parametrize("build", BUILT_INS, ids=NAMES)
def test_batch_equals_single_robots_with_a_period(build, rng):
    ctrl = build(period=0.05)
    ref = figure_eight()(1.025)
    q = ref.q + rng.normal(size=(8, 3)) * 0.3
    one_by_one = np.stack([ctrl(1.0, qi, ref) for qi in q])
    np.testing.assert_allclose(ctrl(1.0, q, ref), one_by_one, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("passes", [1, 2])
@pytest.mark.parametrize("build", BUILT_INS, ids=NAMES)
def test_the_midsample_wrapper_equals_the_built_in_period(build, passes, rng):
    """One correction, two entries: MidSample(ctrl) is ctrl(period=...)."""
    ref = figure_eight()(2.01)
    q = ref.q + rng.normal(size=(5, 3)) * 0.2
    built_in = build(period=0.02, passes=passes)
    plain = build()
    if isinstance(built_in, TSFMPC):  # its period also caps the compensator
        plain = TSFMPC(h=0.1, compensator=built_in.applied_compensator)
    wrapped = MidSample(plain, period=0.02, passes=passes)
    np.testing.assert_allclose(wrapped(2.0, q, ref), built_in(2.0, q, ref), rtol=1e-13)
    np.testing.assert_allclose(
        wrapped(2.0, q[0], ref), built_in(2.0, q[0], ref), rtol=1e-13
    )
    assert wrapped.capabilities().reference_lead == 0.01


def test_the_wrapper_refuses_a_controller_that_has_a_period():
    with pytest.raises(ValueError, match="already has a period"):
        MidSample(Kanayama(period=0.05), period=0.05)


def test_a_users_own_controller_composes_with_the_midsample_wrapper():
    """A plain function (no declaration) gets the correction too."""

    def kanayama(t, q, ref):  # written by hand, as a user would
        ex, ey, eth = np.moveaxis(T.tracking_error(q, ref.q), -1, 0)
        v = ref.v * np.cos(eth) + 10.0 * ex
        omega = ref.omega + ref.v * (4.0 * ey + 4.0 * np.sin(eth))
        return np.stack([v, omega], -1)

    plain, _ = steady_rmse(kanayama, 0.05)
    mid, _ = steady_rmse(MidSample(kanayama, 0.05))
    # measured 1.86e-2 -> 1.15e-3 m (the built-in Kanayama(period=0.05) too)
    assert mid < plain / 10, (plain, mid)


def test_paper_configuration_keeps_its_number():
    """TaylorMPC, h = 0.1, 1 kHz, maneuver 1: 7.7e-4 m (README)."""
    rmse, _ = steady_rmse(TaylorMPC(h=0.1))
    assert rmse == pytest.approx(7.715e-4, rel=1e-3)


@pytest.mark.slow
def test_at_20_hz_the_period_variants_track():
    """Maneuver 1 held 50 ms (issue numbers: <= 3e-3 m, Kanayama <= 1/3)."""
    for ctrl in (TSFMPC(h=0.1, period=0.05), TaylorMPC(h=0.1, period=0.05)):
        rmse, _ = steady_rmse(ctrl)
        assert rmse <= 3e-3, (ctrl, rmse)
    plain, _ = steady_rmse(Kanayama(), 0.05)
    mid, _ = steady_rmse(Kanayama(period=0.05))
    assert mid <= plain / 3, (plain, mid)


def test_the_compensator_gain_is_capped_for_the_period():
    comp = FuzzyCompensator()
    for ts, h in ((0.05, 0.1), (0.02, 0.1), (0.01, 0.5)):
        capped = TSFMPC(h=h, period=ts).applied_compensator
        k = max(capped.sector_slope)
        # the sector argument of docs/fuzzy.md: Ts (1/h + K) <= 1
        assert ts * (1.0 / h + k) <= 1.0 + 1e-12
        assert capped.gain[0] <= comp.gain[0]
    # at Ts >= h the law alone is deadbeat: the output channels are off
    assert TSFMPC(h=0.1, period=0.1).applied_compensator.gain == (0.0, 0.0)
    # fast enough, nothing is capped
    assert TSFMPC(h=0.1, period=0.001).applied_compensator is comp or (
        TSFMPC(h=0.1, period=0.001).applied_compensator == comp
    )


def test_tsfmpc_without_a_period_at_20_hz_is_told_not_silent():
    """The issue's case: circle, (1.3, 0.2, 2.0), 50 ms: a warning, then a fix."""
    q0 = [1.3, 0.2, 2.0]
    with pytest.warns(UserWarning, match="exceeds the largest stable period"):
        simulate(TSFMPC(h=0.1), circle(), q0, t_final=1.0, dt=1e-3, control_period=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rmse, res = steady_rmse(TSFMPC(h=0.1, period=0.05), None, circle(), q0)
    # was -9.5 ... +10.6 m/s in steady state; now within 0.03 m/s of v_ref = 0.5
    late = res.t[:-1] >= 5.0
    assert np.abs(res.u[late, 0] - res.v_ref[:-1][late]).max() < 0.05
    assert rmse < 2e-3  # measured 8.5e-4 m


def test_lookahead_beyond_its_frozen_time_bound_warns():
    """Maneuver 1 at 6.7 m/s with a fixed b = 0.2: the held heading loop is too slow.

    (The default schedule of b on the speed keeps it stable:
    tests/test_every_path.py.)
    """
    with pytest.warns(UserWarning, match="exceeds the largest stable period"):
        simulate(
            LookaheadTaylorMPC(h=0.1, lookahead_time=0.0, period=0.05),
            figure_eight(),
            PAPER_POSE,
            t_final=1.0,
            dt=1e-3,
            ignore_errors=True,
        )


def test_frozen_time_bound_agrees_with_the_taylor_laws_exact_one():
    """The generic linearization reproduces the analytic map of the law."""
    from tsfmpc.controllers.stability import frozen_time_stable_period

    ref = circle(radius=2.0, speed=1.0)(np.linspace(0.0, 1.0, 11))
    for period in (None, 0.3):
        ctrl = TaylorMPC(h=0.5, period=period)
        generic = frozen_time_stable_period(ctrl._at_period, ref)
        assert generic == pytest.approx(ctrl.largest_stable_period(ref), rel=2e-3)


def test_a_declaration_that_is_not_capabilities_is_refused():
    class Wrong:
        def __call__(self, t, q, ref):
            return np.array([float(ref.v), float(ref.omega)])

        def capabilities(self):
            return {"period": 0.1}

        def largest_stable_period(self, reference):
            return None

    with pytest.raises(TypeError, match="must return a Capabilities"):
        simulate(Wrong(), circle(), [0.0, 0.0, 0.0], t_final=0.1, dt=0.01)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"period": 0.0}, "period"),
        ({"reference_lead": -1.0}, "reference_lead"),
        ({"omega_deadband": float("nan")}, "omega_deadband"),
        ({"controls_lateral_on_straights": 1}, "controls_lateral_on_straights"),
    ],
)
def test_capabilities_are_validated(kwargs, match):
    with pytest.raises((TypeError, ValueError), match=match):
        Capabilities(**kwargs)


# -- a batch fails per robot ------------------------------------------------------


def fleet(n=1000, n_bad=10, seed=3):
    rng = np.random.default_rng(seed)
    ref = circle(radius=2.0, speed=1.0)
    q0 = ref(0.0).q + rng.normal(scale=0.05, size=(n, 3))
    bad = np.sort(rng.choice(n, n_bad, replace=False))
    k_v = np.ones(n)
    k_v[bad] = -1.0  # a wiring fault: the robot drives away from the path
    return ref, q0, bad, PlantMismatch(k_v=k_v)


SETTINGS = {"t_final": 4.0, "dt": 0.01, "divergence_bound": 5.0}


def test_a_diverging_robot_stops_alone_and_is_named():
    ref, q0, bad, plant = fleet()
    ctrl = TaylorMPC(h=0.5)
    res = simulate(ctrl, ref, q0, plant=plant, ignore_errors=True, **SETTINGS)
    assert res.success.shape == (1000,)
    assert res.status.shape == (1000,)
    np.testing.assert_array_equal(np.flatnonzero(~res.success), bad)
    assert list(res.status[bad]) == [Status.DIVERGED] * 10
    assert res.failed_robots == bad.tolist()
    assert all(0.0 < f.t < 4.0 and "diverged" in f.reason for f in res.failures)
    assert len(res.t) == 401  # the record runs to t_final for the others
    for f in res.failures:  # a stopped robot has no record after its stop
        after = res.t > f.t
        assert np.isnan(res.q[after, f.robot]).all()
        assert np.isfinite(res.q[~after, f.robot]).all()
    # the 990 others equal their single runs
    good = np.setdiff1d(np.arange(1000), bad)
    for i in good[:: len(good) // 40]:
        single = simulate(ctrl, ref, q0[i], **SETTINGS)
        np.testing.assert_allclose(res.q[:, i], single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.u[:, i], single.u, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_all_990_survivors_equal_their_single_runs():
    ref, q0, bad, plant = fleet()
    ctrl = TaylorMPC(h=0.5)
    res = simulate(ctrl, ref, q0, plant=plant, ignore_errors=True, **SETTINGS)
    worst = 0.0
    for i in np.setdiff1d(np.arange(1000), bad):
        single = simulate(ctrl, ref, q0[i], **SETTINGS)
        worst = max(worst, float(np.abs(res.q[:, i] - single.q).max()))
    assert worst <= 1e-12, worst


def test_without_ignore_errors_the_error_names_the_robots_and_holds_the_record():
    ref, q0, bad, plant = fleet(n=50, n_bad=3)
    with pytest.raises(SimulationError, match="3 of 50 robots stopped") as info:
        simulate(TaylorMPC(h=0.5), ref, q0, plant=plant, **SETTINGS)
    for i in bad:
        assert f"robot {i}: simulation diverged at t=" in str(info.value)
    assert isinstance(info.value, RuntimeError)
    assert info.value.result.failed_robots == bad.tolist()


def test_a_non_finite_command_stops_only_that_robot():
    def poisoned(t, q, ref):
        u = np.stack(np.broadcast_arrays(ref.v, ref.omega), -1) * np.ones((len(q), 1))
        if t >= 0.5:
            u[1] = np.nan
        return u

    ref = circle()
    q0 = np.repeat(ref(0.0).q[None], 3, axis=0)
    res = simulate(poisoned, ref, q0, t_final=1.0, dt=0.1, ignore_errors=True)
    assert res.success.tolist() == [True, False, True]
    assert res.failures[0].robot == 1
    assert res.failures[0].t == pytest.approx(0.5)
    assert "non-finite input" in res.failures[0].reason


def test_when_every_robot_stops_the_record_ends_at_the_last_stop():
    ref = circle(radius=2.0, speed=1.0)
    q0 = np.repeat(ref(0.0).q[None], 2, axis=0) + [[0.0, 0.0, 0.3], [0.0, 0.0, -0.3]]
    plant = PlantMismatch(k_v=-1.0)
    res = simulate(
        TaylorMPC(h=0.5), ref, q0, plant=plant, ignore_errors=True, **SETTINGS
    )
    assert not res.success.any()
    assert res.t[-1] == pytest.approx(max(f.t for f in res.failures))


def test_per_robot_status_survives_save_and_load(tmp_path):
    ref, q0, _, plant = fleet(n=20, n_bad=2)
    res = simulate(
        TaylorMPC(h=0.5), ref, q0, plant=plant, ignore_errors=True, **SETTINGS
    )
    back = T.SimulationResult.load(res.save(tmp_path / "fleet"))
    np.testing.assert_array_equal(back.success, res.success)
    assert list(back.status) == list(res.status)
    assert back.failures == res.failures
    np.testing.assert_array_equal(back.q, res.q)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("reference", "q0", "t_final", "t_steady"),
    [
        (figure_eight(), PAPER_POSE, 20.0, 10.0),
        (T.limacon(), [-20.0, -5.0, np.pi / 3], 80.0, 50.0),
    ],
    ids=["maneuver1", "maneuver2"],
)
def test_at_50_hz_the_compensator_keeps_its_benefit_under_mismatch(
    reference, q0, t_final, t_steady
):
    """The four gain pairs of bench_compensator.py; measured 3.41-16.5x."""
    for gains in [(0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2)]:
        out = []
        for ctrl in (TaylorMPC(h=0.1, period=0.02), TSFMPC(h=0.1, period=0.02)):
            res = simulate(
                ctrl, reference, q0, t_final=t_final, dt=1e-3,
                plant=PlantMismatch(*gains), record_every=10,
            )  # fmt: skip
            out.append(float(summarize(res, t_start=t_steady).rmse_position))
        assert out[0] >= 3.0 * out[1], (gains, out)


def test_statuses_compare_per_robot_and_select_keeps_the_survivors():
    ref, q0, bad, plant = fleet(n=30, n_bad=3)
    res = simulate(
        TaylorMPC(h=0.5), ref, q0, plant=plant, ignore_errors=True, **SETTINGS
    )
    np.testing.assert_array_equal(res.status == Status.DIVERGED, ~res.success)
    with pytest.raises(ValueError, match="select"):
        summarize(res)
    survivors = res.select(res.success)
    assert survivors.all_succeeded
    assert survivors.q.shape[1] == 27
    assert np.isfinite(float(summarize(survivors).rmse_position.max()))
    stopped = res.select(bad)
    assert [f.robot for f in stopped.failures] == [0, 1, 2]


def test_each_stopped_robot_gets_its_own_error_and_the_last_step_counts():
    ref = circle(radius=2.0, speed=1.0)
    q0 = np.repeat(ref(0.0).q[None], 3, axis=0)
    plant = PlantMismatch(k_v=np.array([1.0, -30.0, -60.0]))
    res = simulate(
        TaylorMPC(h=0.5), ref, q0, plant=plant, ignore_errors=True, **SETTINGS
    )
    reasons = {f.robot: f.reason for f in res.failures}
    assert reasons[1] != reasons[2]  # not the group's worst for both
    # a robot that leaves the bound only in the last step is stopped at t_final
    late = simulate(
        TaylorMPC(h=0.5), ref, ref(0.0).q, t_final=1.0, dt=0.1,
        plant=PlantMismatch(k_v=-3.0), divergence_bound=2.5, ignore_errors=True,
    )  # fmt: skip
    if not late.all_succeeded:
        assert late.t[-1] == pytest.approx(late.failures[0].t)


def test_passes_without_a_period_is_refused():
    with pytest.raises(ValueError, match="`passes` = 2 needs a `period`"):
        TaylorMPC(h=0.1, passes=2)


def test_a_half_declared_controller_is_still_read():
    """Declaring only the capabilities (no bound) is honoured."""

    class OnlyPeriod:
        def __call__(self, t, q, ref):
            return Kanayama()(t, q, ref)

        def capabilities(self):
            return Capabilities(period=0.05)

    with pytest.raises(ValueError, match="declared period"):
        simulate(OnlyPeriod(), circle(), [0.0, 0.0, 0.0], t_final=1.0, dt=0.01,
                 control_period=0.02)  # fmt: skip
    res = simulate(OnlyPeriod(), circle(), circle()(0.0).q, t_final=1.0, dt=0.01)
    assert res.metadata["control_period"] == 0.05


@pytest.mark.parametrize(
    ("build", "bound"),
    [
        (lambda **kw: TaylorMPC(h=0.1, **kw), 0.0),
        (lambda **kw: LookaheadTaylorMPC(h=0.1, **kw), 0.0),
        (lambda **kw: Kanayama(**kw), 0.0),
        # the fuzzy engine: one sample on floats (the chain centroid written
        # out), a batch as matrix products; measured 8.9e-15 m after 5 s
        (lambda **kw: TSFMPC(h=0.1, **kw), 1e-12),
        # the gain applied as a matrix product in a batch, a dot product of
        # floats alone; measured 2.2e-16 m
        (lambda **kw: LQRTracker(**kw), 1e-12),
    ],
    ids=["taylor", "lookahead", "kanayama", "tsfmpc", "lqr"],
)
@pytest.mark.parametrize("period", [None, 0.02])
def test_a_batch_equals_its_single_runs(build, bound, period, rng):
    """Bit for bit where one robot and a batch do the same arithmetic."""
    ref = figure_eight()
    q0 = ref(0.0).q + rng.normal(scale=0.3, size=(6, 3))
    kw = {"t_final": 5.0, "dt": 1e-3, "record_every": 10}
    ctrl = build(period=period)
    batch = simulate(ctrl, ref, q0, **kw)
    for i in range(len(q0)):
        single = simulate(ctrl, ref, q0[i], **kw)
        if bound == 0.0:
            np.testing.assert_array_equal(batch.q[:, i], single.q)
        else:
            np.testing.assert_allclose(batch.q[:, i], single.q, rtol=0, atol=bound)
