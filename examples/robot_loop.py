"""
A robot's control loop: ControlLoop at 50 Hz on a feasible U-turn
=================================================================

What a robot's node does at every odometry message, here with a simulated
TurtleBot3 Burger: ten waypoints with a 0.3 m hairpin are timed by
``feasible_path`` within the robot's limits (the nominal-speed spline of the
same points asks its wheels for 1.7x what they can do); a ``ControlLoop``
runs ``LookaheadTaylorMPC(h=0.2, period=0.02)`` (the paper's law leaves a
lateral offset on the straight legs; the look-ahead variant removes it) under
``TURTLEBOT3_BURGER`` limits; the robot starts 3 cm off the path, and the
odometry arrives with +-5 ms jitter and 20 % of it lost. Prints what the steps
did and how closely the robot tracked; given a folder, saves the path.

Run: ``python examples/robot_loop.py [OUTDIR]``
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

import tsfmpc

WAYPOINTS = [
    [0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.5, 0.0], [1.7, 0.05],
    [1.75, 0.15], [1.7, 0.25], [1.5, 0.3], [1.0, 0.3], [0.5, 0.3],
]  # fmt: skip
PERIOD, DT = 0.02, 0.002  # 50 Hz loop, the robot integrated at 500 Hz


def main(out: Path | None = None, seeds: int = 10) -> dict[str, float]:
    """Run the loop for `seeds` seeds; print seed 0 and the range over seeds."""
    runs = [_run(seed) for seed in range(seeds)]
    loop, record, figures = runs[0]
    statuses = collections.Counter(str(s) for s in loop.log.status)
    limits = tsfmpc.TURTLEBOT3_BURGER
    print(f"steps: {dict(statuses)}")
    print(
        f"path of {loop.reference.length:.2f} m in {loop.reference.t_max:.1f} s; "
        f"after 5 s: RMSE {figures['rmse_position_m']:.2e} m, worst "
        f"{figures['max_position_error_m']:.2e} m; wheels <= "
        f"{figures['largest_wheel_speed_rad_s']:.2f} rad/s "
        f"(limit {limits.wheel_speed_max:.2f}); stopped at the end: "
        f"{figures['final_speed_m_s'] == 0.0}"
    )
    rmse = [run[2]["rmse_position_m"] for run in runs]
    print(
        f"RMSE after 5 s over seeds 0-{seeds - 1}: {min(rmse):.2e} to {max(rmse):.2e} m"
    )
    if out is not None:
        import matplotlib.pyplot as plt

        Path(out).mkdir(parents=True, exist_ok=True)
        ax = tsfmpc.plotting.plot_path(record)
        ax.plot(*np.array(WAYPOINTS).T, "k.", label="waypoints")
        ax.legend()
        ax.set_title("ControlLoop at 50 Hz, 20 % of the poses lost, +-5 ms jitter")
        ax.figure.savefig(Path(out) / "robot_loop.png", dpi=110)
        plt.close(ax.figure)
    return {**figures, "rmse_min_m": min(rmse), "rmse_max_m": max(rmse)}


def _run(
    seed: int,
) -> tuple[tsfmpc.ControlLoop, tsfmpc.SimulationResult, dict[str, float]]:
    """One run of the loop with the drops and jitter of `seed`."""
    limits = tsfmpc.TURTLEBOT3_BURGER
    reference = tsfmpc.feasible_path(WAYPOINTS, limits, accel_max=0.5)
    loop = tsfmpc.ControlLoop(
        tsfmpc.LookaheadTaylorMPC(h=0.2, period=PERIOD),
        reference,
        limits=limits,
        t0=0.0,
    )
    rng = np.random.default_rng(seed)
    q = reference(0.0).q + [0.0, 0.03, 0.0]  # 3 cm off the path at rest
    u = np.zeros(2)
    stamp, pose = 0.0, q.copy()
    for k in range(int(reference.t_max / PERIOD) + 25):  # and a little past its end
        now = k * PERIOD
        if k == 0 or rng.uniform() > 0.2:  # 20 % of the odometry is lost
            stamp, pose = now + rng.uniform(-5e-3, 5e-3), q.copy()
        v, omega, _ = loop.step(stamp, pose, now=now)
        u = np.array([v, omega])
        for _ in range(round(PERIOD / DT)):
            q = tsfmpc.rk4_step(tsfmpc.unicycle, 0.0, q, u, DT)
    record = loop.to_result()
    metrics = tsfmpc.summarize(record, t_start=5.0)
    wheels = tsfmpc.wheel_speeds_from_unicycle(
        loop.log.command, wheel_radius=limits.wheel_radius, track=limits.track
    )
    return (
        loop,
        record,
        {
            "rmse_position_m": float(metrics.rmse_position),
            "max_position_error_m": float(metrics.max_position_error),
            "largest_wheel_speed_rad_s": float(np.abs(wheels).max()),
            "final_speed_m_s": float(loop.log.command[-1, 0]),
        },
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
