"""tsfmpc.physics: the MuJoCo robots against their published figures.

Run as a script, it prints each robot's top speed, turn rate, acceleration and
wheel sinking, and the idealised plant's distance from the kinematic unicycle
(the figures docs/physics.md quotes).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

import tsfmpc
from tsfmpc import montecarlo, physics
from tsfmpc.physics import JACKAL, TURTLEBOT3, PhysicsPlant

PERIOD = 0.02
# published maxima: ROBOTIS e-Manual (TurtleBot3 Burger), jackal_control
PUBLISHED = {TURTLEBOT3.name: (0.22, 2.84), JACKAL.name: (2.0, 4.0)}
ROBOTS = [TURTLEBOT3, JACKAL]


def steady_rates(
    robot: physics.Robot, u: tuple[float, float], timestep: float | None = None
) -> tuple[float, float]:
    """Speed and turn rate over 1 s after 1 s at a held command."""
    run, _ = PhysicsPlant(robot, timestep=timestep).start(np.zeros((1, 3)), PERIOD)
    command = np.array([u])
    for _ in range(50):
        run.advance(command, 1)
    start = run.pose[0]
    for _ in range(50):
        run.advance(command, 1)
    end = run.pose[0]
    assert run.status.tolist() == ["ok"]
    return float(np.hypot(*(end[:2] - start[:2]))), float(end[2] - start[2])


def full_command_deviation(
    robot: physics.Robot, timestep: float | None = None
) -> tuple[float, float]:
    """Relative deviation of top speed and turn rate from the published ones."""
    v_pub, w_pub = PUBLISHED[robot.name]
    v, _ = steady_rates(robot, (v_pub, 0.0), timestep)
    _, w = steady_rates(robot, (0.0, w_pub), timestep)
    return v / v_pub - 1.0, w / w_pub - 1.0


def step_response(
    robot: physics.Robot, timestep: float | None = None
) -> tuple[float, float]:
    """Time to 90 % of full speed from rest (s) and its mean acceleration."""
    v_pub = PUBLISHED[robot.name][0]
    plant = PhysicsPlant(robot, timestep=timestep)
    dt = plant.dt  # one physics step at a time
    run, _ = plant.start(np.zeros((1, 3)), dt)
    x_prev = 0.0
    for k in range(1, round(1.0 / dt) + 1):
        run.advance(np.array([[v_pub, 0.0]]), 1)
        x = run.pose[0, 0]
        if (x - x_prev) / dt > 0.9 * v_pub:
            return k * dt, 0.9 * v_pub / (k * dt)
        x_prev = x
    raise AssertionError("never reached 90 % of full speed")


def deepest_sinking(robot: physics.Robot, timestep: float | None = None) -> float:
    """Largest wheel penetration (m) at rest, at full speed and turning (3 s each)."""
    model = physics.load_model(robot, timestep=timestep)
    deepest = 0.0
    v_pub, w_pub = PUBLISHED[robot.name]
    for u in ((0.0, 0.0), (v_pub, 0.0), (0.0, w_pub)):
        data = mujoco.MjData(model)
        data.ctrl[:] = np.repeat(robot.wheel_speeds(u), len(robot.left_wheels), axis=-1)
        for _ in range(round(3.0 / model.opt.timestep)):
            mujoco.mj_step(model, data)
            for c in data.contact[: data.ncon]:
                deepest = max(deepest, -c.dist)
    return deepest


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_full_command_within_5_percent_of_published(robot: physics.Robot) -> None:
    """Straight-line speed and on-the-spot turn rate at the published maxima.

    The TurtleBot3's turn falls 2.6 % short: its XL430s at 12.6 V turn at most
    6.71 rad/s, and 2.84 rad/s asks 6.88 rad/s of each wheel.
    """
    dv, dw = full_command_deviation(robot)
    assert abs(dv) < 0.05, f"{robot.name}: speed {dv:+.1%} from published"
    assert abs(dw) < 0.05, f"{robot.name}: turn rate {dw:+.1%} from published"


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_acceleration_is_plausible(robot: physics.Robot) -> None:
    """Full speed from rest within 0.25 s, never faster than friction allows.

    Friction bounds a robot's acceleration by mu g (mu = 1, all weight on
    driven wheels for the Jackal; the Burger's caster carries part of it), so a
    mean acceleration above 1.1 g would be a modelling error; below
    0.9 v_max / 0.25 s the motors would be implausibly weak.
    """
    t90, accel = step_response(robot)
    assert t90 < 0.25, f"{robot.name}: 90 % of full speed after {t90:.3f} s"
    assert accel < 1.1 * 9.81, f"{robot.name}: {accel:.1f} m/s^2 beats friction"


@pytest.mark.parametrize(
    ("robot", "bound"),
    # a 0.1 mm loss of radius is 0.3 % of the Burger's speed, 0.1 % of Jackal's
    [(TURTLEBOT3, 1e-4), (JACKAL, 1.5e-3)],
    ids=lambda r: getattr(r, "name", ""),
)
def test_wheels_do_not_sink(robot: physics.Robot, bound: float) -> None:
    assert deepest_sinking(robot) < bound


def test_caster_carries_weight_but_no_traction() -> None:
    """The Burger's ball caster: a frictionless contact, a minority of the load."""
    model = physics.load_model(TURTLEBOT3)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, 250)
    caster = model.geom("caster").id
    normal = {}
    for i, c in enumerate(data.contact[: data.ncon]):
        force = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, force)
        normal[int(c.geom2) if c.geom1 == model.geom("floor").id else int(c.geom1)] = (
            force[0],
            c.dim,
        )
    weight = model.body_subtreemass[model.body("base_footprint").id] * 9.81
    assert normal[caster][1] == 1  # no friction at the caster
    # the centre of mass is 0.032 m behind the axle, the caster 0.081 m: ~40 %
    assert 0.2 < normal[caster][0] / weight < 0.5


def arcs(q0: np.ndarray, u: np.ndarray, period: float) -> np.ndarray:
    """Integrate the kinematic unicycle under held commands, exactly (arcs)."""
    q = [np.asarray(q0, dtype=float)]
    for v, w in u:
        x, y, th = q[-1]
        q.append(
            np.array(
                [
                    x + v / w * (math.sin(th + w * period) - math.sin(th)),
                    y - v / w * (math.cos(th + w * period) - math.cos(th)),
                    th + w * period,
                ]
            )
        )
    return np.array(q)


def idealised_turtlebot3(folder: Path) -> physics.Robot:
    """Return the Burger with slip and drive inertia switched off (test-only).

    Ten times the gravity gives ten times the traction and the tipping
    margin at the same inertia (no slip), a five times stiffer velocity loop
    with unbounded torque makes the wheels follow their set points in 1.3 ms,
    and a 0.5 ms step keeps the stiffer contact resolved.
    """
    text = TURTLEBOT3.model_path.read_text()
    text = text.replace(
        'timestep="0.002"', 'timestep="0.0005" gravity="0 0 -98.1"'
    ).replace('solref="0.004 1"', 'solref="0.001 1"')
    text = re.sub(
        r'kv="0.2348" ctrlrange="[^"]+"\s+forcerange="[^"]+"',
        'kv="1.174" ctrlrange="-100 100" forcerange="-1000 1000"',
        text,
    )
    path = folder / "idealised_turtlebot3.xml"
    path.write_text(text)
    return dataclasses.replace(TURTLEBOT3, model_file=path, v_max=10.0, omega_max=10.0)


def idealised_gap(folder: Path) -> float:
    """Largest distance (m) between the idealised plant and the unicycle, 10 s."""
    t = np.arange(500) * PERIOD
    u = np.stack((0.1 + 0.03 * np.sin(0.7 * t), 0.5 * np.sin(0.5 * t) + 0.2), -1)
    run, _ = PhysicsPlant(idealised_turtlebot3(folder)).start(np.zeros((1, 3)), PERIOD)
    poses = [run.pose[0]]
    for k in range(len(u)):
        run.advance(u[k : k + 1], 1)
        poses.append(run.pose[0])
    exact = arcs(np.zeros(3), u, PERIOD)
    return float(np.hypot(*(np.array(poses)[:, :2] - exact[:, :2]).T).max())


@pytest.mark.slow
def test_idealised_plant_is_the_kinematic_unicycle(tmp_path: Path) -> None:
    """Without slip and drive lag, physics is the law's model: 1 mm over 10 s."""
    assert idealised_gap(tmp_path) < 1e-3


def test_batch_robot_equals_robot_alone() -> None:
    """A robot's run does not depend on its batch (one model and state each)."""
    q0 = np.array([[0.0, 0.0, 0.0], [1.0, -2.0, 0.5], [0.3, 0.1, -2.0]])
    u = np.array([[0.1, 0.3], [0.2, -0.5], [0.0, 1.0]])
    batch, _ = physics.turtlebot3_plant(threads=2).start(q0, PERIOD)
    for _ in range(20):
        batch.advance(u, 1)
    alone, _ = physics.turtlebot3_plant(threads=1).start(q0[1], PERIOD)
    for _ in range(20):
        alone.advance(u[1:2], 1)
    # same model, same state, same steps: bit for bit
    np.testing.assert_array_equal(batch.pose[1], alone.pose[0])
    np.testing.assert_array_equal(batch.odometry[1], alone.odometry[0])


def test_a_plant_pickles_for_worker_processes() -> None:
    """monte_carlo's executors send the plant to other processes."""
    plant = physics.turtlebot3_plant(friction=[0.9, 1.1])
    copy = pickle.loads(pickle.dumps(plant))
    runs = [p.start(np.zeros((2, 3)), PERIOD)[0] for p in (plant, copy)]
    states = [run.advance(np.array([[0.1, 0.2], [0.1, 0.2]]), 5) for run in runs]
    np.testing.assert_array_equal(states[0].q, states[1].q)


def test_initial_pose_is_where_the_robot_starts() -> None:
    q0 = np.array([[1.0, 2.0, 3.0], [-1.0, 0.5, -3.1]])
    run, state = physics.jackal_plant().start(q0, PERIOD)
    assert state.status is None  # all running
    # settled on its tyres: within the tyres' sinking of the pose asked for
    np.testing.assert_allclose(run.pose, q0, atol=1e-3)
    np.testing.assert_array_equal(run.odometry, q0)


def test_odometry_drifts_from_truth_by_encoder_and_slip() -> None:
    """Odometry follows the truth on a diff drive, drifts on a skid-steer turn."""
    for make, bound in ((physics.turtlebot3_plant, 5e-3), (physics.jackal_plant, 1.0)):
        run, _ = make().start(np.zeros((1, 3)), PERIOD)
        for _ in range(100):
            run.advance(np.array([[0.1, 0.5]]), 1)
        gap = float(np.hypot(*(run.odometry[0, :2] - run.pose[0, :2])))
        assert gap < bound
        assert gap > 0.0  # quantised encoders and slip: never exact


def test_encoder_ticks_are_whole_pulses() -> None:
    angle = np.array([[2 * np.pi * 1.5, -2 * np.pi * 0.25]])
    np.testing.assert_array_equal(
        physics.encoder_ticks(angle, TURTLEBOT3), [[6144.0, -1024.0]]
    )


def test_odometry_integration_matches_an_arc() -> None:
    """The RK2 step of a constant-curvature increment: error O(dtheta^3)."""
    # 100 ticks left, 120 right on the Burger: an arc of 0.0557 rad
    q = physics.integrate_odometry(np.zeros(3), np.array([100.0, 120.0]), TURTLEBOT3)
    ds, dth = TURTLEBOT3.unicycle_from_ticks(100.0, 120.0)
    exact = arcs(np.zeros(3), np.array([[ds, dth]]), 1.0)[-1]
    # chord vs arc: relative error dtheta^2 / 24 = 1.3e-4 of ds
    np.testing.assert_allclose(q, exact, atol=2e-4 * ds)


# -- statuses and bad input ---------------------------------------------------
def variant(folder: Path, robot: physics.Robot, old: str, new: str) -> physics.Robot:
    text = robot.model_path.read_text()
    assert old in text
    path = folder / f"{robot.name}_variant.xml"
    path.write_text(text.replace(old, new))
    return dataclasses.replace(robot, model_file=path)


def test_a_robot_that_leaves_the_floor_is_stopped_not_the_batch(
    tmp_path: Path,
) -> None:
    floating = variant(
        tmp_path, TURTLEBOT3, 'integrator="implicitfast"', 'gravity="0 0 1"'
    )
    run, _ = PhysicsPlant(floating).start(np.zeros((1, 3)), PERIOD)
    for _ in range(50):
        run.advance(np.zeros((1, 2)), 1)
    assert run.status.tolist() == [physics.LEFT_FLOOR]


def test_a_robot_that_tips_over_is_stopped(tmp_path: Path) -> None:
    # its centre of mass 0.5 m up: a full-speed reversal pitches it over
    top_heavy = variant(
        tmp_path,
        TURTLEBOT3,
        '<inertial pos="-0.032 0 0.080"',
        '<inertial pos="-0.032 0 0.5"',
    )
    run, _ = PhysicsPlant(top_heavy).start(np.zeros((1, 3)), PERIOD)
    for k in range(100):
        run.advance(np.array([[0.22 if k < 50 else -0.22, 0.0]]), 1)
    assert run.status.tolist() == [physics.TIPPED_OVER]


def test_non_finite_command_stops_that_robot_only() -> None:
    run, _ = physics.turtlebot3_plant().start(np.zeros((2, 3)), PERIOD)
    run.advance(np.array([[np.nan, 0.0], [0.1, 0.0]]), 1)
    before = run.pose
    run.advance(np.array([[0.1, 0.0], [0.1, 0.0]]), 1)
    assert run.status.tolist() == [physics.NON_FINITE_COMMAND, physics.OK]
    np.testing.assert_array_equal(run.pose[0], before[0])
    assert run.pose[1, 0] > before[1, 0]


def test_a_state_that_blows_up_is_a_status(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a wheel servo of absurd gain with no armature: MuJoCo's accelerations
    # overflow, it resets the robot, and the plant says so
    monkeypatch.chdir(tmp_path)  # where MuJoCo writes its MUJOCO_LOG.TXT
    unstable = variant(
        tmp_path, TURTLEBOT3, 'integrator="implicitfast"', 'integrator="Euler"'
    )
    unstable = variant(
        tmp_path,
        unstable,
        'kv="0.2348" ctrlrange="-6.707 6.707"',
        'kv="1e12" ctrlrange="-6.707 6.707"',
    )
    unstable = variant(
        tmp_path, unstable, 'forcerange="-1.575 1.575"', 'forcerange="-1e30 1e30"'
    )
    run, _ = PhysicsPlant(unstable).start(np.zeros((1, 3)), PERIOD)
    run.advance(np.array([[0.22, 0.0]]), 1)
    assert run.status.tolist() == [physics.NON_FINITE_STATE]


def test_model_that_does_not_load(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"its model .*missing.xml could not be read"):
        physics.load_model(
            dataclasses.replace(TURTLEBOT3, model_file=tmp_path / "missing.xml")
        )
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><geom type='spher'/></worldbody></mujoco>")
    with pytest.raises(ValueError, match="could not be read"):
        PhysicsPlant(dataclasses.replace(TURTLEBOT3, model_file=broken))


def test_model_without_the_robots_wheels(tmp_path: Path) -> None:
    robot = variant(tmp_path, TURTLEBOT3, 'name="wheel_left" joint', 'name="x" joint')
    with pytest.raises(ValueError, match="must be the velocity actuator 'wheel_left'"):
        physics.load_model(robot)


def test_step_that_is_not_whole_physics_steps() -> None:
    with pytest.raises(ValueError, match=r"`dt` \(0.003 s\) must be a whole number"):
        physics.turtlebot3_plant().start(np.zeros(3), 0.003)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="`friction` must be a positive float"):
        physics.turtlebot3_plant(friction=-1.0)
    plant = physics.turtlebot3_plant(mass_scale=[1.0, 1.2])
    with pytest.raises(ValueError, match=r"one value per robot \(3\)"):
        plant.start(np.zeros((3, 3)), PERIOD)
    run, _ = plant.start(np.zeros((2, 3)), PERIOD)
    with pytest.raises(ValueError, match=r"`u` must have shape \(2, 2\)"):
        run.advance(np.zeros((1, 2)), 1)
    with pytest.raises(ValueError, match="`steps` must be a positive integer"):
        run.advance(np.zeros((2, 2)), 0)
    with pytest.raises(ValueError, match="`q0` must have shape"):
        plant.start(np.zeros((2, 2)), PERIOD)
    with pytest.raises(TypeError, match=r"`robot` must be a tsfmpc\.physics\.Robot"):
        PhysicsPlant("turtlebot3")  # type: ignore[arg-type]


# -- through simulate and monte_carlo ----------------------------------------
@pytest.mark.slow
def test_simulate_drives_the_physics_plant_on_the_circle() -> None:
    """TurtleBot3, circle(0.5 m, 0.15 m/s), 50 Hz: the issue's 5 mm target.

    Fed the true pose the law tracks to 0.2 mm (bench_physics prints every
    controller); fed the odometry it tracks the odometry, which drifts.
    """
    ref = tsfmpc.circle(radius=0.5, speed=0.15)
    runs = {
        feedback: tsfmpc.simulate(
            tsfmpc.TaylorMPC(h=0.2),
            ref,
            ref(0.0).q,
            t_final=20.0,
            dt=PERIOD,
            control_period=PERIOD,
            plant=physics.turtlebot3_plant(),
            feedback=feedback,
        )
        for feedback in ("truth", "odometry")
    }
    truth = tsfmpc.summarize(runs["truth"], t_start=10.0).rmse_position
    assert truth < 5e-3
    res = runs["odometry"]
    drift = np.hypot(*(res.q_odometry[-1, :2] - res.q[-1, :2]))
    # the controller sees the odometry: truth is off by about the drift
    assert 1e-4 < drift < 0.05
    assert tsfmpc.summarize(res, t_start=10.0).rmse_position > truth


def test_a_failed_robot_is_a_failure_of_the_run_not_an_exception(
    tmp_path: Path,
) -> None:
    floating = variant(
        tmp_path, TURTLEBOT3, 'integrator="implicitfast"', 'gravity="0 0 1"'
    )
    ref = tsfmpc.line(speed=0.1)
    res = tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.2),
        ref,
        np.stack([ref(0.0).q] * 2),
        t_final=1.0,
        dt=PERIOD,
        plant=PhysicsPlant(floating),
        ignore_errors=True,  # else simulate raises SimulationError with them
    )
    assert not res.success.any()
    assert all("left the floor" in f.reason for f in res.failures)


def test_monte_carlo_takes_the_physics_plant_unchanged() -> None:
    errors = np.array([[0.02, 0.0, 0.0], [0.0, -0.02, 0.05]])
    table = montecarlo.monte_carlo(
        tsfmpc.TaylorMPC(h=0.2),
        tsfmpc.circle(radius=0.5, speed=0.15),
        errors,
        t_final=2.0,
        dt=PERIOD,
        control_period=PERIOD,
        plant=physics.turtlebot3_plant(),
    )
    assert not table.columns["diverged"].any()
    assert (table.columns["tail_max_error"] < 0.03).all()


@pytest.mark.slow
def test_study_physics_quick(tmp_path: Path) -> None:
    from tsfmpc.studies import physics as physics_study
    from tsfmpc.studies.physics import CONTROLLERS, FOLLOWERS

    table = physics_study(tmp_path, quick=True)
    c = table.columns
    # 2 robots x 9 controllers x 2 seeds, on the circle at 50 Hz, and two
    # of them fed the odometry
    assert len(c["rmse"]) == 2 * (9 + 2) * 2
    fed = c["feedback"] == "odometry"
    assert set(c["controller"][fed]) == {"TS-FMPC", "TS-FMPC look-ahead"}
    assert set(c["controller"]) == set(CONTROLLERS)
    assert {"TS-FMPC", "Kanayama", "NMPC", "RPP", "MPPI"} <= set(CONTROLLERS)
    # the Burger's trackers follow the circle on every seed within a few
    # centimetres of the timed reference; every controller, the followers
    # too, within 10 cm of its path over the second half of the 4 s run
    # (offsets of std 5 cm; RPP's look-ahead of at least 0.3 m closes them in
    # metres of path, more than the 0.3 m this run drives)
    burger = c["robot"] == "turtlebot3"
    followers = np.isin(c["controller"], FOLLOWERS)
    assert (c["rmse"][burger & ~followers] < 0.05).all()
    assert (c["cross_track"][burger] < 0.1).all()
    text = (tmp_path / "physics.md").read_text()
    assert "TS-FMPC against TaylorMPC" in text
    assert "TS-FMPC against Kanayama" in text
    assert "TS-FMPC look-ahead against Lookahead" in text
    assert "TS-FMPC look-ahead against TS-FMPC" in text
    assert "## Distance to the path" in text
    assert "## Fed the wheel odometry" in text
    # the Burger's odometry drifts (slip, whole encoder pulses), a little
    drift = c["drift"][burger]
    assert ((drift > 0) & (drift < 0.1)).all()
    assert (tmp_path / "physics.png").exists()


# -- the command line -----------------------------------------------------------
def test_cli_simulate_on_a_physics_robot(tmp_path: Path, capsys) -> None:
    from tsfmpc.cli import main

    args = ["simulate", "--robot", "jackal", "--reference", "line", "--t-final", "2"]
    assert main([*args, "--q0", "0", "0.05", "0", "--controller", "lookahead"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rmse_position_m"] < 0.1  # line() at 1 m/s: within the Jackal's


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--feedback", "odometry"], "needs a robot with wheel encoders"),
        (["--robot", "jackal", "--kv", "0.9"], "has its own motors"),
        (
            ["--robot", "turtlebot3", "--dt", "0.003", "--t-final", "0.3"],
            "physics steps",
        ),
    ],
)
def test_cli_simulate_refuses(flags, message, capsys) -> None:
    from tsfmpc.cli import main

    assert main(["simulate", *flags]) == 2
    assert message in capsys.readouterr().err


if __name__ == "__main__":
    import sys
    import tempfile

    # ``--timestep 0.004``: the same figures at another physics step
    step = float(sys.argv[2]) if sys.argv[1:2] == ["--timestep"] else None
    print(f"physics step: {step or 0.002} s")
    print(
        f"{'robot':20s} {'speed':>8s} {'turn':>8s} {'t90 [s]':>8s} "
        f"{'accel [m/s^2]':>14s} {'sinking [mm]':>13s}"
    )
    for r in ROBOTS:
        dv, dw = full_command_deviation(r, step)
        t90, acc = step_response(r, step)
        print(
            f"{r.name:20s} {dv:+8.1%} {dw:+8.1%} {t90:8.3f} {acc:14.1f} "
            f"{1e3 * deepest_sinking(r, step):13.3f}"
        )
    with tempfile.TemporaryDirectory() as folder:
        gap = idealised_gap(Path(folder))
    print(f"idealised TurtleBot3 vs kinematic unicycle, 10 s: {1e3 * gap:.3f} mm")
