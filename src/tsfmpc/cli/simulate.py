"""``tsfmpc simulate``: one reference, one controller, its metrics and figures."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from .common import (
    Command,
    UsageError,
    check_file,
    check_folder,
    draw_into_files,
    finite,
    nonnegative,
    nonnegative_int,
    nonzero,
    positive,
)
from .controllers import CONTROLLERS, DEFAULT_CONTROLLER, build, describe

__all__ = ["COMMAND"]

#: What ``--robot`` may name: the kinematic plant, or a MuJoCo robot.
ROBOTS = ("kinematic", "turtlebot3", "jackal")


def add_arguments(sim: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``tsfmpc simulate``."""
    sim.add_argument(
        "--reference",
        choices=("figure_eight", "limacon", "circle", "line"),
        default="figure_eight",
        help="the reference trajectory",
    )
    sim.add_argument(
        "--controller",
        choices=tuple(CONTROLLERS),
        default=DEFAULT_CONTROLLER,
        help="the control law (listed below)",
    )
    sim.add_argument(
        "--h",
        type=positive,
        default=None,
        help="prediction time [s] (default: the controller's, listed below)",
    )
    sim.add_argument(
        "--q0",
        type=finite,
        nargs=3,
        default=(0.0, 2.0, round(math.pi / 4, 4)),
        metavar=("X", "Y", "THETA"),
        help="initial pose [m m rad]",
    )
    sim.add_argument("--t-final", type=positive, default=20.0, help="duration [s]")
    sim.add_argument(
        "--robot",
        choices=ROBOTS,
        default="kinematic",
        help="the simulated robot: the unicycle the laws assume, or a MuJoCo "
        "TurtleBot3 Burger or Jackal-size skid-steer (the mujoco extra)",
    )
    sim.add_argument(
        "--feedback",
        choices=("truth", "odometry"),
        default="truth",
        help="what the controller sees: the true pose or the wheel odometry "
        "(--robot turtlebot3 or jackal)",
    )
    sim.add_argument(
        "--dt",
        type=positive,
        default=None,
        help="the plant's step [s] (default: 1e-3, the RK4 step; with a MuJoCo "
        "--robot the control period, a multiple of its 2 ms physics step)",
    )
    sim.add_argument(
        "--control-period",
        type=positive,
        default=None,
        help="input held over this period [s], a multiple of --dt (default: --dt)",
    )
    sim.add_argument(
        "--noise",
        type=nonnegative,
        default=0.0,
        help="pose noise std [m, m and rad]",
    )
    sim.add_argument("--seed", type=nonnegative_int, default=0, help="of the noise")
    sim.add_argument(
        "--kv", type=nonzero, default=1.0, help="plant speed gain [-] (1: exact)"
    )
    sim.add_argument(
        "--komega",
        type=nonzero,
        default=1.0,
        help="plant turn-rate gain [-] (1: exact)",
    )
    sim.add_argument(
        "--t-start",
        type=nonnegative,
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


def run(args: argparse.Namespace) -> int:
    """Run ``tsfmpc simulate``; return the exit code."""
    from .. import references
    from .._atomic import save_figure, write_text
    from .._outputs import MANIFEST, check_target, replacing_folder, write_manifest
    from ..metrics import summarize
    from ..simulation import simulate

    # a controller built for the period runs its mid-sample law (and, with a
    # look-ahead, the period's schedule of the look-ahead distance)
    ctrl = build(args.controller, args.h, args.control_period)
    plant, dt = _plant(args)
    if args.t_start is not None and args.t_start >= args.t_final:
        raise UsageError(
            f"`--t-start` must be below `--t-final` = {args.t_final:g} s, "
            f"got {args.t_start:g}"
        )
    if args.out is not None:
        check_folder(args.out, "--out")
        check_target(args.out, kind="folder", overwrite=args.overwrite, name="--out")
    if args.animate is not None:
        check_file(args.animate, "--animate", (".gif", ".mp4"))
        check_target(
            args.animate, kind="animation", overwrite=args.overwrite, name="--animate"
        )
        if args.animate.suffix.lower() == ".mp4":
            from matplotlib.animation import FFMpegWriter

            if not FFMpegWriter.isAvailable():
                raise UsageError("`--animate` .mp4 needs ffmpeg; give a .gif name")
    ref = getattr(references, args.reference)()
    try:
        res = simulate(
            ctrl,
            ref,
            args.q0,
            t_final=args.t_final,
            dt=dt,
            control_period=args.control_period,
            measurement_noise=args.noise,
            rng=args.seed,
            plant=plant,
            feedback=args.feedback,
        )
    except MemoryError:  # refused before any work; said in this command's flags
        raise UsageError(_too_long(args.t_final, dt)) from None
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
        draw_into_files()
        from .. import plotting
    name = f"{args.controller} on {args.reference}" + (
        "" if args.robot == "kinematic" else f", {args.robot} (MuJoCo)"
    )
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
            plain = (str, int, float, bool, Path, list, tuple, type(None))
            settings = {
                k: str(v) for k, v in sorted(vars(args).items()) if isinstance(v, plain)
            }
            write_manifest(staging / MANIFEST, files, settings)
    if args.animate is not None:
        args.animate.parent.mkdir(parents=True, exist_ok=True)
        plotting.animate(res, args.animate, title=name)
        print(f"wrote {args.animate}")
    return 0


def _plant(args: argparse.Namespace) -> tuple[Any, float]:
    """Return the plant `--robot` names and the step it runs at."""
    from ..simulation import PlantMismatch

    if args.robot == "kinematic":
        if args.feedback == "odometry":
            raise UsageError(
                "`--feedback odometry` needs a robot with wheel encoders: "
                "`--robot turtlebot3` or `--robot jackal`"
            )
        dt = 1e-3 if args.dt is None else args.dt
        return PlantMismatch(args.kv, args.komega), dt
    if (args.kv, args.komega) != (1.0, 1.0):
        raise UsageError(
            "`--kv` and `--komega` set the kinematic plant's gains; a MuJoCo "
            f"`--robot {args.robot}` has its own motors and wheels"
        )
    from .. import physics  # the mujoco extra: its ImportError names it

    make = (
        physics.turtlebot3_plant
        if args.robot == "turtlebot3"
        else (physics.jackal_plant)
    )
    step = args.control_period if args.dt is None else args.dt
    return make(), 0.02 if step is None else step


def _too_long(t_final: float, dt: float) -> str:
    """Say how long a run at `dt` can be kept in memory, in flag terms."""
    from ..simulation.settings import estimate_memory, memory_budget

    records = round(t_final / dt) + 1
    need, budget = estimate_memory(records, 1), memory_budget()
    per_record = estimate_memory(2, 1) - estimate_memory(1, 1)
    steps = max(0, (budget - estimate_memory(1, 1)) // per_record)
    return (
        f"`--t-final` {t_final:g} s at `--dt` {dt:g} s keeps {records} records, "
        f"about {need / 2**30:.3g} GiB, more than half this machine's memory "
        f"({budget / 2**30:.3g} GiB): give `--t-final` {steps * dt:.4g} s or less, "
        "or a larger `--dt`"
    )


COMMAND = Command(
    name="simulate",
    help="simulate one reference and print metrics",
    add_arguments=add_arguments,
    run=run,
    epilog=describe,
)
