"""``tsfmpc reproduce``: the paper's figures and table."""

from __future__ import annotations

import argparse
from pathlib import Path

from .._progress import ProgressReporter
from .common import (
    Command,
    UsageError,
    check_folder,
    cores,
    draw_into_files,
    positive,
    worker_pool,
)

__all__ = ["COMMAND"]


def add_arguments(rep: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``tsfmpc reproduce``."""
    rep.add_argument(
        "--out", type=Path, default=Path("tsfmpc-results"), help="output folder"
    )
    rep.add_argument(
        "--quick", action="store_true", help="short runs at dt = 0.01 s (smoke test)"
    )
    rep.add_argument("--quiet", action="store_true", help="no progress on stderr")
    rep.add_argument(
        "--h", type=positive, default=0.1, help="prediction time [s] (custom run)"
    )
    rep.add_argument(
        "--dt",
        type=positive,
        default=None,
        help="control and integration step [s] (custom run; default: 0.001)",
    )
    rep.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a complete folder made with another configuration",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``tsfmpc reproduce``; return the exit code."""
    from ..paper import DEFAULT_DT, reproduce

    if args.quick and args.dt is not None:
        raise UsageError("`--dt` does not apply with `--quick` (which runs at 0.01 s)")
    check_folder(args.out, "--out")
    draw_into_files()
    progress = ProgressReporter(enabled=not args.quiet)
    # the batches of other noise seeds run in a worker beside the main runs
    with worker_pool(max(1, min(2, cores() - 1))) as pool:
        table = reproduce(
            args.out,
            quick=args.quick,
            h=args.h,
            dt=DEFAULT_DT if args.dt is None else args.dt,
            progress=progress,
            overwrite=args.overwrite,
            executor=pool,
        )
    for row in table["rows"]:
        print(
            f"{row['maneuver']:10s} {row['controller']:10s} "
            f"RMSE {row['rmse_position_m']:.4g} m"
        )
    print(f"wrote {args.out / 'summary.md'}")
    return 0


COMMAND = Command(
    name="reproduce",
    help="regenerate the paper's figures and table",
    add_arguments=add_arguments,
    run=run,
    resumes=True,
)
