"""What ``tsfmpc evaluate`` and ``tsfmpc track`` share: bag flags and the report."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import integer, nonnegative, positive

__all__ = ["add_bag_arguments", "bag_limits", "bag_report"]


def add_bag_arguments(cmd: argparse.ArgumentParser) -> None:
    """Declare the bag, its topics, the limits and the metrics window."""
    cmd.add_argument("bag", type=Path, help="ROS 2 bag folder (sqlite3 or MCAP)")
    cmd.add_argument("--path-topic", default="/plan", help="nav_msgs/Path")
    cmd.add_argument(
        "--odom-topic",
        default="/odom",
        help="the robot's poses: Odometry, PoseWithCovarianceStamped "
        "(/amcl_pose) or PoseStamped; put in the path's frame through /tf",
    )
    cmd.add_argument("--cmd-topic", default="/cmd_vel", help="Twist or TwistStamped")
    cmd.add_argument(
        "--clock",
        choices=("header", "receive"),
        default="header",
        help="header stamps (a Twist's receive time mapped onto them), or "
        "the time the recorder received each message",
    )
    cmd.add_argument(
        "--path-index",
        type=integer,
        default=-1,
        help="which Path message (-1: last)",
    )
    cmd.add_argument(
        "--limits",
        choices=("turtlebot3_burger", "none"),
        default="turtlebot3_burger",
        help="actuator limits (they also time a path without stamps)",
    )
    cmd.add_argument(
        "--accel-max",
        type=positive,
        default=0.5,
        help="[m/s^2] for timing a path without stamps",
    )
    cmd.add_argument(
        "--t-start", type=nonnegative, default=0.0, help="metrics window start [s]"
    )


def bag_limits(args: argparse.Namespace) -> Any:
    """Return the actuator limits ``--limits`` names (None: none)."""
    from ..simulation import TURTLEBOT3_BURGER

    return TURTLEBOT3_BURGER if args.limits == "turtlebot3_burger" else None


def bag_report(result: Any, t_start: float) -> dict[str, Any]:
    """Return the metrics of a run from `t_start` (s), as printed and saved."""
    from ..metrics import summarize

    m = summarize(result, t_start=t_start)
    commanded = result.metadata.get("commands", True)
    ex, ey, eth = (float(c) for c in m.rmse_e)
    return {
        # what the errors are compared in (a recording's frame and clock)
        **{
            k: result.metadata[k] for k in ("frame_id", "clock") if k in result.metadata
        },
        "t_start_s": t_start,
        "t_end_s": float(result.t[-1]),
        "samples": len(result.t),
        "rmse_position_m": float(m.rmse_position),
        "rmse_e_x_m": ex,
        "rmse_e_y_m": ey,
        "rmse_e_theta_rad": eth,
        "max_position_error_m": float(m.max_position_error),
        # a recording without commands has none to report (not 0.0)
        "control_energy": float(m.control_energy) if commanded else None,
    }
