"""
A robot's control loop on a MuJoCo TurtleBot3 Burger, recorded as a ROS 2 bag
===========================================================================

Needs the ``mujoco`` and ``ros`` extras. What a robot's node does at every
odometry message, with the robot simulated in MuJoCo (``tsfmpc.physics``:
mass, inertia, XL430 motors with their torque-speed line, tyres on a floor, a
ball caster, encoders): ten waypoints with a 0.3 m hairpin are timed by
``feasible_path`` within the Burger's limits; a ``ControlLoop`` runs
``LookaheadTaylorMPC(h=0.2, period=0.02)`` at 50 Hz on what the node sees, the
wheel odometry; the robot starts 3 cm off the path. Prints what the loop did,
how closely the true robot tracked the path, and how far its odometry drifted;
writes the run as a ROS 2 bag (``/odom``, ``/cmd_vel`` and the odometry's
``/tf``) into a temporary folder, or into OUTDIR with a figure.

Run: ``python examples/physics_turtlebot3.py [OUTDIR]``
"""

from __future__ import annotations

import collections
import sys
import tempfile
from pathlib import Path

import numpy as np

import tsfmpc
from tsfmpc import bags, physics

WAYPOINTS = [
    [0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [1.7, 0.05],
    [1.75, 0.15], [1.7, 0.25], [1.5, 0.3], [1.0, 0.3], [0.5, 0.3],
]  # fmt: skip
PERIOD = 0.02  # 50 Hz: the loop's period, and the plant's step
T0 = 1_700_000_000_000_000_000  # the bag's clock at t = 0, ns


def main(out: Path | None = None) -> dict[str, float]:
    """Run the loop; print and return its figures; write the bag."""
    limits = tsfmpc.TURTLEBOT3_BURGER
    reference = tsfmpc.feasible_path(WAYPOINTS, limits, accel_max=0.5)
    loop = tsfmpc.ControlLoop(
        tsfmpc.LookaheadTaylorMPC(h=0.2, period=PERIOD),
        reference,
        limits=limits,
        t0=0.0,
    )
    q0 = reference(0.0).q + [0.0, 0.03, 0.0]  # 3 cm off the path, at rest
    run, state = physics.turtlebot3_plant().start(q0, PERIOD)
    stamps, truth, odometry, commands = [], [], [], []
    for k in range(round(reference.t_max / PERIOD) + 25):  # a little past the end
        t = k * PERIOD
        pose = tuple(state.odometry[0].tolist())  # what the node receives
        v, omega, _ = loop.step(t, pose)
        stamps.append(t)
        truth.append(state.q[0])
        odometry.append(state.odometry[0])
        commands.append((v, omega))
        state = run.advance(np.array([[v, omega]]), 1)
        if state.status is not None:  # tipped over, left the floor...
            raise RuntimeError(f"the robot stopped: {state.status[0]}")
    t = np.array(stamps)
    truth_q, odo_q, u = np.array(truth), np.array(odometry), np.array(commands)
    on_path = t <= reference.t_max
    ref_q = reference(np.minimum(t, reference.t_max)).q
    gap = np.hypot(*(truth_q[:, :2] - ref_q[:, :2]).T)
    after = on_path & (t >= 5.0)
    drift = np.hypot(*(odo_q[:, :2] - truth_q[:, :2]).T)
    figures = {
        "rmse_true_position_m": float(np.sqrt(np.mean(gap[after] ** 2))),
        "max_true_position_error_m": float(gap[after].max()),
        "odometry_drift_m": float(drift[-1]),
        "final_speed_m_s": float(u[-1, 0]),
    }
    statuses = collections.Counter(str(s) for s in loop.log.status)
    print(f"steps: {dict(statuses)}")
    print(
        f"path of {reference.length:.2f} m in {reference.t_max:.1f} s; true pose "
        f"after 5 s: RMSE {figures['rmse_true_position_m']:.2e} m, worst "
        f"{figures['max_true_position_error_m']:.2e} m; odometry drifted "
        f"{figures['odometry_drift_m']:.2e} m from the truth; stopped at the end: "
        f"{figures['final_speed_m_s'] == 0.0}"
    )
    if out is None:
        with tempfile.TemporaryDirectory() as scratch:
            _write_bag(Path(scratch) / "physics_turtlebot3.bag", t, odo_q, u)
    else:
        Path(out).mkdir(parents=True, exist_ok=True)
        _write_bag(Path(out) / "physics_turtlebot3.bag", t, odo_q, u)
        _figure(Path(out), reference, truth_q, odo_q)
    return figures


def _write_bag(
    path: Path, t: np.ndarray, odometry: np.ndarray, commands: np.ndarray
) -> None:
    """Write /odom, /cmd_vel and /tf as the robot would; print the topics."""
    stamps = T0 + np.round(t * 1e9).astype(np.int64)
    bags.write_bag(
        path,
        odometry=bags.StampedPoses(stamps, odometry, "odom"),
        commands=bags.StampedCommands(stamps, commands),
        twists=commands,
        overwrite=True,
    )
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        topics = sorted(c.topic for c in reader.connections)
        count = reader.message_count
    print(f"bag: {count} messages on {', '.join(topics)}")


def _figure(
    out: Path,
    reference: tsfmpc.PathReference,
    truth: np.ndarray,
    odometry: np.ndarray,
) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    path = reference(np.linspace(0.0, reference.t_max, 400)).q
    ax.plot(path[:, 0], path[:, 1], "k--", lw=1, label="path (feasible_path)")
    ax.plot(truth[:, 0], truth[:, 1], label="true pose (MuJoCo)")
    ax.plot(odometry[:, 0], odometry[:, 1], ":", label="wheel odometry (fed back)")
    ax.plot(*np.array(WAYPOINTS).T, "k.", label="waypoints")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="center", fontsize=8)
    ax.set_title("ControlLoop at 50 Hz on a MuJoCo TurtleBot3 Burger")
    fig.savefig(out / "physics_turtlebot3.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
