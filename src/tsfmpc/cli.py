"""The command line: reproduce, study, simulate, evaluate and track (see --help).

Every error is one line on stderr that names the flag: exit 2 for a usage
error (a bad flag or value, an output path that cannot be written, checked
before any work), 1 for a run that failed. ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import errno
import inspect
import json
import math
import os
import sys
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ._progress import ProgressReporter
from ._version import __version__

__all__ = ["main"]

EPILOG = """examples:
  tsfmpc reproduce --out tsfmpc-results      # the paper's figures and table
  tsfmpc reproduce --quick --out /tmp/quick  # a short smoke run
  tsfmpc simulate --reference figure_eight --h 0.1 --q0 0 2 0.785 --out run1
  tsfmpc simulate --t-final 10 --animate run1.gif  # robots, trails, a clock
  tsfmpc simulate --reference limacon --controller lqr --q0 -20 -5 1.047 \\
      --t-final 80 --kv 0.8 --komega 0.8
  tsfmpc evaluate run.bag --out run-report     # how a recorded run tracked its path
  tsfmpc track run.bag --out cmd.bag --rate 50 # commands for the bag's path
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
        0 on success (and for ``--help``, ``--version``), 1 for a run that
        failed, 2 for a usage error, 130 when interrupted.
    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version, or a usage error
        return 0 if stop.code is None else int(stop.code)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    run = {
        "reproduce": _reproduce,
        "study": _study,
        "simulate": _simulate,
        "evaluate": _evaluate,
        "track": _track,
    }
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning  # restored on leaving the block
        return _run(run[args.command], args)


def _run(command: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Run a command; turn its exceptions into one-line messages and exit codes."""
    try:
        return command(args)
    except _UsageError as exc:
        print(f"tsfmpc {args.command}: error: {exc}", file=sys.stderr)
        return 2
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
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.filename is not None:
            code = errno.errorcode.get(exc.errno or 0)
            message = f"{exc.filename}: {exc.strerror}" + (f" ({code})" if code else "")
        else:
            message = _with_flags(str(exc))
        print(f"tsfmpc {args.command}: error: {message}", file=sys.stderr)
        # ImportError: an optional extra not installed (its message says which)
        expected = (ValueError, TypeError, OSError, RuntimeError, ImportError)
        if not isinstance(exc, expected):
            print("  (an unexpected error: --debug shows where)", file=sys.stderr)
        # a value the library refused, or a missing or misplaced file, is a usage
        # error; anything else (a diverged run, a full disk) a failed run
        return 2 if isinstance(exc, _USAGE) else 1


class _UsageError(Exception):
    """A flag combination or output path refused before any work (exit 2)."""


_USAGE = (
    ValueError,
    TypeError,
    FileNotFoundError,
    FileExistsError,
    IsADirectoryError,
    NotADirectoryError,
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit 2) and the help's defaults."""

    def error(self, message: str) -> Any:  # argparse's hook for usage errors
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _Help(
    argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter
):
    """Help with the examples as written and every option's default."""


#: The library's parameter names as the command line spells them, so that a
#: message from the library names the flag to change.
_FLAGS = {
    "`t_final`": "`--t-final`",
    "`dt`": "`--dt`",
    "`control_period`": "`--control-period`",
    "`h`": "`--h`",
    "`measurement_noise`": "`--noise`",
    "`q0`": "`--q0`",
    "`k_v`": "`--kv`",
    "`k_omega`": "`--komega`",
    "`t_start`": "`--t-start`",
    "`seed`": "`--seed`",
    "`n`": "`--n`",
}


def _with_flags(message: str) -> str:
    for name, flag in _FLAGS.items():
        message = message.replace(name, flag)
    return message


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    print(f"tsfmpc: warning: {message}", file=sys.stderr)


def _number(kind: Callable[[str], Any], test: Callable[[Any], bool], what: str) -> Any:
    """Return an argparse type: `kind` of the text, refused unless `test`."""

    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not test(value):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text}")
        return value

    return convert


_integer = _number(int, lambda v: True, "an integer")
_positive_int = _number(int, lambda v: v >= 1, "a positive integer")
_nonnegative_int = _number(int, lambda v: v >= 0, "an integer >= 0")
_positive = _number(
    float, lambda v: math.isfinite(v) and v > 0, "a number > 0 (finite)"
)
_nonnegative = _number(
    float, lambda v: math.isfinite(v) and v >= 0, "a number >= 0 and finite"
)
_finite = _number(float, math.isfinite, "a finite number")
_nonzero = _number(
    float,
    lambda v: math.isfinite(v) and v != 0,
    "a finite nonzero number (negative: a wiring fault)",
)


def _parser() -> argparse.ArgumentParser:
    from .studies import STUDIES

    common = _Parser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the traceback of an error",
    )
    parser = _Parser(
        formatter_class=_Help,
        prog="tsfmpc",
        description="Taylor-series fuzzy MPC for wheeled robots.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"tsfmpc {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error"
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    rep = sub.add_parser(
        "reproduce",
        help="regenerate the paper's figures and table",
        formatter_class=_Help,
        parents=[common],
    )
    rep.add_argument(
        "--out", type=Path, default=Path("tsfmpc-results"), help="output folder"
    )
    rep.add_argument(
        "--quick", action="store_true", help="short runs at dt = 0.01 s (smoke test)"
    )
    rep.add_argument("--quiet", action="store_true", help="no progress on stderr")
    rep.add_argument(
        "--h", type=_positive, default=0.1, help="prediction time [s] (custom run)"
    )
    rep.add_argument(
        "--dt",
        type=_positive,
        default=None,
        help="control and integration step [s] (default 0.001; custom run)",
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
        parents=[common],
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
        help="robots (or grid points) per case (default: the study's own; "
        "not with --quick, which sets its own; sampling takes none)",
    )
    study.add_argument(
        "--seed",
        type=_nonnegative_int,
        default=None,
        help="of the noise and initial errors (default 2022; sampling takes none)",
    )
    study.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    study.add_argument(
        "--workers",
        type=_positive_int,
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
        parents=[common],
    )
    sim.add_argument(
        "--reference",
        choices=("figure_eight", "limacon", "circle", "line"),
        default="figure_eight",
        help="the reference trajectory",
    )
    sim.add_argument(
        "--controller",
        choices=("tsmpc", "tsfmpc", "kanayama", "lqr"),
        default="tsmpc",
        help="the paper's law, with fuzzy compensation, or a baseline",
    )
    sim.add_argument(
        "--h",
        type=_positive,
        default=None,
        help="prediction time [s] (tsmpc, tsfmpc; default 0.1)",
    )
    sim.add_argument(
        "--q0",
        type=_finite,
        nargs=3,
        default=(0.0, 2.0, round(math.pi / 4, 4)),
        metavar=("X", "Y", "THETA"),
        help="initial pose [m m rad]",
    )
    sim.add_argument("--t-final", type=_positive, default=20.0, help="duration [s]")
    sim.add_argument("--dt", type=_positive, default=1e-3, help="RK4 step [s]")
    sim.add_argument(
        "--control-period",
        type=_positive,
        default=None,
        help="input held over this period [s], a multiple of --dt (default: --dt)",
    )
    sim.add_argument(
        "--noise",
        type=_nonnegative,
        default=0.0,
        help="pose noise std [m, m and rad]",
    )
    sim.add_argument("--seed", type=_nonnegative_int, default=0, help="of the noise")
    sim.add_argument(
        "--kv", type=_nonzero, default=1.0, help="plant speed gain [-] (1: exact)"
    )
    sim.add_argument(
        "--komega",
        type=_nonzero,
        default=1.0,
        help="plant turn-rate gain [-] (1: exact)",
    )
    sim.add_argument(
        "--t-start",
        type=_nonnegative,
        default=None,
        help="metrics window start [s] (default: half of --t-final)",
    )
    sim.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for result.npz, metrics.json and the figures",
    )
    sim.add_argument(
        "--animate",
        type=Path,
        default=None,
        metavar="FILE",
        help="write an animation (.gif; .mp4 where ffmpeg is installed)",
    )
    sim.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the --out folder or --animate file of an earlier simulate",
    )
    _add_bag_commands(sub, common)
    return parser


def _check_folder(path: Path, flag: str) -> None:
    """Refuse up front an output folder that cannot be created or written."""
    if path.exists() and not path.is_dir():
        raise _UsageError(f"`{flag}` {path} exists and is not a folder")
    _check_writable(path, flag)


def _check_file(path: Path, flag: str, suffixes: tuple[str, ...]) -> None:
    """Refuse up front an output file of the wrong kind or in an unwritable place."""
    if path.suffix.lower() not in suffixes:
        raise _UsageError(
            f"`{flag}` must end in {' or '.join(suffixes)}, got {path.name!r}"
        )
    if path.is_dir():
        raise _UsageError(f"`{flag}` {path} is a folder, not a file")
    _check_writable(path.parent, flag)


def _check_writable(folder: Path, flag: str) -> None:
    """Create and remove a file in the nearest existing folder of `folder`."""
    existing = folder.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise _UsageError(f"`{flag}` {folder}: {existing} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".tsfmpc-probe.", dir=existing)
    except OSError as exc:
        raise _UsageError(
            f"`{flag}` {folder}: cannot write in {existing} ({exc.strerror})"
        ) from None
    os.close(fd)
    os.unlink(probe)


def _draw_into_files() -> None:
    """Choose matplotlib's non-interactive backend: the command line only saves.

    Called before pyplot is imported, by the commands that save figures; the
    library itself never chooses a backend.
    """
    import matplotlib

    matplotlib.use("Agg")


def _reproduce(args: argparse.Namespace) -> int:
    from .executors import process_pool
    from .paper import DEFAULT_DT, reproduce

    if args.quick and args.dt is not None:
        raise _UsageError("`--dt` does not apply with `--quick` (which runs at 0.01 s)")
    _check_folder(args.out, "--out")
    _draw_into_files()
    progress = ProgressReporter(enabled=not args.quiet)
    # the batches of other noise seeds run in a worker beside the main runs
    with process_pool(max(1, min(2, _cores() - 1))) as pool:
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


def _study(args: argparse.Namespace) -> int:
    from .executors import process_pool
    from .studies import STUDIES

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
            raise _UsageError(f"`{flag}` does not apply to the {args.name} study")
    if args.quick and args.n is not None:
        raise _UsageError("`--n` does not apply with `--quick` (which sets its own)")
    if args.workers is not None and args.scheduler is not None:
        raise _UsageError("`--workers` and `--scheduler` exclude each other")
    _check_folder(args.out, "--out")
    seed = 2022 if args.seed is None else args.seed
    progress = ProgressReporter(enabled=not args.quiet)
    workers = _cores() if args.workers is None else args.workers
    if "executor" not in study.uses:
        workers = 1
    _refuse_another_configuration(args, seed)
    _draw_into_files()  # every study saves its figure
    kwargs: dict[str, Any] = {"seed": seed, "quick": args.quick}
    kwargs["progress"] = progress
    if args.n is not None:
        kwargs["n"] = args.n
    # each study writes its CSV, JSON, figure and a Markdown summary, printed here;
    # the table is the same whatever runs the chunks (one noise stream per robot)
    if args.scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise _UsageError(
                "`--scheduler` needs dask.distributed: pip install 'tsfmpc[dask]'"
            ) from None
        with Client(args.scheduler) as client:  # type: ignore[no-untyped-call]
            study.run(args.out, executor=client.get_executor(), **kwargs)
    elif workers > 1:
        with process_pool(workers) as pool:
            study.run(args.out, executor=pool, **kwargs)
    else:
        study.run(args.out, **kwargs)
    print((args.out / f"{args.name}.md").read_text(), end="")
    print(f"wrote {args.out / args.name}.csv, .json, .md and .png")
    return 0


def _cores() -> int:
    """Return the cores this process may run on (affinity), not all the machine's."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 0
    return cores or os.cpu_count() or 1


def _refuse_another_configuration(args: argparse.Namespace, seed: int) -> None:
    """Refuse to replace a complete study made with other settings (--overwrite)."""
    from ._outputs import read_manifest
    from .studies import STUDIES
    from .studies._report import check_study_folder

    check_study_folder(args.out, args.name)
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
        raise _UsageError(
            f"{args.out} holds a complete {args.name} study made with other settings "
            f"({', '.join(changed)}); pass --overwrite to replace it, or choose "
            "another folder"
        )


def _simulate(args: argparse.Namespace) -> int:
    from . import references
    from ._atomic import save_figure, write_text
    from ._outputs import MANIFEST, check_target, replacing_folder, write_manifest
    from .controllers import TSFMPC, Kanayama, LQRTracker, TaylorMPC
    from .metrics import summarize
    from .simulation import PlantMismatch, simulate

    predictive = args.controller in ("tsmpc", "tsfmpc")
    if args.h is not None and not predictive:
        raise _UsageError(f"`--h` does not apply to the {args.controller} controller")
    if args.t_start is not None and args.t_start >= args.t_final:
        raise _UsageError(
            f"`--t-start` must be below `--t-final` = {args.t_final:g} s, "
            f"got {args.t_start:g}"
        )
    if args.out is not None:
        _check_folder(args.out, "--out")
        check_target(args.out, kind="folder", overwrite=args.overwrite, name="--out")
    if args.animate is not None:
        _check_file(args.animate, "--animate", (".gif", ".mp4"))
        check_target(
            args.animate, kind="animation", overwrite=args.overwrite, name="--animate"
        )
        if args.animate.suffix.lower() == ".mp4":
            from matplotlib.animation import FFMpegWriter

            if not FFMpegWriter.isAvailable():
                raise _UsageError("`--animate` .mp4 needs ffmpeg; give a .gif name")
    h = 0.1 if args.h is None else args.h
    ref = getattr(references, args.reference)()
    builders: dict[str, Any] = {
        "tsmpc": lambda: TaylorMPC(h=h),
        "tsfmpc": lambda: TSFMPC(h=h),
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
        "t_start_s": t_start,
        "rmse_position_m": m.rmse_position,
        "max_position_error_m": m.max_position_error,
        "rmse_e_x_m": float(m.rmse_e[0]),
        "rmse_e_y_m": float(m.rmse_e[1]),
        "rmse_e_theta_rad": float(m.rmse_e[2]),
        "control_energy": m.control_energy,
        "control_energy_unit": "(m/s)^2 s + (rad/s)^2 s: int (v^2 + omega^2) dt",
    }
    print(json.dumps(report, indent=2))
    if args.out is not None or args.animate is not None:
        _draw_into_files()
        from . import plotting
    name = f"{args.controller} on {args.reference}"
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        # the folder is swapped in whole, with a manifest (tsfmpc._outputs)
        folder = replacing_folder(
            args.out, kind="folder", overwrite=args.overwrite, name="--out"
        )
        with folder as staging:
            staging.mkdir()
            res.save(staging / "result.npz")
            path = plotting.plot_path(res)
            path.set_title(f"{name}: path")
            errors = plotting.plot_errors(res)
            errors[0].set_title(f"{name}: tracking errors")
            inputs = plotting.plot_inputs(res)
            inputs[0].set_title(f"{name}: inputs")
            figures = (("path", path), ("errors", errors[0]), ("inputs", inputs[0]))
            for file, ax in figures:
                figure: Any = ax.figure
                save_figure(figure, staging / f"{file}.png", dpi=110)
            write_text(staging / "metrics.json", json.dumps(report, indent=2) + "\n")
            files = ["result.npz", "metrics.json", *(f"{f}.png" for f, _ in figures)]
            settings = {k: str(v) for k, v in sorted(vars(args).items())}
            write_manifest(staging / MANIFEST, files, settings)
    if args.animate is not None:
        args.animate.parent.mkdir(parents=True, exist_ok=True)
        plotting.animate(res, args.animate, title=name)
        print(f"wrote {args.animate}")
    return 0


def _add_bag_commands(sub: Any, common: argparse.ArgumentParser) -> None:
    """``tsfmpc evaluate BAG`` and ``tsfmpc track BAG --out OUT`` (ROS 2 bags)."""
    evaluate = sub.add_parser(
        "evaluate",
        help="report how a recorded ROS 2 run tracked its path (rosbags extra)",
        formatter_class=_Help,
        parents=[common],
    )
    track = sub.add_parser(
        "track",
        help="run a controller on a ROS 2 bag's path into a bag of commands",
        formatter_class=_Help,
        parents=[common],
    )
    for cmd in (evaluate, track):
        cmd.add_argument("bag", type=Path, help="ROS 2 bag folder (sqlite3 or MCAP)")
        cmd.add_argument("--path-topic", default="/plan", help="nav_msgs/Path")
        cmd.add_argument("--odom-topic", default="/odom", help="nav_msgs/Odometry")
        cmd.add_argument("--cmd-topic", default="/cmd_vel", help="geometry_msgs/Twist")
        cmd.add_argument(
            "--path-index",
            type=_integer,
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
            type=_positive,
            default=0.5,
            help="[m/s^2] for timing a path without stamps",
        )
        cmd.add_argument(
            "--t-start", type=_nonnegative, default=0.0, help="metrics window start [s]"
        )
    evaluate.add_argument(
        "--out", type=Path, default=None, help="folder for metrics.json and figures"
    )
    track.add_argument("--out", type=Path, required=True, help="the output bag folder")
    track.add_argument(
        "--controller",
        choices=("tsmpc", "tsfmpc", "kanayama", "lqr", "lookahead"),
        default="tsmpc",
        help="built with period = 1/rate (the mid-sample law)",
    )
    track.add_argument(
        "--h",
        type=_positive,
        default=None,
        help="prediction time [s] (tsmpc, tsfmpc, lookahead; default 0.2)",
    )
    track.add_argument("--rate", type=_positive, default=50.0, help="control rate [Hz]")
    track.add_argument(
        "--storage", choices=("sqlite3", "mcap"), default="sqlite3", help="output"
    )
    track.add_argument(
        "--overwrite", action="store_true", help="replace an existing output bag"
    )


def _bag_limits(args: argparse.Namespace) -> Any:
    from .simulation import TURTLEBOT3_BURGER

    return TURTLEBOT3_BURGER if args.limits == "turtlebot3_burger" else None


def _bag_report(result: Any, t_start: float) -> dict[str, Any]:
    from .metrics import summarize

    m = summarize(result, t_start=t_start)
    ex, ey, eth = (float(c) for c in m.rmse_e)
    return {
        "t_start_s": t_start,
        "t_end_s": float(result.t[-1]),
        "samples": len(result.t),
        "rmse_position_m": float(m.rmse_position),
        "rmse_e_x_m": ex,
        "rmse_e_y_m": ey,
        "rmse_e_theta_rad": eth,
        "max_position_error_m": float(m.max_position_error),
        "control_energy": float(m.control_energy),
    }


def _evaluate(args: argparse.Namespace) -> int:
    from ._atomic import save_figure, write_text
    from .bags import evaluate_bag

    if args.out is not None:
        _check_folder(args.out, "--out")
    result = evaluate_bag(
        args.bag,
        path_topic=args.path_topic,
        odom_topic=args.odom_topic,
        cmd_topic=args.cmd_topic,
        path_index=args.path_index,
        limits=_bag_limits(args),
        accel_max=args.accel_max,
    )
    report = _bag_report(result, args.t_start)
    print(json.dumps(report, indent=2))
    if args.out is not None:
        _draw_into_files()
        from . import plotting

        args.out.mkdir(parents=True, exist_ok=True)
        for name, ax in (
            ("path", plotting.plot_path(result)),
            ("errors", plotting.plot_errors(result)[0]),
            ("inputs", plotting.plot_inputs(result)[0]),
        ):
            save_figure(ax.figure, args.out / f"{name}.png", dpi=110)
        write_text(args.out / "metrics.json", json.dumps(report, indent=2) + "\n")
    return 0


def _track(args: argparse.Namespace) -> int:
    from ._outputs import check_target
    from .bags import track_bag
    from .controllers import (
        TSFMPC,
        Kanayama,
        LookaheadTaylorMPC,
        LQRTracker,
        TaylorMPC,
    )

    check_target(
        args.out, kind="bag", overwrite=args.overwrite, inputs=[args.bag], name="--out"
    )
    _check_writable(args.out.parent, "--out")
    if args.h is not None and args.controller in ("kanayama", "lqr"):
        raise _UsageError(f"`--h` does not apply to the {args.controller} controller")
    h = 0.2 if args.h is None else args.h
    period = 1.0 / args.rate
    builders: dict[str, Any] = {
        "tsmpc": lambda: TaylorMPC(h=h, period=period),
        "tsfmpc": lambda: TSFMPC(h=h, period=period),
        "kanayama": lambda: Kanayama(period=period),
        "lqr": lambda: LQRTracker(period=period),
        "lookahead": lambda: LookaheadTaylorMPC(h=h, period=period),
    }
    result = track_bag(
        args.bag,
        args.out,
        builders[args.controller](),
        rate=args.rate,
        limits=_bag_limits(args),
        accel_max=args.accel_max,
        path_topic=args.path_topic,
        odom_topic=args.odom_topic,
        cmd_topic=args.cmd_topic,
        path_index=args.path_index,
        storage=args.storage,
        overwrite=args.overwrite,
    )
    print(json.dumps(_bag_report(result, args.t_start), indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
