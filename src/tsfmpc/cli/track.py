"""``tsfmpc track BAG --out OUT``: a controller's commands for a bag's path."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .common import Command, check_writable, positive
from .controllers import CONTROLLERS, DEFAULT_CONTROLLER, build, describe
from .rosbag import add_bag_arguments, bag_limits, bag_report

__all__ = ["COMMAND"]


def add_arguments(track: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``tsfmpc track``."""
    add_bag_arguments(track)
    track.add_argument("--out", type=Path, required=True, help="the output bag folder")
    track.add_argument(
        "--controller",
        choices=tuple(CONTROLLERS),
        default=DEFAULT_CONTROLLER,
        help="the control law (listed below), built with period = 1/rate "
        "(the mid-sample law)",
    )
    track.add_argument(
        "--h",
        type=positive,
        default=None,
        help="prediction time [s] (default: the controller's, listed below)",
    )
    track.add_argument("--rate", type=positive, default=50.0, help="control rate [Hz]")
    track.add_argument(
        "--storage", choices=("sqlite3", "mcap"), default="sqlite3", help="output"
    )
    track.add_argument(
        "--cmd-type",
        choices=("Twist", "TwistStamped"),
        default="Twist",
        help="the commands written (TwistStamped: Nav2 Jazzy's)",
    )
    track.add_argument(
        "--overwrite", action="store_true", help="replace an existing output bag"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``tsfmpc track``; return the exit code."""
    from .._outputs import check_target
    from ..bags import track_bag

    check_target(
        args.out, kind="bag", overwrite=args.overwrite, inputs=[args.bag], name="--out"
    )
    check_writable(args.out.parent, "--out")
    ctrl = build(args.controller, args.h, 1.0 / args.rate)
    result = track_bag(
        args.bag,
        args.out,
        ctrl,
        rate=args.rate,
        limits=bag_limits(args),
        accel_max=args.accel_max,
        path_topic=args.path_topic,
        odom_topic=args.odom_topic,
        cmd_topic=args.cmd_topic,
        path_index=args.path_index,
        clock=args.clock,
        cmd_type=args.cmd_type,
        storage=args.storage,
        overwrite=args.overwrite,
    )
    print(json.dumps(bag_report(result, args.t_start), indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


COMMAND = Command(
    name="track",
    help="run a controller on a ROS 2 bag's path into a bag of commands",
    add_arguments=add_arguments,
    run=run,
    epilog=describe,
)
