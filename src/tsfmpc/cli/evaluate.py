"""``tsfmpc evaluate BAG``: how a recorded ROS 2 run tracked its path."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import Command, check_folder, draw_into_files
from .rosbag import add_bag_arguments, bag_limits, bag_report

__all__ = ["COMMAND"]


def add_arguments(evaluate: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``tsfmpc evaluate``."""
    add_bag_arguments(evaluate)
    evaluate.add_argument(
        "--out", type=Path, default=None, help="folder for metrics.json and figures"
    )
    evaluate.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the --out folder of an earlier evaluate",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``tsfmpc evaluate``; return the exit code."""
    from .._atomic import save_figure, write_text
    from .._outputs import MANIFEST, check_target, replacing_folder, write_manifest
    from ..bags import evaluate_bag

    if args.out is not None:  # refused before the bag is read, as simulate's
        check_folder(args.out, "--out")
        check_target(
            args.out,
            kind="folder",
            overwrite=args.overwrite,
            inputs=[args.bag],
            name="--out",
        )
    result = evaluate_bag(
        args.bag,
        path_topic=args.path_topic,
        odom_topic=args.odom_topic,
        cmd_topic=args.cmd_topic,
        path_index=args.path_index,
        clock=args.clock,
        limits=bag_limits(args),
        accel_max=args.accel_max,
    )
    report = bag_report(result, args.t_start)
    print(json.dumps(report, indent=2))
    if args.out is not None:
        draw_into_files()
        from .. import plotting

        args.out.parent.mkdir(parents=True, exist_ok=True)
        figures = [
            ("path", plotting.plot_path(result)),
            ("errors", plotting.plot_errors(result)[0]),
        ]
        if result.metadata["commands"]:  # no flat zero for commands not recorded
            figures.append(("inputs", plotting.plot_inputs(result)[0]))
        # the folder is swapped in whole, with a manifest (tsfmpc._outputs): a
        # user's folder or files of the same names are never written over
        folder = replacing_folder(
            args.out,
            kind="folder",
            overwrite=args.overwrite,
            inputs=[args.bag],
            name="--out",
        )
        with folder as staging:
            staging.mkdir()
            for name, ax in figures:
                save_figure(ax.figure, staging / f"{name}.png", dpi=110)
            write_text(staging / "metrics.json", json.dumps(report, indent=2) + "\n")
            files = ["metrics.json", *(f"{name}.png" for name, _ in figures)]
            write_manifest(staging / MANIFEST, files, {"bag": str(args.bag)})
    return 0


COMMAND = Command(
    name="evaluate",
    help="report how a recorded ROS 2 run tracked its path (rosbags extra)",
    add_arguments=add_arguments,
    run=run,
)
