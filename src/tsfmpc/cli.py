"""Command line: ``tsfmpc reproduce``, ``tsfmpc study`` and ``tsfmpc simulate``."""

from __future__ import annotations

import argparse
import inspect
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._progress import ProgressReporter
from ._version import __version__

__all__ = ["main"]

EPILOG = """examples:
  tsfmpc reproduce --out tsfmpc-results      # the paper's figures and table
  tsfmpc reproduce --quick --out /tmp/quick  # a short smoke run
  tsfmpc simulate --reference figure_eight --h 0.1 --q0 0 2 0.785 --out run1
  tsfmpc simulate --reference limacon --controller lqr --q0 -20 -5 1.047 \\
      --t-final 80 --kv 0.8 --komega 0.8
"""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for bad arguments.
    """
    from .studies import STUDIES

    parser = argparse.ArgumentParser(
        formatter_class=_Help,
        prog="tsfmpc",
        description="Taylor-series fuzzy MPC for wheeled robots.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"tsfmpc {__version__}")
    sub = parser.add_subparsers(dest="command")
    rep = sub.add_parser(
        "reproduce",
        help="regenerate the paper's figures and table",
        formatter_class=_Help,
    )
    rep.add_argument(
        "--out", type=Path, default=Path("tsfmpc-results"), help="output folder"
    )
    rep.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    rep.add_argument("--quiet", action="store_true", help="no progress on stderr")
    rep.add_argument(
        "--h", type=float, default=0.1, help="prediction time [s] (custom run)"
    )
    rep.add_argument(
        "--dt", type=float, default=1e-3, help="control and integration step [s]"
    )
    rep.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a complete folder made with another configuration",
    )
    study = sub.add_parser(
        "study",
        help="run a robustness study (saves its table and figure)",
        epilog="studies:\n"
        + "\n".join(f"  {name:11s} {s.description}" for name, s in STUDIES.items()),
        formatter_class=_Help,
    )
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
        type=_positive_int,
        default=None,
        help="robots per case (default: the study's own)",
    )
    study.add_argument(
        "--seed", type=_nonnegative_int, default=2022, help="noise and initial errors"
    )
    study.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    study.add_argument(
        "--workers",
        type=int,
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
    sim = sub.add_parser(
        "simulate",
        help="simulate one reference and print metrics",
        formatter_class=_Help,
    )
    sim.add_argument(
        "--reference",
        choices=("figure_eight", "limacon", "circle", "line"),
        default="figure_eight",
    )
    sim.add_argument(
        "--controller",
        choices=("tsmpc", "tsfmpc", "kanayama", "lqr"),
        default="tsmpc",
        help="the paper's law, with fuzzy compensation, or a baseline",
    )
    sim.add_argument(
        "--h", type=float, default=0.1, help="prediction time [s] (tsmpc, tsfmpc)"
    )
    sim.add_argument("--q0", type=float, nargs=3, default=(0.0, 2.0, math.pi / 4))
    sim.add_argument("--t-final", type=float, default=20.0, help="duration [s]")
    sim.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s]")
    sim.add_argument(
        "--control-period", type=float, default=None, help="[s] (default: --dt)"
    )
    sim.add_argument("--noise", type=float, default=0.0, help="pose noise std")
    sim.add_argument("--seed", type=_nonnegative_int, default=0, help="of the noise")
    sim.add_argument("--kv", type=float, default=1.0, help="plant speed gain")
    sim.add_argument("--komega", type=float, default=1.0, help="plant turn-rate gain")
    sim.add_argument("--t-start", type=float, default=None, help="metrics window start")
    sim.add_argument(
        "--out", type=Path, default=None, help="folder for figures and result"
    )
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        if args.command == "reproduce":
            return _reproduce(args)
        if args.command == "study":
            return _study(args)
        return _simulate(args)
    except (ValueError, TypeError, OSError) as exc:  # OSError: the output folder
        print(f"tsfmpc: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:  # a diverged simulation
        print(f"tsfmpc: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        resumes = args.command in ("reproduce", "study")
        print(
            "\ntsfmpc: interrupted"
            + (
                "; what was finished is kept: the same command resumes"
                if resumes
                else ""
            ),
            file=sys.stderr,
        )
        return 130


class _Help(
    argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter
):
    """Help with the examples as written and every option's default."""


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def _nonnegative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _draw_into_files() -> None:
    """Choose matplotlib's non-interactive backend: the command line only saves.

    Called before pyplot is imported, by the commands that save figures; the
    library itself never chooses a backend.
    """
    import matplotlib

    matplotlib.use("Agg")


def _reproduce(args: argparse.Namespace) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from .paper import reproduce

    if args.quick and args.dt != 1e-3:
        raise ValueError("`--dt` does not apply with `--quick` (which runs at 0.01 s)")
    _draw_into_files()
    progress = ProgressReporter(enabled=not args.quiet)
    # the batches of other noise seeds run in a worker beside the main runs
    with ProcessPoolExecutor(max(1, min(2, _cores() - 1))) as pool:
        table = reproduce(
            args.out,
            quick=args.quick,
            h=args.h,
            dt=args.dt,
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


def _study(args: argparse.Namespace) -> int:
    from concurrent.futures import ProcessPoolExecutor

    from .studies import STUDIES

    progress = ProgressReporter(enabled=not args.quiet)
    workers = _cores() if args.workers is None else args.workers
    if workers < 1:
        raise ValueError(f"`--workers` must be >= 1, got {args.workers}")
    run = STUDIES[args.name].run
    _refuse_another_configuration(args)
    _draw_into_files()  # every study saves its figure
    kwargs: dict[str, Any] = {"seed": args.seed, "quick": args.quick}
    kwargs["progress"] = progress
    if args.n is not None:
        kwargs["n"] = args.n
    # each study writes its CSV, JSON, figure and a Markdown summary, printed here;
    # the table is the same whatever runs the chunks (one noise stream per robot)
    if args.scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError(
                "`--scheduler` needs dask.distributed: pip install 'tsfmpc[dask]'"
            ) from None
        with Client(args.scheduler) as client:  # type: ignore[no-untyped-call]
            run(args.out, executor=client.get_executor(), **kwargs)
    elif workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            run(args.out, executor=pool, **kwargs)
    else:
        run(args.out, **kwargs)
    print((args.out / f"{args.name}.md").read_text(), end="")
    print(f"wrote {args.out / args.name}.csv, .json, .md and .png")
    return 0


def _cores() -> int:
    """Return the cores this process may run on (affinity), not all the machine's."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 0
    return cores or os.cpu_count() or 1


def _refuse_another_configuration(args: argparse.Namespace) -> None:
    """Refuse to replace a complete study made with other settings (--overwrite)."""
    from ._outputs import read_manifest
    from .studies import STUDIES

    manifest = read_manifest(args.out / f"{args.name}.manifest.json")
    if manifest is None or args.overwrite:
        return
    old = manifest["configuration"]
    asked: dict[str, Any] = {"quick": args.quick, "seed": args.seed}
    if not args.quick:  # --quick sets its own robot count
        default = inspect.signature(STUDIES[args.name].run).parameters["n"].default
        asked["n"] = default if args.n is None else args.n
    changed = [
        f"{key}: {old[key]!r} -> {value!r}"
        for key, value in asked.items()
        if key in old and old[key] != value
    ]
    if changed:
        raise FileExistsError(
            f"{args.out} holds a complete {args.name} study made with other settings "
            f"({', '.join(changed)}); pass --overwrite to replace it, or choose "
            "another folder"
        )


def _simulate(args: argparse.Namespace) -> int:
    from . import references
    from ._atomic import save_figure, write_text
    from .controllers import TSFMPC, Kanayama, LQRTracker, TaylorMPC
    from .metrics import summarize
    from .simulation import PlantMismatch, simulate

    ref = getattr(references, args.reference)()
    builders: dict[str, Any] = {
        "tsmpc": lambda: TaylorMPC(h=args.h),
        "tsfmpc": lambda: TSFMPC(h=args.h),
        "kanayama": Kanayama,
        "lqr": LQRTracker,
    }
    ctrl = builders[args.controller]()
    res = simulate(
        ctrl,
        ref,
        args.q0,
        t_final=args.t_final,
        dt=args.dt,
        control_period=args.control_period,
        measurement_noise=args.noise,
        rng=args.seed,
        plant=PlantMismatch(args.kv, args.komega),
    )
    t_start = args.t_final / 2 if args.t_start is None else args.t_start
    m = summarize(res, t_start=t_start)
    report = {
        "rmse_position_m": float(m.rmse_position),
        "max_position_error_m": float(m.max_position_error),
        "rmse_e": m.rmse_e.tolist(),
        "t_start": t_start,
        "control_energy": float(m.control_energy),
    }
    print(json.dumps(report, indent=2))
    if args.out is not None:
        _draw_into_files()
        from . import plotting

        args.out.mkdir(parents=True, exist_ok=True)
        res.save(args.out / "result.npz")
        for name, ax in (
            ("path", plotting.plot_path(res)),
            ("errors", plotting.plot_errors(res)[0]),
        ):
            figure: Any = ax.figure
            save_figure(figure, args.out / f"{name}.png", dpi=110)
        write_text(args.out / "metrics.json", json.dumps(report, indent=2))
    return 0
