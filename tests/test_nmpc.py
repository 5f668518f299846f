"""The numerical NMPC (real CasADi + IPOPT): tracking, bounds, failures, contract."""

import pickle
import subprocess
import sys

import numpy as np
import pytest

import tsfmpc
from tsfmpc import (
    NMPC,
    TURTLEBOT3_BURGER,
    ActuatorLimits,
    LQRTracker,
    circle,
    figure_eight,
    simulate,
    summarize,
)
from tsfmpc.protocols import capabilities_of

REF = figure_eight()


def test_on_the_reference_it_commands_the_feed_forward():
    # zero error: the optimum is the reference's inputs (cost 0); IPOPT's
    # default tolerance 1e-8 on the KKT conditions bounds the difference
    sample = circle(radius=2.0, speed=1.0)(0.0)
    u = NMPC(period=0.05)(0.0, sample.q, sample)
    np.testing.assert_allclose(u, [1.0, 0.5], atol=1e-6)


def test_it_tracks_the_figure_eight_and_logs_every_solve():
    nmpc = NMPC(period=0.05, horizon=10, reference=REF)
    res = simulate(nmpc, REF, [0.0, 2.0, np.pi / 4], t_final=10.0, dt=1e-3)
    assert float(summarize(res, t_start=5.0).rmse_position) < 5e-3
    assert len(nmpc.log) == 200  # one solve per 50 ms sample
    assert nmpc.log.fallbacks == 0
    assert set(nmpc.log.statuses()) == {"Solve_Succeeded"}
    assert (nmpc.log.seconds > 0).all()


def test_without_preview_it_extrapolates_the_sample_and_still_converges():
    ref = circle(radius=2.0, speed=1.0)  # constant (v_r, omega_r): exact extrapolation
    q0 = ref(0.0).q + [0.3, -0.2, 0.2]
    blind = simulate(NMPC(period=0.05), ref, q0, t_final=6.0, dt=1e-3)
    seen = simulate(NMPC(period=0.05, reference=ref), ref, q0, t_final=6.0, dt=1e-3)
    # on a circle the arc extrapolation is the reference: the same problem
    np.testing.assert_allclose(blind.q, seen.q, atol=1e-6)
    assert np.abs(blind.e[-1]).max() < 1e-3


def test_small_errors_unconstrained_it_acts_like_the_lqr_it_shares_a_cost_with():
    # the same stage cost and the LQR's cost-to-go: for a small error the first
    # input is the LQR's up to the horizon's discretization (Ts = 10 ms)
    sample = circle(radius=2.0, speed=1.0)(0.0)
    q = sample.q + [0.01, -0.01, 0.01]
    u_nmpc = NMPC(period=0.01, horizon=20)(0.0, q, sample)
    u_lqr = LQRTracker()(0.0, q, sample)
    feedback_lqr = u_lqr - [1.0, 0.5]
    np.testing.assert_allclose(u_nmpc - [1.0, 0.5], feedback_lqr, rtol=0.2)


def test_input_and_wheel_bounds_hold_on_every_command():
    lim = TURTLEBOT3_BURGER
    ref = circle(radius=1.0, speed=0.15)
    # a 1 s horizon: with 0.5 s (horizon=10) and these bounds the robot settles
    # on a smaller circle 0.6 m inside (a local optimum of the short horizon)
    nmpc = NMPC(period=0.05, horizon=20, limits=lim)
    q0 = ref(0.0).q + [0.5, -0.5, 0.8]
    res = simulate(nmpc, ref, q0, t_final=30.0, dt=1e-2)  # limits: its own only
    u = res.u
    eps = 1e-12  # the command is projected onto the bounds: round-off only
    assert np.abs(u[:, 0]).max() <= lim.v_max + eps
    assert np.abs(u[:, 1]).max() <= lim.omega_max + eps
    wheels = (np.abs(u[:, 0]) + 0.5 * lim.track * np.abs(u[:, 1])) / lim.wheel_radius
    assert wheels.max() <= lim.wheel_speed_max + eps
    assert wheels.max() > 0.999 * lim.wheel_speed_max  # the wheel bound was active
    assert np.abs(res.e[-1, :2]).max() < 1e-2  # and it still converged


def test_an_infeasible_terminal_bound_gives_the_flagged_feed_forward():
    # 5 m away with |v| <= 1 m/s and a 0.5 s horizon: the terminal box cannot
    # be reached, IPOPT reports infeasibility, the command is the feed-forward
    sample = circle(radius=2.0, speed=1.0)(0.0)
    nmpc = NMPC(
        period=0.05,
        terminal_bound=0.05,
        limits=ActuatorLimits(v_max=1.0, omega_max=0.4),
    )
    u = nmpc(0.0, sample.q + [5.0, 0.0, 0.0], sample)
    record = nmpc.log.records[-1]
    assert record.fallback
    assert record.status == "Infeasible_Problem_Detected"
    np.testing.assert_allclose(u, [1.0, 0.4])  # v_r, and omega_r = 0.5 clipped


def test_an_iteration_cap_gives_the_flagged_fallback():
    sample = circle(radius=2.0, speed=1.0)(0.0)
    nmpc = NMPC(period=0.05, max_iter=1)
    u = nmpc(0.0, sample.q + [0.5, 0.3, 0.2], sample)
    record = nmpc.log.records[-1]
    assert record.fallback
    assert record.status == "Maximum_Iterations_Exceeded"
    assert record.iterations == 1
    np.testing.assert_allclose(u, [1.0, 0.5])  # no plan yet: the feed-forward


def test_after_a_solve_the_fallback_is_the_rest_of_the_last_plan():
    # solved near the path, then a pose too far for the terminal box: the next
    # inputs of the last plan, in order, then the feed-forward once it is used up
    sample = circle(radius=2.0, speed=1.0)(0.0)
    nmpc = NMPC(
        period=0.05,
        horizon=3,
        terminal_bound=0.5,
        limits=ActuatorLimits(v_max=2.0, omega_max=2.0),
    )
    first = nmpc(0.0, sample.q + [0.3, 0.2, 0.1], sample)
    states, inputs = nmpc.last_plan()
    assert states.shape == (4, 3)
    np.testing.assert_array_equal(inputs[0], first)
    far = sample.q + [20.0, 0.0, 0.0]
    later = [nmpc(0.05 * k, far, sample) for k in range(1, 5)]
    flags = [r.fallback for r in nmpc.log.records]
    assert flags == [False, True, True, True, True]
    assert nmpc.log.fallbacks == 4
    assert nmpc.log.statuses()["Infeasible_Problem_Detected"] == 4
    np.testing.assert_array_equal(later[0], inputs[1])
    np.testing.assert_array_equal(later[1], inputs[2])
    assert not np.allclose(inputs[1], inputs[2])  # the steps are told apart
    np.testing.assert_allclose(later[2], [1.0, 0.5])  # 3 inputs: used up
    np.testing.assert_allclose(later[3], [1.0, 0.5])


def test_a_batch_is_solved_robot_by_robot_each_with_its_own_warm_start(rng):
    sample = circle(radius=2.0, speed=1.0)(0.0)
    q = sample.q + rng.normal(scale=0.2, size=(3, 3))
    batch = NMPC(period=0.05)(0.0, q, sample)
    alone = np.stack([NMPC(period=0.05)(0.0, qi, sample) for qi in q])
    np.testing.assert_allclose(batch, alone, atol=1e-9)


def test_it_declares_its_period_and_the_simulator_holds_it_to_that():
    nmpc = NMPC(period=0.05)
    assert capabilities_of(nmpc).period == 0.05
    with pytest.raises(ValueError, match="period"):
        simulate(nmpc, REF, REF(0.0).q, t_final=1.0, dt=1e-3, control_period=0.01)


def test_it_pickles_by_its_parameters_and_rebuilds_the_solver():
    nmpc = NMPC(period=0.05, horizon=5, terminal_bound=1.0)
    sample = REF(0.0)
    q = sample.q + [0.2, 0.1, 0.0]
    nmpc(0.0, q, sample)
    copy = pickle.loads(pickle.dumps(nmpc))
    assert len(copy.log) == 0
    fresh = NMPC(period=0.05, horizon=5, terminal_bound=1.0)
    np.testing.assert_allclose(copy(0.0, q, sample), fresh(0.0, q, sample))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"period": 0.0}, "period"),
        ({"period": 0.05, "horizon": 0}, "horizon"),
        ({"period": 0.05, "q_weights": (1.0, 2.0)}, "q_weights"),
        ({"period": 0.05, "r_weights": (1.0, -2.0)}, "r_weights"),
        ({"period": 0.05, "terminal_bound": -1.0}, "terminal_bound"),
        ({"period": 0.05, "limits": (1.0, 2.0)}, "limits"),
        ({"period": 0.05, "reference": 3.0}, "reference"),
    ],
)
def test_bad_parameters_are_refused_by_name(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        NMPC(**kwargs)


def test_importing_tsfmpc_does_not_import_casadi():
    code = "import sys, tsfmpc; print('casadi' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "False"


def test_preview_is_held_at_the_end_of_a_reference() -> None:
    # the horizon reaches past t_max near the end: the preview holds the end
    ref = tsfmpc.feasible_path(
        [[0.0, 0.0], [1.0, 0.0], [1.5, 0.5]], tsfmpc.TURTLEBOT3_BURGER, accel_max=0.5
    )
    ts = 0.05
    nmpc = tsfmpc.NMPC(period=ts, horizon=10, reference=ref)
    t_final = round(np.floor(ref.t_max / ts) * ts, 6)
    res = tsfmpc.simulate(nmpc, ref, ref(0.0).q, t_final=t_final, dt=ts / 10)
    assert res.all_succeeded
    assert nmpc.log.fallbacks == 0
    assert float(np.hypot(*res.e[-1, :2])) < 1e-2
