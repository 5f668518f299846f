"""The plant protocol: another plant, its failures and odometry; resets; t_final."""

import numpy as np
import pytest

from tsfmpc import (
    PlantMismatch,
    SimulationError,
    SimulationResult,
    Status,
    TaylorMPC,
    circle,
    from_waypoints,
    simulate,
)
from tsfmpc.montecarlo import monte_carlo
from tsfmpc.simulation.plant import KinematicPlant, PlantState


class LagPlant:
    """A unicycle whose speed and turn rate follow the command with a lag.

    ``(v, w)' = (u - (v, w)) / tau`` per robot, integrated exactly over each
    step for the velocities and by the midpoint rule for the pose; the
    odometry integrates the commanded input (the encoders see the wheels'
    command, not the lag) with the same rule. A robot whose speed exceeds
    `v_tip` reports "tipped over" from then on.
    """

    def __init__(self, tau, v_tip=np.inf):
        self.tau, self.v_tip = tau, v_tip

    def start(self, q0, dt):
        return LagRun(self, q0, dt), PlantState(q0.copy(), q0.copy())


class LagRun:
    def __init__(self, plant, q0, dt):
        self.plant, self.dt = plant, dt
        self.q, self.odo = q0.copy(), q0.copy()
        self.vel = np.zeros((len(q0), 2))
        self.tipped = np.zeros(len(q0), dtype=bool)

    def advance(self, u, steps):
        a = 1.0 - np.exp(-self.dt / self.plant.tau)
        for _ in range(steps):
            new = self.vel + a * (u - self.vel)
            self.q = midpoint(self.q, 0.5 * (self.vel + new), self.dt)
            self.odo = midpoint(self.odo, u, self.dt)
            self.vel = new
        self.tipped |= np.abs(self.vel[:, 0]) > self.plant.v_tip
        status = ["tipped over" if t else None for t in self.tipped]
        return PlantState(self.q.copy(), self.odo.copy(), status)


def midpoint(q, vel, dt):
    th_mid = q[:, 2] + 0.5 * dt * vel[:, 1]
    return q + dt * np.stack(
        [vel[:, 0] * np.cos(th_mid), vel[:, 0] * np.sin(th_mid), vel[:, 1]], -1
    )


REF = circle(radius=2.0, speed=1.0)
KW = {"t_final": 3.0, "dt": 0.01}


def test_another_plant_runs_the_loop_the_protocol_describes():
    """A lag plant through simulate equals the loop written out by hand, bit for bit."""
    ctrl = TaylorMPC(h=0.5)
    q0 = REF(0.0).q + np.array([[0.2, -0.1, 0.1], [-0.1, 0.3, -0.2]])
    res = simulate(ctrl, REF, q0, plant=LagPlant(tau=0.05), **KW)
    run, state = LagPlant(tau=0.05).start(q0.copy(), 0.01)
    q = [state.q]
    for k in range(300):
        u = ctrl(k * 0.01, state.q, REF(k * 0.01))
        state = run.advance(u, 1)
        q.append(state.q)
    np.testing.assert_array_equal(res.q, np.array(q))
    assert res.all_succeeded
    # the lag is seen: not the kinematic plant's run, yet it converges
    kinematic = simulate(ctrl, REF, q0, **KW)
    assert np.abs(res.q - kinematic.q).max() > 1e-3
    assert np.abs(res.e[-1]).max() < 0.05
    assert res.metadata["plant"] == {"type": "LagPlant"}


def test_a_held_command_is_advanced_in_one_call_between_events():
    """With a period of 10 steps and records every 5, the plant sees 5-step holds."""
    seen = []

    class Counting(LagPlant):
        def start(self, q0, dt):
            run, state = super().start(q0, dt)
            advance = run.advance
            run.advance = lambda u, steps: seen.append(steps) or advance(u, steps)
            return run, state

    res = simulate(
        TaylorMPC(h=0.5), REF, REF(0.0).q, plant=Counting(tau=0.05),
        control_period=0.1, record_every=5, **KW,
    )  # fmt: skip
    assert set(seen) == {5}
    assert len(res.t) == 61


def test_plant_failures_are_per_robot_failures():
    ctrl = TaylorMPC(h=0.2)
    # robot 1 starts 1.5 m behind: the law asks for a fast catch-up and it tips
    q0 = REF(0.0).q + np.array([[0.0, 0.0, 0.0], [0.0, -1.5, 0.0], [0.05, 0, 0]])
    plant = LagPlant(tau=0.05, v_tip=3.0)
    res = simulate(ctrl, REF, q0, plant=plant, ignore_errors=True, **KW)
    assert res.success.tolist() == [True, False, True]
    assert list(res.status) == [Status.SUCCESS, Status.PLANT_FAILED, Status.SUCCESS]
    (failure,) = res.failures
    assert failure.robot == 1
    assert "tipped over" in failure.reason
    after = res.t > failure.t
    assert np.isnan(res.q[after, 1]).all()
    assert np.isfinite(res.q[~after, 1]).all()
    assert len(res.t) == 301  # the others run to the end
    with pytest.raises(SimulationError, match="robot 1: the plant failed at t="):
        simulate(ctrl, REF, q0, plant=plant, **KW)
    # one robot alone: its failure ends the record
    alone = simulate(ctrl, REF, q0[1], plant=plant, ignore_errors=True, **KW)
    assert alone.status == Status.PLANT_FAILED
    assert alone.t[-1] == pytest.approx(failure.t)


def test_odometry_is_recorded_and_can_be_fed_back(tmp_path):
    ctrl = TaylorMPC(h=0.5)
    q0 = REF(0.0).q + np.array([[0.2, -0.1, 0.1], [-0.1, 0.3, -0.2]])
    truth = simulate(ctrl, REF, q0, plant=LagPlant(tau=0.05), **KW)
    assert truth.q_odometry.shape == truth.q.shape
    # the odometry integrates the command, the robot lags behind it
    assert np.abs(truth.q_odometry - truth.q).max() > 1e-3
    np.testing.assert_array_equal(truth.q_measured, truth.q[:-1])
    odo = simulate(ctrl, REF, q0, plant=LagPlant(tau=0.05), feedback="odometry", **KW)
    np.testing.assert_array_equal(odo.q_measured, odo.q_odometry[:-1])
    assert odo.metadata["feedback"] == "odometry"
    back = SimulationResult.load(odo.save(tmp_path / "odo"))
    np.testing.assert_array_equal(back.q_odometry, odo.q_odometry)
    with pytest.raises(ValueError, match="`feedback` = 'odometry' needs a plant"):
        simulate(ctrl, REF, q0, feedback="odometry", **KW)
    with pytest.raises(ValueError, match="`feedback` must be one of"):
        simulate(ctrl, REF, q0, feedback="gps", **KW)


def test_the_kinematic_plant_odometry_drifts_only_with_a_mismatch():
    ctrl, q0 = TaylorMPC(h=0.5), REF(0.0).q + [0.2, -0.1, 0.1]
    ideal = simulate(ctrl, REF, q0, plant=KinematicPlant(odometry=True), **KW)
    np.testing.assert_array_equal(ideal.q_odometry, ideal.q)
    slip = KinematicPlant(PlantMismatch(k_v=0.9), odometry=True)
    off = simulate(ctrl, REF, q0, plant=slip, feedback="odometry", **KW)
    # the controller tracks its odometry, the robot is 10 % short of it
    assert np.abs(off.e[-1, :2]).max() > 0.05
    assert simulate(ctrl, REF, q0, **KW).q_odometry is None


def test_the_kinematic_plant_through_the_array_protocol_is_bit_for_bit(rng):
    """The loop's component path and the protocol's array path agree exactly."""

    class Wrapped:
        def __init__(self, plant):
            self.plant = plant

        def start(self, q0, dt):
            return self.plant.start(q0, dt)

    ctrl = TaylorMPC(h=0.2)
    q0 = REF(0.0).q + rng.normal(scale=0.3, size=(4, 3))
    mismatch = PlantMismatch(k_v=np.array([1.0, 0.9, 1.1, 0.8]))
    direct = simulate(ctrl, REF, q0, plant=mismatch, **KW)
    wrapped = simulate(ctrl, REF, q0, plant=Wrapped(KinematicPlant(mismatch)), **KW)
    np.testing.assert_array_equal(wrapped.q, direct.q)
    np.testing.assert_array_equal(wrapped.u, direct.u)


def test_a_plant_that_breaks_the_protocol_is_named():
    class NoStart:
        pass

    class BadShape(LagPlant):
        def start(self, q0, dt):
            run, _ = super().start(q0, dt)
            return run, PlantState(np.zeros((len(q0), 2)))

    with pytest.raises(TypeError, match="`plant` must be a PlantMismatch or a Plant"):
        simulate(TaylorMPC(h=0.5), REF, REF(0.0).q, plant=NoStart(), **KW)
    with pytest.raises(ValueError, match=r"plant's `q` must have shape \(1, 3\)"):
        simulate(TaylorMPC(h=0.5), REF, REF(0.0).q, plant=BadShape(0.1), **KW)


class Resetting:
    """A stateful controller: it counts its calls since its last reset."""

    def __init__(self):
        self.resets, self.calls = [], 0

    def reset(self, reference):
        self.resets.append(reference)
        self.calls = 0

    def __call__(self, t, q, ref):
        if t == 0.0 and self.calls:
            raise AssertionError("a run started without a reset")
        self.calls += 1
        return TaylorMPC(h=0.5)(t, q, ref)


def test_simulate_and_each_monte_carlo_chunk_reset_the_controller():
    ctrl = Resetting()
    simulate(ctrl, REF, REF(0.0).q, **KW)
    simulate(ctrl, REF, REF(0.0).q, **KW)
    assert ctrl.resets == [REF, REF]  # the reference object, once per run
    monte_carlo(
        ctrl, REF, np.zeros((5, 3)), t_final=1.0, dt=0.01, chunk_size=2
    )  # three chunks, each on its own copy, each reset
    assert len(ctrl.resets) == 2  # the caller's controller is left alone


def test_t_final_none_runs_to_the_end_of_the_reference():
    ref = from_waypoints([[0, 0], [1, 0], [1, 1]], speed=0.3)
    res = simulate(TaylorMPC(h=0.5), ref, ref(0.0).q, dt=0.01)
    n = int(np.floor(ref.t_max / 0.01 + 1e-9))
    assert len(res.t) == n + 1
    assert res.t[-1] <= ref.t_max + 1e-9
    assert res.metadata["t_final"] == pytest.approx(n * 0.01)
    with pytest.raises(ValueError, match="`t_final` must be given for a reference"):
        simulate(TaylorMPC(h=0.5), REF, REF(0.0).q, dt=0.01)
    with pytest.raises(ValueError, match=r"the nearest are 0\.3 and 0\.4"):
        simulate(TaylorMPC(h=0.5), REF, REF(0.0).q, t_final=0.35, dt=0.1)


def test_a_control_loop_resets_its_controller_once_before_the_first_command():
    from tsfmpc import ControlLoop

    ctrl = Resetting()
    loop = ControlLoop(ctrl, REF, t0=0.0)
    assert ctrl.resets == [REF]
    loop.step(0.0, tuple(REF(0.0).q.tolist()))
    loop.step(0.01, tuple(REF(0.01).q.tolist()))
    assert ctrl.resets == [REF]
