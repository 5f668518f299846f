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
the true pose, at the control period (the plant's step); the controllers of
:data:`ODOMETRY_CONTROLLERS` run a second time fed the robot's wheel odometry.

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
The CasADi NMPC (the comparison study's: 10 intervals, the reference
previewed, the robot's limits as bounds) runs on the first
:data:`NMPC_ROBOTS` robots of each cell only. Nav2's Regulated Pure Pursuit
and MPPI (:data:`MPPI_BATCH` samples) are path followers: they follow the
reference's path over the run at its mean speed, with no clock.

Per robot: the steady RMSE of the true position against the reference over
the second half of the run, its peak there, the RMS distance to the
reference's path over that half (what judges a follower), the odometry's
drift at the end, and whether the plant stopped it (tipped over, left the
floor). Per cell: mean and 95 % t-interval over the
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
from ..controllers import (
    MPPI,
    NMPC,
    TSFMPC,
    Kanayama,
    LookaheadTaylorMPC,
    LQRTracker,
    RegulatedPurePursuit,
    TaylorMPC,
)
from ..controllers.mppi import Critics
from ..metrics import path_errors
from ..montecarlo import StudyTable, mean_interval
from ..paths import feasible_path
from ..physics import JACKAL, TURTLEBOT3, PhysicsPlant, Robot
from ..polyline import Polyline, polyline_from_reference
from ..protocols import ReferenceSample
from ..references import circle, figure_eight, limacon
from ..simulation import simulate
from ._report import H, partial_folder, quiet, write_report

__all__ = [
    "CONTROLLERS",
    "FOLLOWERS",
    "MPPI_BATCH",
    "NMPC_ROBOTS",
    "ODOMETRY_CONTROLLERS",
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
    "NMPC",
    "RPP",
    "MPPI",
)

#: The path followers (Nav2's): they follow the reference's path over the
#: run, at a speed of their own, with no clock; the timed RMSE of the main
#: table then measures their pace as much as their tracking, the path table
#: (distance to the path) is the one that judges them.
FOLLOWERS = ("RPP", "MPPI")

#: Robots per cell for the NMPC (the first of the cell's seeds): IPOPT solves
#: each robot's problem at every sample, about 10 ms a solve here, 40 times the
#: other laws' cost; a cell of 20 would take the grid hours.
NMPC_ROBOTS = 5

#: The controllers also run fed the robot's wheel odometry instead of the true
#: pose (the paper's TS-FMPC and the library's recommended one): what drift
#: costs on the true pose.
ODOMETRY_CONTROLLERS = ("TS-FMPC", "TS-FMPC look-ahead")

#: MPPI's samples per robot and call (Nav2's TurtleBot configuration: 2000;
#: the Nav2 study's 50, so that the grid finishes on a laptop).
MPPI_BATCH = 50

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


def _controller(
    name: str, period: float, reference: Any, robot: Robot, speed: float, seed: int
) -> Any:
    """Build controller `name`; `speed` is a follower's top speed (m/s)."""
    builders: dict[str, Callable[[], Any]] = {
        "TaylorMPC": lambda: TaylorMPC(h=H, period=period),
        "TS-FMPC": lambda: TSFMPC(h=H, period=period),
        "Lookahead": lambda: LookaheadTaylorMPC(h=H, period=period),
        "TS-FMPC look-ahead": lambda: TSFMPC(h=H, lookahead=0.2, period=period),
        "Kanayama": lambda: Kanayama(period=period),
        "LQR": lambda: LQRTracker(period=period),
        # the compare study's NMPC: 10 intervals, the reference previewed,
        # the robot's driver limits as its bounds
        "NMPC": lambda: NMPC(period, 10, reference=reference, limits=robot.limits()),
        "RPP": lambda: RegulatedPurePursuit(period, max_linear_vel=speed),
        "MPPI": lambda: MPPI(
            period,
            batch_size=MPPI_BATCH,
            vx_max=speed,
            critics=Critics(path_align_offset=_path_align_offset(speed)),
            rng=np.random.SeedSequence([seed, 2]),
        ),
    }
    return builders[name]()


def _path_align_offset(speed: float) -> int:
    """MPPI's path-align offset scaled to `speed` as the Nav2 study scales it.

    Nav2's 20 plan points are set for its 0.5 m/s; at a lower speed the
    horizon does not reach them and the critic never acts (the Nav2 study's
    ``PATH_ALIGN_OFFSET``); within MPPI's 56-step horizon.
    """
    return int(min(max(1, round(20 * speed / 0.5)), 56))


class _Lap:
    """A reference with an end: the path a follower reads is the run's.

    Parameters
    ----------
    inner : callable
        The reference.
    t_max : float
        The end of the run, s: the path is the reference's over ``[0, t_max]``.
    """

    def __init__(self, inner: Any, t_max: float) -> None:
        self.inner = inner
        self.t_max = float(t_max)

    def __call__(self, t: Any, /) -> ReferenceSample:
        """Return the reference at time(s) `t`."""
        sample: ReferenceSample = self.inner(t)
        return sample


@dataclass(frozen=True)
class Cell:
    """One cell of the grid: a robot, a reference, a rate, a controller.

    ``feedback`` is what the controller sees: the true pose, or the robot's
    wheel odometry (:data:`ODOMETRY_CONTROLLERS` only).
    """

    robot: str
    reference: str
    rate: int
    controller: str
    feedback: str = "truth"


def _draws(n: int, seed: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return the robots' offsets, friction and mass factors: the same per cell."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 20]))
    offsets = rng.normal(scale=OFFSET, size=(n, 3))
    return offsets, rng.uniform(0.8, 1.2, n), rng.uniform(0.7, 1.3, n)


def _robots(cell: Cell, n: int) -> int:
    """Robots of a cell: `n`, the NMPC's first :data:`NMPC_ROBOTS` of them."""
    return min(n, NMPC_ROBOTS) if cell.controller == "NMPC" else n


def _run_cell(job: tuple[Cell, int, int, float]) -> dict[str, Any]:
    """Run one cell (in a worker): one batched simulation of its robots."""
    cell, n, seed, t_run = job
    scaled = ROBOTS[cell.robot]
    ref, t_final = scenario(cell.robot, cell.reference, t_run=t_run)
    period = 1.0 / cell.rate
    m = _robots(cell, n)
    offsets, friction, mass = (a[:m] for a in _draws(n, seed))
    offsets[:, :2] *= scaled.size
    plant = PhysicsPlant(scaled.robot, friction=friction, mass_scale=mass)
    steps = math.floor(t_final / period + 1e-9)  # within a timed path's end
    t_end = steps * period
    lap = _Lap(ref, t_end)  # the run's path: what the followers follow
    path = _path(lap, scaled.size)
    # a follower's top speed: the reference's mean over the run, so that it
    # ends the path about when the reference does
    speed = min(path.length / t_end, scaled.robot.v_max)
    controller = _controller(cell.controller, period, ref, scaled.robot, speed, seed)
    with warnings.catch_warnings():
        # what they warn about (a straight reference, a period near a bound)
        # is what the table measures
        warnings.simplefilter("ignore", UserWarning)
        res = simulate(
            controller,
            lap if cell.controller in FOLLOWERS else ref,
            ref(0.0).q + offsets,
            t_final=t_end,
            dt=period,
            control_period=period,
            plant=plant,
            feedback=cell.feedback,
            ignore_errors=True,
        )
    late = res.t >= 0.5 * t_end
    e = res.e[late]
    distance = np.hypot(e[..., 0], e[..., 1])
    ok = np.asarray(res.success)
    cross = np.full(m, np.inf)
    if ok.any():
        q = res.q.reshape(len(res.t), m, 3)[:, ok]
        lateral = path_errors(q, path).cross_track[late]
        cross[ok] = np.sqrt(np.mean(lateral**2, axis=0))
    odometry = np.asarray(res.q_odometry).reshape(len(res.t), m, 3)
    true = res.q.reshape(len(res.t), m, 3)
    drift = np.hypot(*(odometry[-1, :, :2] - true[-1, :, :2]).T)
    stopped = ["" for _ in range(m)]
    for failure in res.failures:
        stopped[failure.robot] = failure.reason
    return {
        "cell": cell,
        "rmse": np.where(ok, np.sqrt(np.mean(distance**2, axis=0)), np.inf),
        "peak": np.where(ok, distance.max(axis=0), np.inf),
        "cross_track": cross,
        "drift": np.where(ok, drift, np.inf),
        "stopped": stopped,
        "friction": friction,
        "mass_scale": mass,
        "t_final": t_end,
        "follower_speed": speed,
    }


def _path(reference: _Lap, size: float) -> Polyline:
    """Return the run's path, a point per millimetre per unit of robot size.

    A 1 mm chord leaves a curve of radius r by (1 mm)^2 / (8 r): 1.25e-6 m at
    r = 0.1 m, below the errors measured against it.
    """
    return polyline_from_reference(reference, spacing=1e-3 * size)


def _grid(quick: bool) -> list[Cell]:
    robots = tuple(ROBOTS)
    refs = ("circle",) if quick else REFERENCES
    rates = (50,) if quick else RATES
    cells = [
        Cell(robot, ref, rate, ctrl, feedback)
        for robot in robots
        for ref in refs
        for rate in rates
        for ctrl in CONTROLLERS
        for feedback in (
            ("truth", "odometry") if ctrl in ODOMETRY_CONTROLLERS else ("truth",)
        )
    ]
    # the longest first (the NMPC's, the Burger's, then the fastest rate): the
    # pool stays busy
    return sorted(
        cells,
        key=lambda c: (c.controller != "NMPC", c.robot != "turtlebot3", -c.rate),
    )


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
        ``feedback`` (``truth`` or ``odometry``), ``rmse``, ``peak``,
        ``cross_track`` (the steady RMS distance to the path), ``drift`` (the
        odometry's distance from the truth at the end; m, inf for a robot the
        plant stopped) and ``stopped`` (why, or empty).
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
        "odometry_controllers": list(ODOMETRY_CONTROLLERS),
        "nmpc_robots": min(n, NMPC_ROBOTS),
        "mppi_batch": MPPI_BATCH,
        "followers": list(FOLLOWERS),
    }
    table = _table([results[c] for c in cells], n, metadata)
    write_physics_report(out, table)
    return table


def _cell_file(partial: Path, job: tuple[Cell, int, int, float]) -> Path:
    cell, n, seed, t_run = job
    key = json.dumps([__version__, asdict(cell), n, _robots(cell, n), seed, t_run])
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
            "mass_scale", "rmse", "peak", "cross_track", "drift", "stopped",
            "feedback",
        )
    }  # fmt: skip
    for r in results:
        cell, m = r["cell"], len(r["rmse"])
        columns["robot"] += [cell.robot] * m
        columns["reference"] += [cell.reference] * m
        columns["rate_hz"] += [cell.rate] * m
        columns["controller"] += [cell.controller] * m
        columns["seed"] += list(range(m))
        columns["feedback"] += [cell.feedback] * m
        keys = ("friction", "mass_scale", "rmse", "peak", "cross_track", "drift")
        for key in (*keys, "stopped"):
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
    c = table.columns
    feedback = c["feedback"] if "feedback" in c else np.full(len(c["rmse"]), "truth")
    truth = _subset(table, feedback == "truth")
    markdown = _markdown(truth)
    if (feedback == "odometry").any():
        markdown += _odometry_lines(_subset(table, feedback == "odometry"), truth)
    write_report(out, "physics", table, markdown, _figure(truth))


def _subset(table: StudyTable, rows: Any) -> StudyTable:
    """Return the table's `rows` (a boolean mask)."""
    return StudyTable({k: v[rows] for k, v in table.columns.items()}, table.metadata)


def _odometry_lines(odometry: StudyTable, truth: StudyTable) -> list[str]:
    """Return the section on the controllers fed the wheel odometry."""
    controllers = [
        c for c in CONTROLLERS if c in set(odometry.columns["controller"].tolist())
    ]
    head = " | ".join(
        f"{ctrl} fed truth | {ctrl} fed odometry | {ctrl}: odometry drift"
        for ctrl in controllers
    )
    lines = [
        "",
        "## Fed the wheel odometry",
        "",
        "The same robots with the controller fed the pose the robot's wheel "
        "odometry reports (integrated from its encoders at the control rate, as "
        "its base driver does) instead of the true pose: the steady RMSE of the "
        "true position as above, mm, and the odometry's distance from the truth "
        "at the end of the run (its drift), mm; mean and 95 % interval.",
        "",
        f"| robot | reference | rate | {head} |",
        "|---|---|---|" + "---|" * (3 * len(controllers)),
    ]
    for robot, ref, rate in _cells(odometry):
        row = []
        for ctrl in controllers:
            row += [
                _mm(_rmse(truth, robot, ref, rate, ctrl)),
                _mm(_rmse(odometry, robot, ref, rate, ctrl)),
                _mm(_rmse(odometry, robot, ref, rate, ctrl, "drift")),
            ]
        lines.append(f"| {robot} | {ref} | {rate} Hz | " + " | ".join(row) + " |")
    return lines


def _cells(table: StudyTable) -> list[tuple[str, str, int]]:
    c = table.columns
    seen: dict[tuple[str, str, int], None] = {}
    for robot, ref, rate in zip(c["robot"], c["reference"], c["rate_hz"], strict=True):
        seen[(str(robot), str(ref), int(rate))] = None
    return list(seen)


def _rmse(
    table: StudyTable, robot: str, ref: str, rate: int, ctrl: str, key: str = "rmse"
) -> FloatArray:
    c = table.columns
    pick = (
        (c["robot"] == robot)
        & (c["reference"] == ref)
        & (c["rate_hz"] == rate)
        & (c["controller"] == ctrl)
    )
    return np.asarray(c[key][pick], dtype=float)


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
    c = table.columns
    n = int(c["seed"].max()) + 1
    counts = {
        ctrl: int(np.count_nonzero(c["controller"] == ctrl)) // len(_cells(table))
        for ctrl in controllers
    }
    fewer = [f"{ctrl} on {m}" for ctrl, m in counts.items() if m < n]
    meta = table.metadata
    lines = [
        "# Every controller on MuJoCo robots",
        "",
        f"Steady RMSE of the true position (second half of the run), mm: mean and "
        f"95 % interval over {n} robots (initial offsets, friction x[0.8, 1.2], "
        "payload x[0.7, 1.3])"
        + (f" ({', '.join(fewer)}: the first of them)" if fewer else "")
        + "; the controller fed the true pose. 'k/n stopped': "
        "k robots the plant stopped (tipped over, left the floor).",
    ]
    followers = [f for f in FOLLOWERS if f in controllers]
    if followers:
        lines += [
            "",
            f"{' and '.join(followers)} are Nav2's path followers: they follow the "
            "reference's path over the run at its mean speed, with no clock, so "
            "their RMSE against the timed reference counts their pace as much as "
            "their tracking; the second table (distance to the path) is the one "
            "that judges them."
            + (
                f" MPPI samples {meta['mppi_batch']} sequences per robot and call "
                "(Nav2's TurtleBot configuration: 2000)."
                if "MPPI" in followers and "mppi_batch" in meta
                else ""
            ),
        ]
    lines += [
        "",
        "| robot | reference | rate | " + " | ".join(controllers) + " |",
        "|---|---|---|" + "---|" * len(controllers),
    ]
    cells = _cells(table)
    for robot, ref, rate in cells:
        row = [_mm(_rmse(table, robot, ref, rate, ctrl)) for ctrl in controllers]
        lines.append(f"| {robot} | {ref} | {rate} Hz | " + " | ".join(row) + " |")
    if "cross_track" in c:
        lines += [
            "",
            "## Distance to the path",
            "",
            "Steady RMS cross-track error of the true position to the reference's "
            "path over the run (second half), mm: mean and 95 % interval, as above.",
            "",
            "| robot | reference | rate | " + " | ".join(controllers) + " |",
            "|---|---|---|" + "---|" * len(controllers),
        ]
        for robot, ref, rate in cells:
            row = [
                _mm(_rmse(table, robot, ref, rate, ctrl, "cross_track"))
                for ctrl in controllers
            ]
            lines.append(f"| {robot} | {ref} | {rate} Hz | " + " | ".join(row) + " |")
    lines += ["", "## Does the compensator help on a plant it was not built for?", ""]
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
