"""python-control systems (the `control` extra): the loop and its linearization."""

from __future__ import annotations

import control
import numpy as np
import pytest

import tsfmpc
from tsfmpc.control_systems import (
    closed_loop,
    controller_system,
    linearized_error_dynamics,
    unicycle_system,
)
from tsfmpc.montecarlo import poses_from_errors

Q0 = [0.1, -0.1, 1.0]


def test_continuous_loop_agrees_with_simulate_to_the_held_input_order() -> None:
    ref = tsfmpc.figure_eight()
    controller = tsfmpc.TaylorMPC(h=0.1)
    grid = np.linspace(0.0, 2.0, 201)
    response = control.input_output_response(
        closed_loop(controller, ref),
        grid,
        initial_state=Q0,
        solve_ivp_method="RK45",
        solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-12},  # its own error << dt
    )
    gaps = []
    for dt in (5e-3, 2.5e-3, 1.25e-3, 6.25e-4):
        sim = tsfmpc.simulate(controller, ref, Q0, t_final=2.0, dt=dt)
        every = round(0.01 / dt)
        gaps.append(np.abs(sim.q[::every].T - response.states).max())
    # simulate holds the input over dt: first order in dt (ratios 2.05, 2.02,
    # 2.01 measured)
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    np.testing.assert_allclose(ratios, 2.0, atol=0.1)
    assert gaps[-1] < 1e-3
    np.testing.assert_allclose(
        response.outputs[3:, 0], controller(0.0, np.array(Q0), ref(0.0)), rtol=1e-12
    )


def test_discrete_loop_equals_the_sampled_simulation() -> None:
    ref = tsfmpc.figure_eight()
    ts = 0.05
    controller = tsfmpc.TaylorMPC(h=0.1, period=ts)
    loop = closed_loop(controller, ref)
    assert loop.dt == ts
    response = control.input_output_response(loop, np.arange(41) * ts, initial_state=Q0)
    sim = tsfmpc.simulate(
        controller, ref, Q0, t_final=2.0, dt=ts / 50, control_period=ts
    )
    # the discrete plant is the exact arc, simulate's RK4 is exact in the
    # heading and O(dt^4) in position: 3.4e-14 m measured
    np.testing.assert_allclose(response.states, sim.q[::50].T, rtol=0, atol=1e-12)


@pytest.mark.parametrize("h", [0.05, 0.1, 0.3, 1.0])
@pytest.mark.parametrize(
    ("reference", "t"),
    [
        (tsfmpc.circle(radius=1.0, speed=0.5), 1.0),
        (tsfmpc.circle(radius=2.0, speed=1.0, clockwise=True), 3.0),
        (tsfmpc.figure_eight(), 1.3),
        (tsfmpc.limacon(), 7.0),
    ],
)
def test_linearized_poles_are_the_theory(reference, t: float, h: float) -> None:
    # docs/theory.md, section 5: both outputs at -1/h, the lateral mode at
    # the rate |omega_r|
    sys = linearized_error_dynamics(tsfmpc.TaylorMPC(h=h), reference, t)
    omega_r = float(reference(t).omega)
    expected = np.sort([-1.0 / h, -1.0 / h, -abs(omega_r)])
    poles = np.sort(sys.poles())
    np.testing.assert_allclose(poles.imag, 0.0, atol=1e-9)
    np.testing.assert_allclose(poles.real, expected, rtol=0, atol=1e-9)


def test_linearization_agrees_with_python_controls_own() -> None:
    # the same dynamics as an nlsys, linearized by python-control (forward
    # differences, eps = 1e-6: agreement to ~1e-5)
    ref = tsfmpc.figure_eight()
    controller = tsfmpc.TSFMPC(h=0.2)
    t = 1.3
    sample = ref(t)

    def rate(_t, e, d, _params):
        q = poses_from_errors(sample.q, e)
        u = controller(t, q, sample) + d
        return tsfmpc.error_dynamics(e, u, sample.v, sample.omega)

    nl = control.nlsys(rate, None, inputs=2, outputs=3, states=3)
    theirs = nl.linearize(np.zeros(3), np.zeros(2))
    ours = linearized_error_dynamics(controller, ref, t)
    np.testing.assert_allclose(ours.A, theirs.A, atol=1e-5)
    np.testing.assert_allclose(ours.B, theirs.B, atol=1e-5)


def test_systems_are_named_for_interconnection() -> None:
    plant = unicycle_system(tsfmpc.PlantMismatch(k_v=0.8))
    ctrl = controller_system(tsfmpc.Kanayama(), tsfmpc.circle())
    assert plant.input_labels == ["v", "omega"]
    assert plant.output_labels == ["x", "y", "theta"]
    assert ctrl.input_labels == ["x", "y", "theta"]
    assert ctrl.nstates == 0
    loop = closed_loop(tsfmpc.Kanayama(), tsfmpc.circle())
    assert loop.output_labels == ["x", "y", "theta", "v", "omega"]
    # the plant's mismatch acts: 0.8 of the commanded speed
    np.testing.assert_allclose(
        plant.updfcn(0.0, np.zeros(3), np.array([1.0, 0.0]), {}), [0.8, 0.0, 0.0]
    )
    with pytest.raises(ValueError, match="has a period"):
        linearized_error_dynamics(
            tsfmpc.TaylorMPC(h=0.1, period=0.02), tsfmpc.circle(), 0
        )
