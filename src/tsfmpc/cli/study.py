"""``tsfmpc study NAME``: a robustness study (its table and figure)."""

from __future__ import annotations

import argparse
import inspect
from pathlib import Path
from typing import Any

from .._progress import ProgressReporter
from .common import (
    Command,
    UsageError,
    check_folder,
    cores,
    draw_into_files,
    nonnegative_int,
    positive_int,
    worker_pool,
)

__all__ = ["COMMAND"]


def add_arguments(study: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``tsfmpc study``."""
    from ..studies import STUDIES

    study.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a complete study made with other settings",
    )
    study.add_argument("name", choices=tuple(STUDIES), help="the study (listed below)")
    study.add_argument(
        "--out", type=Path, default=Path("tsfmpc-studies"), help="output folder"
    )
    study.add_argument(
        "--n",
        type=positive_int,
        default=None,
        help="robots (or grid points) per case (default: the study's own; "
        "not with --quick, which sets its own; sampling takes none)",
    )
    study.add_argument(
        "--seed",
        type=nonnegative_int,
        default=None,
        help="of the noise and initial errors (default: 2022; sampling takes none)",
    )
    study.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    study.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="worker processes (default: one per core; 1: in this process)",
    )
    study.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on this dask.distributed scheduler (the dask extra)",
    )
    study.add_argument("--quiet", action="store_true", help="no progress on stderr")


def epilog() -> str:
    """Return the list of studies for the help."""
    from ..studies import STUDIES

    return "studies:\n" + "\n".join(
        f"  {name:11s} {s.description}" for name, s in STUDIES.items()
    )


def run(args: argparse.Namespace) -> int:
    """Run ``tsfmpc study``; return the exit code."""
    from .._outputs import output_lock
    from ..studies import STUDIES

    study = STUDIES[args.name]
    given = {
        "n": ("--n", args.n is not None),
        "seed": ("--seed", args.seed is not None),
        "executor": (
            "--workers" if args.workers is not None else "--scheduler",
            args.workers is not None or args.scheduler is not None,
        ),
    }
    for use, (flag, passed) in given.items():
        if passed and use not in study.uses:
            raise UsageError(f"`{flag}` does not apply to the {args.name} study")
    if args.quick and args.n is not None:
        raise UsageError("`--n` does not apply with `--quick` (which sets its own)")
    if args.workers is not None and args.scheduler is not None:
        raise UsageError("`--workers` and `--scheduler` exclude each other")
    check_folder(args.out, "--out")
    seed = 2022 if args.seed is None else args.seed
    progress = ProgressReporter(enabled=not args.quiet)
    workers = cores() if args.workers is None else args.workers
    if "executor" not in study.uses:
        workers = 1
    _refuse_another_configuration(args, seed)
    draw_into_files()  # every study saves its figure
    kwargs: dict[str, Any] = {"seed": seed, "quick": args.quick}
    kwargs["progress"] = progress
    if args.n is not None:
        kwargs["n"] = args.n
    # each study writes its CSV, JSON, figure and a Markdown summary, printed here;
    # the table is the same whatever runs the chunks (one noise stream per robot)
    # one writer per study in a folder: a second is refused naming the first
    args.out.mkdir(parents=True, exist_ok=True)
    with output_lock(args.out / args.name):
        if args.scheduler is not None:
            try:
                from distributed import Client
            except ImportError:
                raise UsageError(
                    "`--scheduler` needs dask.distributed: pip install 'tsfmpc[dask]'"
                ) from None
            with Client(args.scheduler) as client:  # type: ignore[no-untyped-call]
                study.run(args.out, executor=client.get_executor(), **kwargs)
        elif workers > 1:
            with worker_pool(workers, quiet_warnings=True) as pool:
                study.run(args.out, executor=pool, **kwargs)
        else:
            study.run(args.out, **kwargs)
    print((args.out / f"{args.name}.md").read_text(), end="")
    print(f"wrote {args.out / args.name}.csv, .json, .md and .png")
    return 0


def _refuse_another_configuration(args: argparse.Namespace, seed: int) -> None:
    """Refuse to replace a complete study made with other settings (--overwrite)."""
    from .._outputs import read_manifest
    from ..studies import STUDIES
    from ..studies._report import check_study_folder

    check_study_folder(args.out, args.name)  # a killed report finished; no user file
    manifest = read_manifest(args.out / f"{args.name}.manifest.json")
    if manifest is None or args.overwrite:
        return
    old = manifest["configuration"]
    asked: dict[str, Any] = {"quick": args.quick, "seed": seed}
    if not args.quick:  # --quick sets its own robot count
        default = inspect.signature(STUDIES[args.name].run).parameters["n"].default
        asked["n"] = default if args.n is None else args.n
    changed = [
        f"{key}: {old[key]!r} -> {value!r}"
        for key, value in asked.items()
        if key in old and old[key] != value
    ]
    if changed:
        raise UsageError(
            f"{args.out} holds a complete {args.name} study made with other settings "
            f"({', '.join(changed)}); pass --overwrite to replace it, or choose "
            "another folder"
        )


COMMAND = Command(
    name="study",
    help="run a robustness study (saves its table and figure)",
    add_arguments=add_arguments,
    run=run,
    epilog=epilog,
    resumes=True,
)
