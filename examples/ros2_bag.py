"""
ROS 2 bags: evaluate a recorded run, then track its path offline
================================================================

Needs the ``ros`` extra (``pip install 'tsfmpc[ros]'``, pure Python). A bag
is made here as a robot would record it: a planner's ``nav_msgs/Path`` on
``/plan`` without time stamps (all zero, as planners publish them), and the
robot's ``nav_msgs/Odometry`` on ``/odom`` at 50 Hz from a run that drifted
2 cm to the side. ``evaluate_bag`` times the path by the feasible speed
profile of a TurtleBot3 Burger and reports how the recorded run tracked it;
``track_bag`` runs ``LookaheadTaylorMPC`` on the same path into a new bag of
``geometry_msgs/Twist`` on ``/cmd_vel`` and simulated odometry, which
``ros2 bag play`` can publish. The same from the shell::

    tsfmpc evaluate BAG --out REPORT
    tsfmpc track BAG --out OUT.bag --controller lookahead --rate 50

Run: ``python examples/ros2_bag.py [OUTDIR]``
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import tsfmpc
from tsfmpc import bags

WAYPOINTS = np.array([[0, 0], [1.0, 0], [2.0, 0.5], [2.0, 1.5], [1.0, 2.0], [0, 2.0]])
T0 = 1_700_000_000_000_000_000  # the recording's clock, ns


def main(out: Path | None = None) -> dict[str, float]:
    """Make a bag, evaluate it and track its path; print and return the RMSEs."""
    if out is None:  # the bags go to a folder that is removed afterwards
        with tempfile.TemporaryDirectory() as scratch:
            return _run(Path(scratch), figure=False)
    Path(out).mkdir(parents=True, exist_ok=True)
    return _run(Path(out), figure=True)


def _run(folder: Path, figure: bool) -> dict[str, float]:
    limits = tsfmpc.TURTLEBOT3_BURGER
    # the "recorded" run: the feasible profile of the plan, 2 cm to the left
    planned = tsfmpc.feasible_path(WAYPOINTS, limits, accel_max=0.5)
    t = np.arange(0.0, planned.t_max, 0.02)
    sample = planned(t)
    left = np.stack((-np.sin(sample.q[:, 2]), np.cos(sample.q[:, 2]), 0 * t), -1)
    odometry = bags.StampedPoses(
        T0 + np.round(t * 1e9).astype(np.int64), sample.q + 0.02 * left, "odom"
    )
    plan = bags.StampedPoses(
        np.zeros(len(WAYPOINTS), dtype=np.int64),
        np.column_stack((WAYPOINTS, np.zeros(len(WAYPOINTS)))),
        "odom",
    )
    recorded = bags.write_bag(
        folder / "recorded", path=plan, odometry=odometry, overwrite=True
    )

    # this recording has no /cmd_vel: say so (else a warning names it)
    record = bags.evaluate_bag(recorded, cmd_topic=None, limits=limits, accel_max=0.5)
    evaluated = float(tsfmpc.summarize(record).rmse_position)
    print(f"recorded run: RMSE {evaluated:.4f} m over {record.t[-1]:.1f} s")

    result = bags.track_bag(
        recorded,
        folder / "tracked",
        tsfmpc.LookaheadTaylorMPC(h=0.2, period=0.02),
        rate=50.0,
        limits=limits,
        accel_max=0.5,
        overwrite=True,
    )
    tracked = float(tsfmpc.summarize(result, t_start=5.0).rmse_position)
    run = bags.read_bag(folder / "tracked")
    print(
        f"tracked offline: RMSE {tracked:.2e} m after 5 s; wrote "
        f"{len(run.commands.stamps)} Twist and {len(run.odometry.stamps)} Odometry "
        f"messages to {folder / 'tracked'}"
    )
    if figure:
        import matplotlib.pyplot as plt

        ax = tsfmpc.plotting.plot_path(result)
        ax.plot(*WAYPOINTS.T, "k.", label="plan (nav_msgs/Path)")
        ax.plot(*odometry.poses[:, :2].T, ":", label="recorded /odom")
        ax.legend()
        ax.set_title("A bag's path: the recorded run and the offline tracking")
        ax.figure.savefig(folder / "ros2_bag.png", dpi=110)
        plt.close(ax.figure)
    return {"recorded_rmse_m": evaluated, "tracked_rmse_m": tracked}


if __name__ == "__main__":
    try:
        main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
    except ImportError as exc:  # the ros extra missing: one line that says so
        sys.exit(f"examples/ros2_bag.py: {exc}")
