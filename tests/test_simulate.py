"""RK4 with zero-order hold: analytic arcs, order, solve_ivp, batching, failures."""

import itertools
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tsfmpc import (
    TSFMPC,
    Kanayama,
    LookaheadTaylorMPC,
    PlantMismatch,
    SimulationResult,
    Status,
    TaylorMPC,
    circle,
    figure_eight,
    limacon,
    line,
    rk4_step,
    simulate,
    summarize,
    tsmpc_outputs,
    unicycle,
)
from tsfmpc._ops import ARRAY
from tsfmpc.simulation.plant import unicycle_rk4, unicycle_rk4_arrays


def exact_arc(q0, v, w, t):
    x0, y0, th0 = q0
    if w == 0.0:
        return np.array([x0 + v * t * np.cos(th0), y0 + v * t * np.sin(th0), th0])
    return np.array(
        [
            x0 + v / w * (np.sin(th0 + w * t) - np.sin(th0)),
            y0 - v / w * (np.cos(th0 + w * t) - np.cos(th0)),
            th0 + w * t,
        ]
    )


def integrate(q0, u, dt, n):
    q = np.asarray(q0, dtype=float)
    for k in range(n):
        q = rk4_step(unicycle, k * dt, q, u, dt)
    return q


@pytest.mark.parametrize("w", [0.0, 0.8, -2.0])
def test_rk4_reproduces_exact_arc(w):
    q0, v, t_end = np.array([0.3, -1.0, 0.4]), 1.5, 2.0
    q = integrate(q0, np.array([v, w]), 0.01, 200)
    # RK4 global error ~ C dt^4 with C ~ v w^4 t / 120 ~ 1e-1 at w = 2: < 1e-9
    np.testing.assert_allclose(q, exact_arc(q0, v, w, t_end), atol=1e-9)
    if w == 0.0:  # a straight line is integrated exactly (to round-off)
        np.testing.assert_allclose(q, exact_arc(q0, v, w, t_end), atol=1e-14)


def test_rk4_observed_order_is_four():
    q0, u, t_end = np.array([0.0, 0.0, 0.2]), np.array([2.0, 3.0]), 2.0
    dts = np.array([0.2, 0.1, 0.05, 0.025, 0.0125])
    errors = [
        np.max(
            np.abs(integrate(q0, u, dt, round(t_end / dt)) - exact_arc(q0, *u, t_end))
        )
        for dt in dts
    ]
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.2)


def test_zero_input_and_time_reversal():
    q0 = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(integrate(q0, np.zeros(2), 0.1, 10), q0)
    fwd = integrate(q0, np.array([1.0, 0.7]), 0.05, 20)
    back = integrate(fwd, np.array([-1.0, -0.7]), 0.05, 20)
    np.testing.assert_allclose(back, q0, atol=1e-12)


def test_closed_form_stage_kernel_equals_generic_rk4(rng):
    """The simulator's unicycle step is rk4_step(unicycle) up to round-off."""
    q = rng.normal(size=(500, 3)) * 3
    u = rng.normal(size=(500, 2)) * [2, 5]
    dt = 0.01
    generic = rk4_step(unicycle, 0.0, q, u, dt)
    x, y, th = q.T
    fast = unicycle_rk4(x, y, th, np.cos(th), np.sin(th), u[:, 0], u[:, 1], dt, ARRAY)
    np.testing.assert_allclose(np.stack(fast[:3], -1), generic, rtol=0, atol=1e-14)


@pytest.mark.parametrize("n", [1, 7, 4096])
def test_the_batch_step_in_buffers_is_the_unicycle_step_bit_for_bit(rng, n):
    """unicycle_rk4_arrays: the same floats as unicycle_rk4, its inputs kept."""
    q = rng.normal(size=(n, 3)) * [3.0, 3.0, 20.0]
    v, w = rng.normal(size=(2, n)) * [[2.0], [5.0]]
    x, y, th = (c.copy() for c in q.T)
    args = (x, y, th, np.cos(th), np.sin(th), v, w)
    before = [a.copy() for a in args]
    generic = unicycle_rk4(*args, 0.01, ARRAY)
    buffers = unicycle_rk4_arrays(*args, 0.01)
    for a, b in zip(generic, buffers, strict=True):
        np.testing.assert_array_equal(a, b)
        assert a.tobytes() == b.tobytes()  # signed zeros too
    for a, b in zip(args, before, strict=True):
        np.testing.assert_array_equal(a, b)
    # a held number for all (the command before the first is 0.0)
    for v_w in ((0.0, 0.0), (0.7, -1.3)):
        held = (*args[:5], *v_w)
        generic = unicycle_rk4(*held, 0.01, ARRAY)
        for a, b in zip(generic, unicycle_rk4_arrays(*held, 0.01), strict=True):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes()


def test_simulate_matches_solve_ivp_on_the_held_input_problem():
    """Same ZOH problem, integrated independently by DOP853 piece by piece."""
    ref, ctrl, q0 = figure_eight(), TaylorMPC(h=0.2), np.array([0.0, 2.0, np.pi / 4])
    dt, period, t_final = 0.005, 0.05, 3.0
    res = simulate(ctrl, ref, q0, t_final=t_final, dt=dt, control_period=period)
    q = q0.copy()
    hold = round(period / dt)
    for j in range(round(t_final / period)):
        k = j * hold
        np.testing.assert_allclose(res.q[k], q, atol=1e-9)
        u = ctrl(k * dt, q, ref(k * dt))
        # u is a 1/h-amplified function of a state that agrees to ~1e-12
        np.testing.assert_allclose(res.u[k], u, atol=1e-9)
        sol = solve_ivp(
            lambda t, z, u=u: unicycle(t, z, u),
            (0, period),
            q,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        q = sol.y[:, -1]  # solve_ivp is state-major: (n, n_points)
    # RK4 at dt = 5 ms: local error ~ v w^4 dt^5 / 120 ~ 1e-10 per step, over 600
    # steps and through a contracting loop: below 1e-9
    np.testing.assert_allclose(res.q[-1], q, atol=1e-9)


def test_outputs_decay_exponentially_on_a_circle():
    """Eqs. (21)-(22) in closed loop: y(t) = y(0) exp(-t / h)."""
    ref, h = circle(radius=2.0, speed=1.0), 0.5
    q0 = ref(0.0).q + [0.3, -0.2, 0.4]
    res = simulate(TaylorMPC(h=h), ref, q0, t_final=3.0, dt=1e-3)
    y = tsmpc_outputs(res.e, res.omega_ref)
    expected = y[0] * np.exp(-res.t / h)[:, None]
    # the input is held over dt = 1 ms: y decays as (1 - dt/h)^k, which differs
    # from exp(-t/h) by ~ t dt / (2 h^2) relative, i.e. ~6e-3 at t = 3 s; the
    # lateral error's round trip through the law adds O(dt) too.
    np.testing.assert_allclose(y, expected, atol=2e-3 * np.abs(y[0]).max())


def test_heading_error_contracts_by_one_minus_ts_over_h_per_sample():
    """RELIABILITY T1: with omega_ref constant, e_th[k+1] = (1 - Ts/h) e_th[k]."""
    ref, h = circle(radius=1.0, speed=0.5), 0.2
    for a in (0.5, 1.5, 1.9):
        period = a * h
        # at |omega_r| h = 0.1 the coupled loop's bound is Ts/h < 1.81 (T2): the
        # heading channel still contracts by 1 - a, but simulate warns at 1.9
        with warnings.catch_warnings():
            warnings.simplefilter("error" if a < 1.81 else "ignore")
            res = simulate(
                TaylorMPC(h=h),
                ref,
                ref(0.0).q + [0, 0, 0.2],
                t_final=20 * period,
                dt=period / 10,
                control_period=period,
                record_every=10,
            )
        ratio = res.e[1:, 2] / res.e[:-1, 2]
        np.testing.assert_allclose(ratio[:10], 1 - a, rtol=1e-9)


@pytest.mark.parametrize(
    ("ref", "q0", "t_conv", "bound"),
    [
        # maneuver 1: the robot starts 2 m off; within 2 mm after 6 s (holding u
        # over dt = 1 ms leaves a steady error of ~1 mm at v_r up to 6.7 m/s)
        (figure_eight(), [0.0, 2.0, np.pi / 4], 6.0, 2e-3),
        # maneuver 2: 20 m off; within 1 cm after 40 s (e_y decays at |omega_r|
        # ~ 0.1-0.2 rad/s on this slow curve)
        (limacon(), [-20.0, -5.0, np.pi / 3], 40.0, 1e-2),
    ],
    ids=["maneuver1", "maneuver2"],
)
def test_paper_maneuvers_converge(ref, q0, t_conv, bound):
    res = simulate(
        TaylorMPC(h=0.1), ref, q0, t_final=t_conv + 10.0, dt=1e-3, record_every=10
    )
    after = res.t >= t_conv
    dist = np.hypot(res.e[after, 0], res.e[after, 1])
    assert dist.max() < bound, (
        f"max position error after {t_conv} s: {dist.max():.3g} m"
    )
    assert np.abs(res.e[after, 2]).max() < 0.05


def test_batch_equals_single_runs(rng):
    ref, ctrl = figure_eight(), TaylorMPC(h=0.1)
    q0 = ref(0.0).q + rng.normal(size=(6, 3)) * [1, 1, 1]
    batch = simulate(ctrl, ref, q0, t_final=3.0, dt=1e-3)
    for i in range(len(q0)):
        single = simulate(ctrl, ref, q0[i], t_final=3.0, dt=1e-3)
        # float (math) and array (numpy) paths may differ by an ulp per step; the
        # loop contracts, so the difference stays at round-off level
        np.testing.assert_allclose(batch.q[:, i], single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.u[:, i], single.u, rtol=0, atol=1e-10)


def test_closed_loop_grid_of_initial_conditions():
    ref, ctrl = circle(radius=2.0, speed=1.0), TaylorMPC(h=0.2)
    offsets = np.array(
        list(itertools.product([-1, 0, 1], [-1, 0, 1], [-2, 0, 2])), dtype=float
    )
    res = simulate(
        ctrl, ref, ref(0.0).q + offsets, t_final=30.0, dt=2e-3, record_every=50
    )
    final = np.abs(res.e[-1])
    for off, err in zip(offsets, final, strict=True):
        assert err.max() < 1e-4, f"from offset {off}: final |e| = {err}"
    assert np.all(np.isfinite(res.u))


def test_straight_line_limitation_is_pinned_and_warned():
    """The paper's law leaves e_y frozen on a straight line (NOTES section 3)."""
    ref, h = line(speed=0.5), 0.1
    q0 = ref(0.0).q + [0.2, 0.3, 0.1]
    with pytest.warns(UserWarning, match="omega_r"):
        res = simulate(TaylorMPC(h=h), ref, q0, t_final=10.0, dt=1e-3)
    late = res.t > 10 * h + 2.0
    assert np.abs(res.e[late, 0]).max() < 1e-6
    assert np.abs(res.e[late, 2]).max() < 1e-6
    # e_y stops moving once e_theta has settled: frozen, not converging
    np.testing.assert_allclose(res.e[late, 1], res.e[-1, 1], atol=1e-9)
    assert abs(res.e[-1, 1]) > 0.25


def test_divergence_raises_and_partial_result_on_request():
    ref, ctrl = circle(), TaylorMPC(h=0.1)
    q0 = ref(0.0).q + [0.0, 0.0, 0.5]
    # reversed drive: y1' = +u1 + ..., the position loop is unstable. (A reversed
    # turn rate k_omega < 0 only makes the robot spin: e_theta is wrapped, so the
    # position error stays bounded and the run does not count as diverged.)
    bad = PlantMismatch(k_v=-1.0)
    with pytest.raises(RuntimeError, match="diverged at t="):
        simulate(ctrl, ref, q0, t_final=30.0, dt=1e-3, plant=bad)
    res = simulate(ctrl, ref, q0, t_final=30.0, dt=1e-3, plant=bad, ignore_errors=True)
    assert res.success is False
    assert res.status == Status.DIVERGED
    assert res.t[-1] < 30.0
    assert np.all(np.isfinite(res.q))
    # no sticky state: the same controller works nominally afterwards
    ok = simulate(ctrl, ref, q0, t_final=1.0, dt=1e-3)
    assert ok.success
    assert ok.status == Status.SUCCESS


def test_sampling_beyond_two_h_diverges():
    ref = circle()
    with pytest.warns(UserWarning, match="exceeds the largest stable period"):
        res = simulate(
            TaylorMPC(h=0.1),
            ref,
            ref(0.0).q + [0, 0, 0.1],
            t_final=20.0,
            dt=0.01,
            control_period=0.3,
            ignore_errors=True,
        )
    assert res.status == Status.DIVERGED


def test_save_and_load_round_trip(tmp_path):
    res = simulate(
        TaylorMPC(h=0.1),
        figure_eight(),
        [0, 2, 0.7],
        t_final=1.0,
        dt=1e-2,
        measurement_noise=1e-3,
        rng=5,
    )
    path = res.save(tmp_path / "run")
    back = SimulationResult.load(path)
    for name in SimulationResult._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.metadata == res.metadata
    assert back.metadata["seed"] == 5
    assert back.metadata["controller"] == {
        "type": "TaylorMPC",
        "h": 0.1,
        "sign_at_zero": 0.0,
        "omega_deadband": 0.0,
        "sign_smoothing": 0.0,
        "period": None,
        "passes": 1,
    }
    assert back.status == res.status


def test_noise_is_seeded_and_only_enters_the_measurement():
    kwargs = {"t_final": 2.0, "dt": 1e-3, "measurement_noise": [1e-2, 1e-2, 1e-2]}
    args = (TaylorMPC(h=0.2), figure_eight(), [0, 0, np.arctan(2)])
    a, b = simulate(*args, rng=1, **kwargs), simulate(*args, rng=1, **kwargs)
    c = simulate(*args, rng=2, **kwargs)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)
    noise = a.q_measured - a.q[:-1]
    assert noise.std() == pytest.approx(1e-2, rel=0.05)  # 6000 samples: 5 % ~ 4 sigma
    with pytest.raises(ValueError, match="rng"):
        simulate(*args, **kwargs)


def test_zoh_holds_the_input_between_samples():
    res = simulate(
        TaylorMPC(h=0.2),
        figure_eight(),
        [0, 1, 0],
        t_final=1.0,
        dt=1e-3,
        control_period=0.02,
    )
    blocks = res.u.reshape(50, 20, 2)
    np.testing.assert_array_equal(blocks, np.repeat(blocks[:, :1], 20, axis=1))


def test_record_every_decimates_consistently():
    args = (TaylorMPC(h=0.2), figure_eight(), [0, 1, 0])
    full = simulate(*args, t_final=1.0, dt=1e-3)
    thin = simulate(*args, t_final=1.0, dt=1e-3, record_every=10)
    np.testing.assert_array_equal(thin.q, full.q[::10])
    np.testing.assert_array_equal(thin.u, full.u[::10])
    assert type(summarize(thin).rmse_position) is float  # one robot: a plain float


def test_reference_is_not_evaluated_beyond_t_final():
    calls = []

    def guarded(t):
        t = np.asarray(t)
        calls.append(float(t.max()))
        if t.max() > 2.0 + 1e-12:
            raise AssertionError("reference evaluated beyond t_final")
        return figure_eight()(t)

    simulate(TaylorMPC(h=0.1), guarded, [0, 0, 1.1], t_final=2.0, dt=1e-2)
    assert max(calls) == pytest.approx(2.0)


def test_a_run_that_would_not_fit_is_refused_before_any_work():
    ref = figure_eight()
    q0 = np.zeros((10**6, 3))
    with pytest.raises(MemoryError, match=r"about 298 GiB .*`record_every` to \d+"):
        simulate(TaylorMPC(h=0.1), ref, q0, t_final=2.0, dt=1e-3)
    with pytest.raises(MemoryError, match="above the memory limit"):
        simulate(TaylorMPC(h=0.1), ref, q0[:10], t_final=2.0, dt=1e-3, memory_limit=1e6)
    with pytest.raises(ValueError, match="memory_limit"):
        simulate(TaylorMPC(h=0.1), ref, q0[:1], t_final=1.0, dt=0.1, memory_limit=-1)


def test_memory_follows_what_is_kept_not_the_number_of_steps(monkeypatch):
    """4e4 steps of one robot keeping one record: peak set by one block.

    The reference is evaluated in blocks (here of 4,096 steps, ten of them);
    the whole grid at once (one block of 4e4 steps) measured a 6.2 MB peak,
    blocks 2.2 MB (the float window of 4,096 steps included).
    """
    import tracemalloc

    import tsfmpc.simulation.run as run

    monkeypatch.setattr(run, "REFERENCE_BLOCK", 4096)
    tracemalloc.start()
    res = simulate(
        TaylorMPC(h=0.1), figure_eight(), [0.0, 2.0, np.pi / 4],
        t_final=40.0, dt=1e-3, record_every=40_000,
    )  # fmt: skip
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert res.q.shape == (2, 3)
    assert peak < 4e6, peak


def test_the_record_is_the_same_whatever_the_reference_block(monkeypatch):
    """Blocks of 7 steps give the run of one block, bit for bit."""
    import tsfmpc.simulation.run as run

    # a controller with a lead: the seen reference comes in blocks too
    args = (TSFMPC(h=0.1, period=0.02), figure_eight(), [0.0, 2.0, np.pi / 4])
    kw = {"t_final": 2.01, "dt": 0.01, "record_every": 3}
    one = simulate(*args, **kw)
    monkeypatch.setattr(run, "REFERENCE_BLOCK", 7)
    many = simulate(*args, **kw)
    for name in SimulationResult._ARRAYS:
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name))


def test_a_robot_of_a_noisy_batch_equals_its_single_run_with_its_seed():
    ref = circle()
    q0 = ref(0.0).q + np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.1], [0.0, 0.0, -0.2]])
    seeds = [np.random.SeedSequence(5, spawn_key=(r,)) for r in range(3)]
    kw = {"t_final": 2.0, "dt": 0.01, "measurement_noise": 1e-3}
    batch = simulate(TaylorMPC(h=0.5), ref, q0, rng=seeds, **kw)
    for r in range(3):
        single = simulate(TaylorMPC(h=0.5), ref, q0[r], rng=seeds[r], **kw)
        np.testing.assert_array_equal(batch.q_measured[:, r], single.q_measured)
        np.testing.assert_allclose(batch.q[:, r], single.q, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="one seed per robot"):
        simulate(TaylorMPC(h=0.5), ref, q0, rng=seeds[:2], **kw)


def test_metrics_are_plain_floats_for_one_robot_arrays_for_a_batch():
    import tsfmpc

    ref = tsfmpc.circle(radius=5.0, speed=1.0)
    one = tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.1), ref, [5.5, 0, 1.6], t_final=1, dt=0.01
    )
    m = tsfmpc.summarize(one, t_start=0.5)
    for name in (
        "rmse_position",
        "max_position_error",
        "iae_position",
        "control_energy",
    ):
        assert type(getattr(m, name)) is float, name
    assert m.rmse_e.shape == (3,)
    q0 = [[5.5, 0, 1.6], [4.5, 0, 1.5]]
    batch = tsfmpc.simulate(tsfmpc.TaylorMPC(h=0.1), ref, q0, t_final=1, dt=0.01)
    mb = tsfmpc.summarize(batch, t_start=0.5)
    assert mb.rmse_position.shape == mb.control_energy.shape == (2,)
    assert mb.rmse_e.shape == (2, 3)
    assert mb.rmse_position[0] == m.rmse_position  # the same robot, the same number


@pytest.mark.parametrize(
    ("controller", "control_period"),
    [
        (TaylorMPC(h=0.3), None),
        (TaylorMPC(h=0.3, period=0.05, sign_smoothing=0.1), 0.05),
        (Kanayama(), 0.02),
        (LookaheadTaylorMPC(h=0.3, lookahead=0.2, period=0.05), 0.05),
        (TSFMPC(h=0.3), None),
    ],
    ids=["taylor", "taylor-period", "kanayama", "lookahead", "tsfmpc"],
)
def test_a_batch_under_a_kernel_law_is_its_call_bit_for_bit(controller, control_period):
    """A batch under a component-kernel law is its call, bit for bit.

    The batch runs the law on the plant's arrays (and the plant's cos, sin of
    the heading); wrapped in an object declaring what it declares, the same
    controller goes through its call. The same record, with robots that
    diverge and stop, a mismatch, held inputs and records every few steps.
    """
    ref = figure_eight()
    rng = np.random.default_rng(3)
    q0 = ref(0.0).q + rng.uniform(-1.5, 1.5, size=(60, 3))
    q0[:4] += [[40.0, 0.0, 0.0]] * 4  # start far: divergence checks stop these
    kw = {
        "t_final": 2.0,
        "dt": 0.01,
        "control_period": control_period,
        "record_every": 4,  # records between the held inputs' samples too
        "plant": PlantMismatch(k_v=0.9, omega_per_v=0.05),
        "divergence_bound": 30.0,
        "ignore_errors": True,
    }
    fast = simulate(controller, ref, q0, **kw)
    called = simulate(Called(controller), ref, q0, **kw)
    assert 0 < len(fast.failures) < len(q0)
    for field in ("t", "q", "u", "q_measured"):
        np.testing.assert_array_equal(getattr(fast, field), getattr(called, field))
    assert [(f.robot, f.t, f.reason) for f in fast.failures] == [
        (f.robot, f.t, f.reason) for f in called.failures
    ]


def test_a_batch_whose_law_overflows_raises_the_controllers_error():
    """A position of 1e303 m (within a bound of 1e305) over h = 1e-6 s."""
    ref = circle()
    q0 = np.repeat(ref(0.0).q[None], 3, axis=0)
    q0[1, 0] = 1e303
    law = TaylorMPC(h=1e-6)
    kw = {"t_final": 0.1, "dt": 0.01, "divergence_bound": 1e305}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # h far below the period
        with pytest.raises(ValueError, match="gives a non-finite input") as fast:
            simulate(law, ref, q0, **kw)
        with pytest.raises(ValueError, match="gives a non-finite input") as called:
            simulate(Called(law), ref, q0, **kw)
    assert str(fast.value) == str(called.value)


def test_a_batch_of_a_users_kernel_goes_through_the_call():
    """A kernel of one's own goes through the call's checks and copies.

    It may return one command for all, float32, or write into its pose: the
    errors and casts are the call's.
    """

    class FeedForward(TaylorMPC):
        def kernel(self, q, q_r, v_r, w_r, ops):
            return v_r, w_r

    class Single(TaylorMPC):
        def kernel(self, q, q_r, v_r, w_r, ops):
            v, w = super().kernel(q, q_r, v_r, w_r, ops)
            q[0][...] += 1e-3  # writes into what it is given
            return np.float32(1.0) * v, w

    ref = circle()
    q0 = np.repeat(ref(0.0).q[None], 3, axis=0)
    kw = {"t_final": 0.1, "dt": 0.01}
    with pytest.raises(ValueError, match=r"must return u of shape \(3, 2\)"):
        simulate(FeedForward(h=0.2), ref, q0, **kw)
    res = simulate(Single(h=0.2), ref, q0, **kw)
    np.testing.assert_array_equal(
        res.q, simulate(Called(Single(h=0.2)), ref, q0, **kw).q
    )
    assert res.q.dtype == np.float64


class Called:
    """A controller through its call only (not a kernel controller to simulate)."""

    def __init__(self, controller):
        self.controller = controller

    def __call__(self, t, q, ref):
        return self.controller(t, q, ref)

    def capabilities(self):
        return self.controller.capabilities()


def test_a_batch_whose_inputs_are_finite_but_sum_beyond_float_runs():
    """Inputs near the float range (finite, their sum is not) are inputs.

    Two robots 1.5e302 m behind a straight line's start over h = 1e-6 s ask
    for 1.5e308 m/s each.
    """
    ref = line()
    q0 = np.repeat(ref(0.0).q[None], 3, axis=0)
    q0[:2, 0] -= 1.5e302
    law = TaylorMPC(h=1e-6)
    kw = {"t_final": 0.01, "dt": 0.01, "divergence_bound": 1e303}
    kw["ignore_errors"] = True  # the step takes them beyond the bound
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # sums overflow
        warnings.simplefilter("ignore", UserWarning)  # h far below the period
        fast, called = (
            simulate(law, ref, q0, **kw),
            simulate(Called(law), ref, q0, **kw),
        )
    np.testing.assert_array_equal(fast.u, called.u)
    assert fast.u[0, 0, 0] == pytest.approx(1.5e308, rel=1e-6)
