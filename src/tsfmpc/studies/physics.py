"""``tsfmpc study physics``: every controller on MuJoCo robots, over seeds.

The laws here are derived on the kinematic unicycle; this study runs them on
robots that are not: a TurtleBot3 Burger and a Jackal-size skid-steer in
MuJoCo (:mod:`tsfmpc.physics`: mass, inertia, motors with torque limits, tyres
that slip, a caster, the robot's own driver limits). Robots x references x
control rates x controllers, each cell one batched :func:`~tsfmpc.simulate`
run of ``n`` robots (seeds): robot ``i`` starts at an offset of its own (std
5 cm, 5 cm, 0.05 rad from the reference's start, at rest), on a floor whose
friction is scaled by a factor uniform in [0.8, 1.2] and with its base's mass
scaled by one in [0.7, 1.3] (a payload of +-30 %); the same draws in every
cell, so controllers are compared on the same robots. The controller is fed
the true pose, at the control period (the plant's step).

The references are the paper's two maneuvers and three paths, scaled to each
robot: for the Burger a figure-eight of amplitude 0.4 m and period 30 s and a
limacon (R = 0.4 m, b = 0.3 m, c = 0.25 rad/s), a 1 m square and a U-turn
between lanes 0.6 m apart (both timed by :func:`~tsfmpc.feasible_path`
within the robot's limits), and ``circle(radius=0.5, speed=0.15)``; for the
Jackal the same curves three times as large and six times as fast (the U-turn
keeps its 0.6 m). Every controller follows the comparison study's tuning rule
(errors decay at 10/s: ``h = 0.1`` s, Kanayama's and the LQR's defaults),
declares the control period, and is refused nothing: the robot's driver
clamps ``|v|`` and ``|omega|`` to its published limits, as the real one does.

Per robot: the steady RMSE of the true position against the reference over
the second half of the run, its peak there, and whether the plant stopped it
(tipped over, left the floor). Per cell: mean and 95 % t-interval over the
seeds. The verdict (:data:`VERDICTS`) compares each fuzzy-compensated
controller robot by robot (the same seeds) with the same law without
compensator and with Kanayama: TS-FMPC (the paper's) with TaylorMPC, and
TS-FMPC look-ahead (``TSFMPC(h, lookahead=0.2)``, the compensator on the
look-ahead point's outputs) with Lookahead (``LookaheadTaylorMPC``, the same
0.2 m point) and with TS-FMPC; the mean ratio of their RMSEs and its
interval.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from collections.abc import Callable
from concurrent.futures import Executor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._typing import FloatArray
from .._version import __version__
from ..controllers import TSFMPC, Kanayama, LookaheadTaylorMPC, LQRTracker, TaylorMPC
from ..montecarlo import StudyTable, mean_interval
from ..paths import feasible_path
from ..physics import JACKAL, TURTLEBOT3, PhysicsPlant, Robot
from ..references import circle, figure_eight, limacon
from ..simulation import simulate
from ._report import H, partial_folder, quiet, write_report

__all__ = [
    "CONTROLLERS",
    "RATES",
    "REFERENCES",
    "ROBOTS",
    "VERDICTS",
    "physics",
    "scenario",
    "write_physics_report",
]


@dataclass(frozen=True)
class Scaled:
    """A robot of the study and how its references are scaled.

    Parameters
    ----------
    robot : Robot
        The MuJoCo robot.
    size : float
        Factor on every length of the Burger's references.
    speed : float
        Factor on every speed (times run ``size / speed`` as long).
    accel_max : float
        Acceleration bound of the timed paths, m/s^2.
    """

    robot: Robot
    size: float
    speed: float
    accel_max: float

    @property
    def time(self) -> float:
        """Factor on every duration."""
        return self.size / self.speed


#: The robots, by the name the table uses.
ROBOTS = {
    "turtlebot3": Scaled(TURTLEBOT3, size=1.0, speed=1.0, accel_max=0.5),
    "jackal": Scaled(JACKAL, size=3.0, speed=6.0, accel_max=3.0),
}

#: The references, by the name the table uses.
REFERENCES = ("figure-eight", "limacon", "square", "u-turn", "circle")

#: Control rates [Hz].
RATES = (50, 20)

#: The controllers, by the name the table uses.
CONTROLLERS = (
    "TaylorMPC",
    "TS-FMPC",
    "Lookahead",
    "TS-FMPC look-ahead",
    "Kanayama",
    "LQR",
)

#: The verdict's pairs: a controller with a fuzzy compensator, and what it is
#: compared with robot by robot (the law without it, and Kanayama).
VERDICTS = (
    ("TS-FMPC", "TaylorMPC"),
    ("TS-FMPC", "Kanayama"),
    ("TS-FMPC look-ahead", "Lookahead"),
    ("TS-FMPC look-ahead", "TS-FMPC"),
    ("TS-FMPC look-ahead", "Kanayama"),
)

#: Duration of a run on the Burger, s (scaled by the robot's time factor;
#: a timed path runs to its end if that is sooner).
T_RUN = 24.0

#: The initial offsets' standard deviations (x, y in m per unit size, theta).
OFFSET = (0.05, 0.05, 0.05)


def scenario(robot: str, reference: str, *, t_run: float = T_RUN) -> tuple[Any, float]:
    """Return a reference scaled to `robot` and the duration it is run.

    Parameters
    ----------
    robot : str
        A name of :data:`ROBOTS`.
    reference : str
        A name of :data:`REFERENCES`.
    t_run : float, optional
        The run's duration on the Burger, s (scaled by the robot's time).

    Returns
    -------
    tuple
        The reference and the run's duration in s.
    """
    s = ROBOTS[robot]
    length, rate = s.size, s.speed / s.size
    t_run = t_run * s.time
    ref: Any
    if reference == "figure-eight":
        ref = figure_eight(amplitude=0.4 * length, period=30.0 * s.time)
    elif reference == "limacon":
        ref = limacon(radius=0.4 * length, modulation=0.3 * length, rate=0.25 * rate)
    elif reference == "circle":
        ref = circle(radius=0.5 * length, speed=0.15 * s.speed)
    elif reference == "square":
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]) * length
        ref = feasible_path(corners, s.robot.limits(), accel_max=s.accel_max)
    elif reference == "u-turn":  # lanes 0.6 m apart on every robot
        legs = [0.0, 0.5, 1.0, 1.25, 1.3, 1.25, 1.0, 0.5, 0.0]
        lanes = [0.0, 0.0, 0.0, 0.05, 0.3, 0.55, 0.6, 0.6, 0.6]
        points = np.column_stack((np.array(legs) * length, lanes))
        ref = feasible_path(points, s.robot.limits(), accel_max=s.accel_max)
    else:
        raise ValueError(
            f"`reference` must be one of {', '.join(REFERENCES)}; got {reference!r}"
        )
    t_max = getattr(ref, "t_max", None)  # None: the curve goes on
    return ref, float(t_run if t_max is None else min(t_run, t_max))


def _controller(name: str, period: float) -> Any:
    builders: dict[str, Callable[[], Any]] = {
        "TaylorMPC": lambda: TaylorMPC(h=H, period=period),
        "TS-FMPC": lambda: TSFMPC(h=H, period=period),
        "Lookahead": lambda: LookaheadTaylorMPC(h=H, period=period),
        "TS-FMPC look-ahead": lambda: TSFMPC(h=H, lookahead=0.2, period=period),
        "Kanayama": lambda: Kanayama(period=period),
        "LQR": lambda: LQRTracker(period=period),
    }
    return builders[name]()


@dataclass(frozen=True)
class Cell:
    """One cell of the grid: a robot, a reference, a rate, a controller."""

    robot: str
    reference: str
    rate: int
    controller: str


def _draws(n: int, seed: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return the robots' offsets, friction and mass factors: the same per cell."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 20]))
    offsets = rng.normal(scale=OFFSET, size=(n, 3))
    return offsets, rng.uniform(0.8, 1.2, n), rng.uniform(0.7, 1.3, n)


def _run_cell(job: tuple[Cell, int, int, float]) -> dict[str, Any]:
    """Run one cell (in a worker): one batched simulation of `n` robots."""
    cell, n, seed, t_run = job
    scaled = ROBOTS[cell.robot]
    ref, t_final = scenario(cell.robot, cell.reference, t_run=t_run)
    period = 1.0 / cell.rate
    offsets, friction, mass = _draws(n, seed)
    offsets[:, :2] *= scaled.size
    plant = PhysicsPlant(scaled.robot, friction=friction, mass_scale=mass)
    steps = math.floor(t_final / period + 1e-9)  # within a timed path's end
    with warnings.catch_warnings():
        # what they warn about (a straight reference, a period near a bound)
        # is what the table measures
        warnings.simplefilter("ignore", UserWarning)
        res = simulate(
            _controller(cell.controller, period),
            ref,
            ref(0.0).q + offsets,
            t_final=steps * period,
            dt=period,
            control_period=period,
            plant=plant,
            ignore_errors=True,
        )
    late = res.t >= 0.5 * steps * period
    e = res.e[late]
    distance = np.hypot(e[..., 0], e[..., 1])
    ok = np.asarray(res.success)
    stopped = ["" for _ in range(n)]
    for failure in res.failures:
        stopped[failure.robot] = failure.reason
    return {
        "cell": cell,
        "rmse": np.where(ok, np.sqrt(np.mean(distance**2, axis=0)), np.inf),
        "peak": np.where(ok, distance.max(axis=0), np.inf),
        "stopped": stopped,
        "friction": friction,
        "mass_scale": mass,
        "t_final": steps * period,
    }


def _grid(quick: bool) -> list[Cell]:
    robots = tuple(ROBOTS)
    refs = ("circle",) if quick else REFERENCES
    rates = (50,) if quick else RATES
    cells = [
        Cell(robot, ref, rate, ctrl)
        for robot in robots
        for ref in refs
        for rate in rates
        for ctrl in CONTROLLERS
    ]
    # the longest first (the Burger's, then the fastest rate): the pool stays busy
    return sorted(cells, key=lambda c: (c.robot != "turtlebot3", -c.rate))


def physics(
    out: Path,
    *,
    n: int = 20,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Run every controller on the MuJoCo robots; write the report into `out`.

    The grid: :data:`ROBOTS` x :data:`REFERENCES` x :data:`RATES` x
    :data:`CONTROLLERS`, each cell `n` seeded robots over :data:`T_RUN`
    (scaled to the robot; ``quick``: the circle at 50 Hz, 2 robots, 4 s).
    Writes ``physics.csv`` (one row per robot and cell, with ``physics.json``),
    ``physics.md`` and ``physics.png``.

    Parameters
    ----------
    out : Path
        Output folder.
    n : int, optional
        Robots (seeds) per cell, at least 2.
    seed : int, optional
        Seed of the offsets, the friction and the payloads.
    quick : bool, optional
        A smoke run of one reference and rate.
    executor : concurrent.futures.Executor, optional
        Runs the cells (one task per cell); None: in this process.
    progress : callable, optional
        Called with a message per finished cell.

    Returns
    -------
    StudyTable
        One row per robot and cell: ``robot``, ``reference``, ``rate_hz``,
        ``controller``, ``seed`` (the robot), ``friction``, ``mass_scale``,
        ``rmse``, ``peak`` (m; inf for a robot the plant stopped) and
        ``stopped`` (why, or empty).
    """
    out.mkdir(parents=True, exist_ok=True)
    say = progress or quiet
    n = 2 if quick else n
    if n < 2:
        raise ValueError(f"`n` must be at least 2 (an interval over seeds), got {n}")
    cells = _grid(quick)
    labels = {"n": n, "seed": seed, "quick": quick}
    partial = partial_folder(out, "physics", labels)
    partial.mkdir(parents=True, exist_ok=True)
    t_run = 4.0 if quick else T_RUN
    jobs = [(cell, n, seed, t_run) for cell in cells]
    results: dict[Cell, dict[str, Any]] = {}
    todo = []
    for job in jobs:
        done = _load(_cell_file(partial, job))
        if done is None:
            todo.append(job)
        else:
            results[job[0]] = done
    if executor is None:
        finished: Any = (_run_cell(job) for job in todo)
    else:
        finished = (
            f.result()
            for f in as_completed(executor.submit(_run_cell, j) for j in todo)
        )
    for k, result in enumerate(finished, start=1):
        cell = result["cell"]
        _save(_cell_file(partial, (cell, n, seed, t_run)), result)
        results[cell] = result
        say(
            f"physics: {k}/{len(todo)} cells ({cell.robot}, {cell.reference}, "
            f"{cell.rate} Hz, {cell.controller})"
        )
    metadata = {
        "study": "physics",
        "version": __version__,
        "configuration": labels,
        "offset_std": list(OFFSET),
        "friction_range": [0.8, 1.2],
        "mass_scale_range": [0.7, 1.3],
        "t_run_turtlebot3_s": t_run,
        "h": H,
        "feedback": "truth",
    }
    table = _table([results[c] for c in cells], n, metadata)
    write_physics_report(out, table)
    return table


def _cell_file(partial: Path, job: tuple[Cell, int, int, float]) -> Path:
    cell, n, seed, t_run = job
    key = json.dumps([__version__, asdict(cell), n, seed, t_run])
    return partial / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.json"


def _save(path: Path, result: dict[str, Any]) -> None:
    from .._atomic import write_text

    data = {k: v for k, v in result.items() if k != "cell"}
    data = {k: np.asarray(v).tolist() for k, v in data.items()}
    write_text(path, json.dumps({"cell": asdict(result["cell"]), **data}))


def _load(path: Path) -> dict[str, Any] | None:
    if not path.exists():
        return None
    data: dict[str, Any] = json.loads(path.read_text())
    data["cell"] = Cell(**data["cell"])
    return data


def _table(
    results: list[dict[str, Any]], n: int, metadata: dict[str, Any]
) -> StudyTable:
    columns: dict[str, list[Any]] = {
        k: []
        for k in (
            "robot", "reference", "rate_hz", "controller", "seed", "friction",
            "mass_scale", "rmse", "peak", "stopped",
        )
    }  # fmt: skip
    for r in results:
        cell = r["cell"]
        columns["robot"] += [cell.robot] * n
        columns["reference"] += [cell.reference] * n
        columns["rate_hz"] += [cell.rate] * n
        columns["controller"] += [cell.controller] * n
        columns["seed"] += list(range(n))
        for key in ("friction", "mass_scale", "rmse", "peak", "stopped"):
            columns[key] += list(np.asarray(r[key]).tolist())
    return StudyTable({k: np.asarray(v) for k, v in columns.items()}, metadata)


def write_physics_report(out: Path, table: StudyTable) -> None:
    """Write the study's Markdown summary and figure beside its table.

    Parameters
    ----------
    out : Path
        The output folder.
    table : StudyTable
        A table of :func:`physics`.
    """
    markdown = _markdown(table)
    write_report(out, "physics", table, markdown, _figure(table))


def _cells(table: StudyTable) -> list[tuple[str, str, int]]:
    c = table.columns
    seen: dict[tuple[str, str, int], None] = {}
    for robot, ref, rate in zip(c["robot"], c["reference"], c["rate_hz"], strict=True):
        seen[(str(robot), str(ref), int(rate))] = None
    return list(seen)


def _rmse(table: StudyTable, robot: str, ref: str, rate: int, ctrl: str) -> FloatArray:
    c = table.columns
    pick = (
        (c["robot"] == robot)
        & (c["reference"] == ref)
        & (c["rate_hz"] == rate)
        & (c["controller"] == ctrl)
    )
    return np.asarray(c["rmse"][pick], dtype=float)


def _mm(values: FloatArray) -> str:
    if not np.isfinite(values).all():
        stopped = int(np.count_nonzero(~np.isfinite(values)))
        return f"{stopped}/{len(values)} stopped"
    mean, low, high = mean_interval(values)
    return f"{1e3 * mean:.2f} [{1e3 * low:.2f}, {1e3 * high:.2f}]"


def _ratio(
    a: FloatArray, b: FloatArray
) -> tuple[tuple[float, float, float], int] | None:
    """Mean and interval of a / b over the robots both finished, and how many."""
    both = np.isfinite(a) & np.isfinite(b)
    if np.count_nonzero(both) < 2:
        return None
    return mean_interval(a[both] / b[both]), int(np.count_nonzero(both))


def _markdown(table: StudyTable) -> list[str]:
    controllers = [c for c in CONTROLLERS if c in set(table.columns["controller"])]
    n = int(table.columns["seed"].max()) + 1
    lines = [
        "# Every controller on MuJoCo robots",
        "",
        f"Steady RMSE of the true position (second half of the run), mm: mean and "
        f"95 % interval over {n} robots (initial offsets, friction x[0.8, 1.2], "
        "payload x[0.7, 1.3]); the controller fed the true pose. 'k/n stopped': "
        "k robots the plant stopped (tipped over, left the floor).",
        "",
        "| robot | reference | rate | " + " | ".join(controllers) + " |",
        "|---|---|---|" + "---|" * len(controllers),
    ]
    cells = _cells(table)
    for robot, ref, rate in cells:
        row = [_mm(_rmse(table, robot, ref, rate, ctrl)) for ctrl in controllers]
        lines.append(f"| {robot} | {ref} | {rate} Hz | " + " | ".join(row) + " |")
    lines += ["", "## Does the compensator help on a plant it was not built for?", ""]
    c = table.columns
    for fuzzy, other in VERDICTS:
        if fuzzy not in controllers or other not in controllers:
            continue
        for robot in dict.fromkeys(r for r, _, _ in cells):
            counts = {"lower": 0, "higher": 0, "same": 0}
            ratios = []
            for _, ref, rate in (cell for cell in cells if cell[0] == robot):
                found = _ratio(
                    _rmse(table, robot, ref, rate, fuzzy),
                    _rmse(table, robot, ref, rate, other),
                )
                if found is None:
                    continue
                (mean, low, high), both = found
                ratios.append((mean, ref, rate, both))
                key = "lower" if high < 1.0 else "higher" if low > 1.0 else "same"
                counts[key] += 1
            if not ratios:
                continue
            lo, hi = min(ratios), max(ratios)
            partial = sum(1 for r in ratios if r[3] < n)
            lines.append(
                f"- {robot}, {fuzzy} against {other}: of {len(ratios)} cells, "
                f"{fuzzy}'s RMSE is lower (the 95 % interval of the per-robot ratio "
                f"below 1) in {counts['lower']}, higher in {counts['higher']}, not "
                f"distinguishable in {counts['same']}; the mean ratio ranges from "
                f"{lo[0]:.3f} ({lo[1]}, {lo[2]} Hz) to {hi[0]:.3f} ({hi[1]}, "
                f"{hi[2]} Hz)"
                + (
                    f" ({partial} cells compared on the robots both finished)"
                    if partial
                    else ""
                )
                + "."
            )
    lines += ["", "## Robots the plant stopped", ""]
    stopped = c["stopped"] != ""
    if not stopped.any():
        lines.append("None.")
    for robot in dict.fromkeys(c["robot"].tolist()):
        for ctrl in controllers:
            mine = stopped & (c["robot"] == robot) & (c["controller"] == ctrl)
            if mine.any():
                reasons = sorted(
                    {str(r).rsplit(": ", 1)[-1] for r in c["stopped"][mine]}
                )
                total = int(
                    np.count_nonzero((c["robot"] == robot) & (c["controller"] == ctrl))
                )
                lines.append(
                    f"- {robot}, {ctrl}: {int(np.count_nonzero(mine))} of {total} "
                    f"runs ({', '.join(reasons)})"
                )
    return lines


def _figure(table: StudyTable) -> Any:
    import matplotlib.pyplot as plt

    controllers = [c for c in CONTROLLERS if c in set(table.columns["controller"])]
    cells = _cells(table)
    robots = list(dict.fromkeys(c[0] for c in cells))
    fig, axes = plt.subplots(
        len(robots), 1, figsize=(10, 3.2 * len(robots)), layout="constrained",
        squeeze=False,
    )  # fmt: skip
    width = 0.8 / len(controllers)
    for ax, robot in zip(axes[:, 0], robots, strict=True):
        mine = [c for c in cells if c[0] == robot]
        x = np.arange(len(mine))
        for j, ctrl in enumerate(controllers):
            means, errs, stops = [], [], []
            for _, ref, rate in mine:
                v = _rmse(table, robot, ref, rate, ctrl)
                done = v[np.isfinite(v)]
                stops.append(len(v) - len(done))
                if len(done) >= 2:  # a cell with stops: the robots that finished
                    mean, low, high = mean_interval(done)
                    means.append(1e3 * mean)
                    errs.append((1e3 * (mean - low), 1e3 * (high - mean)))
                else:
                    means.append(np.nan)
                    errs.append((0.0, 0.0))
            at = x + (j - (len(controllers) - 1) / 2) * width
            bars = ax.bar(
                at, means, width, yerr=np.array(errs).T, capsize=2, label=ctrl
            )
            for bar, stopped, mean in zip(bars, stops, means, strict=True):
                if stopped:
                    bar.set_hatch("//")
                    ax.annotate(
                        f"{stopped}\nstopped",
                        (bar.get_x() + bar.get_width() / 2, mean),
                        ha="center",
                        va="bottom",
                        fontsize=6,
                    )
        ax.set_xticks(x, [f"{ref}\n{rate} Hz" for _, ref, rate in mine], fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("steady RMSE [mm]")
        ax.set_title(
            f"{robot} (MuJoCo): mean and 95 % interval over seeds "
            "(hatched: over the robots not stopped)"
        )
        ax.legend(fontsize=7, ncol=3)
    return fig
