"""``tsfmpc study nav2``: Nav2's path followers and the trackers, judged on the path.

The scenarios Nav2's users report trouble with, each a path planned within a
TurtleBot3 Burger's limits (:func:`~tsfmpc.paths.feasible_path`, 10 %
headroom: at most 0.198 m/s, 2.56 rad/s), from rest to rest:

* ``u-turn``: out 1 m, a U-turn of 0.6 m diameter, back;
* ``corner-60`` and ``corner-30``: two 2 m legs meeting at an acute corner of
  60 and 30 degrees (the robot turns by 120 and 150 degrees);
* ``straight-offset``: 3 m straight, the robots starting 0.3 m to its left;
* ``slalom``: three half-waves of 0.3 m amplitude over 3 m;
* ``figure-eight``: one lap of a 1.6 m by 0.8 m lemniscate at TurtleBot speed.

Controllers: the trajectory trackers TS-FMPC (as derived, with ``period=``,
and the library's recommended ``TSFMPC(lookahead=0.2, period=...)``, the fuzzy
compensator on the look-ahead point's outputs), the look-ahead Taylor law and
Kanayama (``period=``) track the path's timed reference; Regulated Pure
Pursuit and MPPI (Nav2's defaults, their top speed 0.2 m/s, MPPI's ``wz_max``
1.9 rad/s, its batch Nav2's default 1000, its path-align critic's offset
scaled to that speed, :data:`PATH_ALIGN_OFFSET`, with Nav2's
``use_path_orientations``) follow its geometry,
each with its own goal checker (0.25 m, 0.25 rad). Rates 20 Hz (Nav2's
default ``controller_frequency``) and 50 Hz; conditions nominal, pose noise
(1 cm, 1 cm, 0.01 rad, white, per sample), the Burger's limits on every
command, and ``physics``: the MuJoCo TurtleBot3 Burger of
:mod:`tsfmpc.physics` (mass, motors, slip, its driver's clamps; the
controllers fed its true pose, the plant stepped at the control period).
Each cell is one batched run of ``n`` robots (seeds): robot ``i``
starts at its own small offset (std 2 cm, 2 cm, 0.02 rad; the same in every
cell, plus the scenario's own offset) and draws its own noise and, for MPPI,
its own sampling stream. The runs last the reference's duration plus 10 %
and 6 s, so that the followers, who slow down on the approach, can arrive.

Per robot (:func:`~tsfmpc.metrics.path_metrics` against the planned path):
worst and RMS cross-track error over the run, the worst over the second half
of the path (the error left after the start), the RMS heading error to the
tangent, the time to complete, success (within :data:`SUCCESS_TOLERANCE` of
the goal by the end), the RMS linear and angular jerk of the commands, and
per cell the compute time per robot and call.

MPPI runs with Nav2's default ``batch_size = MPPI_BATCH = 1000`` samples
(its TurtleBot configuration: 2000) in every cell, on the same ``n`` robots
as the other controllers; one of its calls costs about 650 TS-FMPC calls
(``benchmarks/bench_nav2.py``), so its cells take most of the grid's time.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._typing import FloatArray
from ..controllers import (
    MPPI,
    TSFMPC,
    Kanayama,
    LookaheadTaylorMPC,
    RegulatedPurePursuit,
)
from ..controllers.mppi import Critics
from ..metrics import path_errors, path_metrics
from ..montecarlo import StudyTable, mean_interval
from ..paths import PathReference, feasible_path
from ..polyline import polyline_from_reference
from ..protocols import ReferenceSample
from ..simulation import TURTLEBOT3_BURGER, simulate
from ._report import H, quiet, write_report
from .compare import Timed

__all__ = [
    "CONDITIONS",
    "CONTROLLERS",
    "MPPI_BATCH",
    "RATES",
    "SCENARIOS",
    "HeldAtEnd",
    "nav2",
    "nav2_summary",
]

#: Integration step of the plant [s] (a divisor of both control periods).
PLANT_DT = 0.01

#: MPPI's samples per robot and call in this study: Nav2's default
#: ``batch_size`` (its TurtleBot configuration: 2000).
MPPI_BATCH = 1000

#: The followers' top speed [m/s]: the paths' cruise speed, below the Burger's.
SPEED = 0.2

#: MPPI's path-align critic waits until the rollouts reach this many plan
#: points beyond the robot: Nav2's 20 (1 m) is set for its 0.5 m/s, and at
#: 0.2 m/s the 2.8 s horizon reaches 0.56 m (11 points), so that the critic
#: would never act and MPPI cut every turn (0.32 m inside the U-turn with
#: 1000 samples, ``benchmarks/bench_nav2_mppi.py``). Scaled with the speed:
#: 20 x 0.2 / 0.5 = 8.
PATH_ALIGN_OFFSET = 8

#: The path-align critic counts the heading error to the plan's tangent
#: (Nav2's ``use_path_orientations``, for plans the robot can drive exactly,
#: as these are). Without it, at the offset above, MPPI stops short of an
#: acute corner already turned toward the next leg: standing there costs the
#: critic nothing, every motion that does not retrace the corner costs more
#: (with 1000 samples none of 4 robots reached the goal of either acute
#: corner, with 50 a quarter of them at 60 degrees; with the heading counted,
#: all of them: ``benchmarks/bench_nav2_mppi.py``).
PATH_ALIGN_ORIENTATIONS = True

#: Distance to the goal that counts as arrived in the table [m]: the goal
#: checker's 0.25 m, plus 5 noise std, so that a follower stopped by its
#: measured pose at 0.25 m is not a failure for a centimetre of noise.
SUCCESS_TOLERANCE = 0.3

#: The paths' acceleration bound [m/s^2].
ACCEL = 0.5

#: Control rates [Hz].
RATES = (20, 50)

#: The conditions.
CONDITIONS = ("nominal", "noise", "limits", "physics")

#: Pose noise of the ``noise`` condition: std of x, y (m) and theta (rad).
NOISE = (0.01, 0.01, 0.01)

#: Std of the robots' own start offsets (m, m, rad).
START_STD = (0.02, 0.02, 0.02)

#: The controllers, by the name the table uses.
CONTROLLERS = (
    "TS-FMPC",
    "TS-FMPC(period)",
    "TS-FMPC look-ahead(period)",
    "Lookahead",
    "Kanayama(period)",
    "RPP",
    "MPPI",
)


class HeldAtEnd:
    """A reference held at its end pose, at rest, after ``t_max``.

    Parameters
    ----------
    inner : PathReference
        A reference that ends at rest (``v = 0`` at ``t_max``).

    Attributes
    ----------
    t_max : float
        The inner reference's end: its path ends there.
    """

    def __init__(self, inner: PathReference) -> None:
        self.inner = inner
        self.t_max = inner.t_max

    def __call__(self, t: Any, /) -> ReferenceSample:
        """Return the reference at time(s) `t`, the end pose after ``t_max``."""
        tt = np.asarray(t, dtype=np.float64)
        sample = self.inner(np.minimum(tt, self.t_max))
        after = tt > self.t_max
        if not np.any(after):
            return sample
        return ReferenceSample.trusted(
            tt,
            sample.q,
            np.where(after, 0.0, sample.v),
            np.where(after, 0.0, sample.omega),
        )


def _path(points: Any) -> PathReference:
    return feasible_path(
        np.asarray(points, dtype=np.float64), TURTLEBOT3_BURGER, accel_max=ACCEL
    )


def _leg(a: Any, b: Any, step: float = 0.25) -> FloatArray:
    """Points from `a` to `b` (without `b`) every `step` or less: a straight leg."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    k = max(math.ceil(np.hypot(*(b - a)) / step), 1)
    points: FloatArray = a + (b - a) * (np.arange(k) / k)[:, None]
    return points


def _u_turn() -> PathReference:
    r = 0.3
    arc = np.linspace(-np.pi / 2, np.pi / 2, 9)
    turn = np.stack((1.0 + r * np.cos(arc), r + r * np.sin(arc)), -1)
    out = _leg([0.0, 0.0], [1.0, 0.0])
    back = _leg([1.0, 2 * r], [0.0, 2 * r])[1:]
    return _path(np.concatenate((out, turn, back, [[0.0, 2 * r]])))


def _corner(angle_deg: float) -> PathReference:
    # legs of 2 m meeting at (2, 0) at an interior angle `angle_deg`: the
    # corner is more than MPPI's 1.4 m from the goal, so its path-follow
    # critic, not its goal critic, takes it
    turn = math.radians(180.0 - angle_deg)
    end = np.array([2.0 + 2.0 * math.cos(turn), 2.0 * math.sin(turn)])
    return _path(np.concatenate((_leg([0, 0], [2, 0]), _leg([2, 0], end), [end])))


def _straight() -> PathReference:
    return _path(np.concatenate((_leg([0, 0], [3, 0], 0.5), [[3.0, 0.0]])))


def _slalom() -> PathReference:
    x = np.linspace(0.0, 3.0, 31)
    return _path(np.stack((x, 0.3 * np.sin(np.pi * x)), -1))


def _figure_eight() -> PathReference:
    # a lemniscate of Gerono, 1.6 m by 0.8 m, one lap from its crossing
    s = np.linspace(0.0, 2.0 * np.pi, 41)
    return _path(np.stack((0.8 * np.sin(s), 0.8 * np.sin(s) * np.cos(s)), -1))


@dataclass(frozen=True)
class Scenario:
    """A scenario: its path and the offset every robot starts at."""

    build: Callable[[], PathReference]
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


#: The scenarios, by the name the table uses.
SCENARIOS: dict[str, Scenario] = {
    "u-turn": Scenario(_u_turn),
    "corner-60": Scenario(lambda: _corner(60.0)),
    "corner-30": Scenario(lambda: _corner(30.0)),
    "straight-offset": Scenario(_straight, (0.0, 0.3, 0.0)),
    "slalom": Scenario(_slalom),
    "figure-eight": Scenario(_figure_eight),
}


@dataclass(frozen=True)
class Cell:
    """One cell: a scenario, a rate, a condition, a controller."""

    scenario: str
    rate: int
    condition: str
    controller: str


def _controller(name: str, period: float, seed: int, batch: int) -> Any:
    builders: dict[str, Callable[[], Any]] = {
        "TS-FMPC": lambda: TSFMPC(h=H),
        "TS-FMPC(period)": lambda: TSFMPC(h=H, period=period),
        "TS-FMPC look-ahead(period)": lambda: TSFMPC(h=H, lookahead=0.2, period=period),
        "Lookahead": lambda: LookaheadTaylorMPC(h=H),
        "Kanayama(period)": lambda: Kanayama(period=period),
        "RPP": lambda: RegulatedPurePursuit(period, max_linear_vel=SPEED),
        "MPPI": lambda: MPPI(
            period,
            batch_size=batch,
            vx_max=SPEED,
            critics=Critics(
                path_align_offset=PATH_ALIGN_OFFSET,
                path_align_orientations=PATH_ALIGN_ORIENTATIONS,
            ),
            rng=np.random.SeedSequence([seed, 2]),
        ),
    }
    return builders[name]()


def t_final_of(reference: PathReference) -> float:
    """Return a run's duration: the reference's plus 10 % and 6 s, whole seconds.

    Parameters
    ----------
    reference : PathReference
        The scenario's reference.

    Returns
    -------
    float
        Duration in s.
    """
    return float(math.ceil(1.1 * reference.t_max + 6.0))


def _run_cell(job: tuple[Cell, int, int, int]) -> dict[str, Any]:
    """Run one cell (in a worker): one batched run of `n` robots."""
    cell, n, seed, batch = job
    scenario = SCENARIOS[cell.scenario]
    ref = scenario.build()
    held = HeldAtEnd(ref)
    period = 1.0 / cell.rate
    inner = _controller(cell.controller, period, seed, batch)
    if hasattr(inner, "reset"):
        inner.reset(held)
    timed = Timed(inner)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0]))
    q0 = ref(0.0).q + np.asarray(scenario.offset) + rng.normal(size=(n, 3)) * START_STD
    by_condition: dict[str, dict[str, Any]] = {
        "nominal": {},
        "noise": {
            "measurement_noise": NOISE,
            "rng": np.random.SeedSequence([seed, 1]).spawn(n),
        },
        "limits": {"limits": TURTLEBOT3_BURGER},
    }
    dt, steps = PLANT_DT, round(period / PLANT_DT)
    if cell.condition == "physics":
        from ..physics import TURTLEBOT3, PhysicsPlant  # the mujoco extra

        # one thread: the study's workers already share the cores
        by_condition["physics"] = {"plant": PhysicsPlant(TURTLEBOT3, threads=1)}
        dt, steps = period, 1  # the base driver integrates at the control rate
    kwargs = by_condition[cell.condition]
    t_final = t_final_of(ref)
    with warnings.catch_warnings():
        # saturation and e_y on straights are what the table measures
        warnings.simplefilter("ignore", UserWarning)
        res = simulate(
            timed,
            held,
            q0,
            t_final=t_final,
            dt=dt,
            control_period=period,
            record_every=steps,
            ignore_errors=True,
            **kwargs,
        )
    path = polyline_from_reference(ref)
    metrics = path_metrics(res, path, goal_tolerance=SUCCESS_TOLERANCE)
    late = np.full(n, np.nan)
    ok = np.asarray(res.success, dtype=bool) & np.isfinite(res.q).all(axis=(0, 2))
    if ok.any():
        err = path_errors(res.q[:, ok], path)
        second_half = err.s >= 0.5 * path.length
        late[ok] = np.where(second_half, np.abs(err.cross_track), 0.0).max(axis=0)
    per_robot = np.asarray(timed.seconds) / n
    first = int(np.flatnonzero(ok)[0]) if ok.any() else 0
    return {
        "cell": cell,
        "max_cross_track": metrics.max_cross_track,
        "rms_cross_track": metrics.rms_cross_track,
        "late_max_cross_track": late,
        "rms_heading": metrics.rms_heading,
        "time_to_complete": metrics.time_to_complete,
        "success": metrics.success,
        "rms_linear_jerk": metrics.rms_linear_jerk,
        "rms_angular_jerk": metrics.rms_angular_jerk,
        "compute_median_us": float(np.median(per_robot) * 1e6),
        "compute_p99_us": float(np.percentile(per_robot, 99) * 1e6),
        "trace": res.q[:, first, :2].copy(),
    }


#: The per-robot columns of a cell's result, then its per-cell ones.
ROBOT_COLUMNS = (
    "max_cross_track",
    "rms_cross_track",
    "late_max_cross_track",
    "rms_heading",
    "time_to_complete",
    "success",
    "rms_linear_jerk",
    "rms_angular_jerk",
)
CELL_COLUMNS = ("compute_median_us", "compute_p99_us")


def _grid(quick: bool) -> list[Cell]:
    scenarios = ("u-turn", "straight-offset") if quick else tuple(SCENARIOS)
    rates = (20,) if quick else RATES
    conditions = ("nominal", "physics") if quick else CONDITIONS
    cells = [
        Cell(s, r, c, ctrl)
        for s in scenarios
        for r in rates
        for c in conditions
        for ctrl in CONTROLLERS
        if not (quick and c == "physics" and s != "u-turn")
    ]
    durations = {s: t_final_of(SCENARIOS[s].build()) for s in scenarios}

    def cost(c: Cell) -> float:  # seconds, roughly: MPPI's calls, then MuJoCo
        per_call = 5e-3 if c.controller == "MPPI" else 2e-5
        physics = 0.012 if c.condition == "physics" else 0.0
        return durations[c.scenario] * (c.rate * per_call + physics)

    # the longest first: the pool stays busy to the end
    return sorted(cells, key=lambda c: -cost(c))


def nav2(
    out: Path,
    *,
    n: int = 20,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Compare Nav2's path followers with the trackers on Nav2's hard paths.

    The grid: :data:`SCENARIOS` x :data:`RATES` x :data:`CONDITIONS` x
    :data:`CONTROLLERS`, each cell `n` seeded robots
    (``quick``: the U-turn and the straight at 20 Hz, nominal, and the U-turn
    on the physics Burger, 3 robots, MPPI with 32 samples; the physics
    condition needs the ``mujoco`` extra). Writes
    ``nav2.csv`` (one row per robot and cell), ``nav2_summary.csv`` (per
    cell: mean and 95 % t-interval over the seeds), ``nav2.md`` and
    ``nav2.png``.

    Parameters
    ----------
    out : Path
        Output folder.
    n : int, optional
        Robots (seeds) per cell, at least 2.
    seed : int, optional
        Seed of the start offsets, the noise and MPPI's sampling.
    quick : bool, optional
        A smoke run of the grid's corner.
    executor : concurrent.futures.Executor, optional
        Runs the cells (one task per cell); None: in this process.
    progress : callable, optional
        Called with a message per finished cell.

    Returns
    -------
    StudyTable
        One row per robot and cell: ``scenario``, ``rate_hz``, ``condition``,
        ``controller``, ``seed`` (the robot), the per-robot metrics of the
        module's description and the cell's ``compute_median_us``,
        ``compute_p99_us``.
    """
    out.mkdir(parents=True, exist_ok=True)
    say = progress or quiet
    n = 3 if quick else n
    if n < 2:
        raise ValueError(f"`n` must be at least 2 (an interval needs two), got {n}")
    batch = 32 if quick else MPPI_BATCH
    cells = _grid(quick)
    jobs = [(cell, n, seed, batch) for cell in cells]
    started = time.perf_counter()
    results: dict[Cell, dict[str, Any]] = {}
    if executor is None:
        for job in jobs:
            results[job[0]] = _run_cell(job)
            say(f"nav2: {len(results)}/{len(jobs)} cells")
    else:
        futures = {executor.submit(_run_cell, job): job for job in jobs}
        for future in as_completed(futures):
            results[futures[future][0]] = future.result()
            say(f"nav2: {len(results)}/{len(jobs)} cells")
    metadata = {
        "study": "nav2",
        "n": n,
        "seed": seed,
        "quick": quick,
        "plant_dt": PLANT_DT,
        "h": H,
        "speed": SPEED,
        "mppi_batch": batch,
        "mppi_path_align_orientations": PATH_ALIGN_ORIENTATIONS,
        "physics": "MuJoCo TurtleBot3 Burger (tsfmpc.physics.TURTLEBOT3), true pose",
        "success_tolerance": SUCCESS_TOLERANCE,
        "mppi_path_align_offset": PATH_ALIGN_OFFSET,
        "noise_std": list(NOISE),
        "start_offset_std": list(START_STD),
        "t_final": {s: t_final_of(SCENARIOS[s].build()) for s in _scenarios(cells)},
        "wall_time_s": round(time.perf_counter() - started, 1),
        "interval": "Student-t 95 % interval of the mean over the seeds",
    }
    ordered = sorted(cells, key=_order)
    table = _table([results[c] for c in ordered], metadata)
    summary = nav2_summary(table)
    summary.to_csv(out / "nav2_summary.csv")
    from ..plotting.nav2 import plot_nav2  # matplotlib only to draw

    traces = {
        (c.scenario, c.controller): results[c]["trace"]
        for c in cells
        if c.rate == min(RATES) and c.condition == "nominal"
    }
    paths = {
        s: polyline_from_reference(SCENARIOS[s].build()).points
        for s in _scenarios(cells)
    }
    write_report(
        out, "nav2", table, _markdown(summary), plot_nav2(summary, paths, traces)
    )
    return table


def _scenarios(cells: list[Cell]) -> list[str]:
    return list(dict.fromkeys(c.scenario for c in sorted(cells, key=_order)))


def _order(c: Cell) -> tuple[int, int, int, int]:
    return (
        list(SCENARIOS).index(c.scenario),
        RATES.index(c.rate),
        CONDITIONS.index(c.condition),
        CONTROLLERS.index(c.controller),
    )


def _table(results: list[dict[str, Any]], metadata: dict[str, Any]) -> StudyTable:
    keys = ("scenario", "rate_hz", "condition", "controller", "seed")
    columns: dict[str, list[Any]] = {
        k: [] for k in (*keys, *ROBOT_COLUMNS, *CELL_COLUMNS)
    }
    for r in results:
        cell = r["cell"]
        n = len(r["success"])
        columns["scenario"] += [cell.scenario] * n
        columns["rate_hz"] += [cell.rate] * n
        columns["condition"] += [cell.condition] * n
        columns["controller"] += [cell.controller] * n
        columns["seed"] += list(range(n))
        for key in ROBOT_COLUMNS:
            columns[key] += np.asarray(r[key]).tolist()
        for key in CELL_COLUMNS:
            columns[key] += [float(r[key])] * n
    return StudyTable({k: np.asarray(v) for k, v in columns.items()}, metadata)


#: The metrics :func:`nav2_summary` gives a mean and an interval.
METRICS = (
    "max_cross_track",
    "rms_cross_track",
    "late_max_cross_track",
    "rms_heading",
    "time_to_complete",
    "rms_angular_jerk",
)


def nav2_summary(table: StudyTable) -> StudyTable:
    """Return one row per cell: each metric's mean and 95 % interval over seeds.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`nav2`.

    Returns
    -------
    StudyTable
        Columns ``scenario``, ``rate_hz``, ``condition``, ``controller``,
        ``n``, ``success`` (the fraction of robots) and, per metric of
        :data:`METRICS`, ``METRIC``, ``METRIC_low``, ``METRIC_high`` (over
        the robots that succeeded; NaN when none did), then the compute
        columns.
    """
    keys = ("scenario", "rate_hz", "condition", "controller")
    groups = list(zip(*(table[k].tolist() for k in keys), strict=True))
    columns: dict[str, list[Any]] = {k: [] for k in (*keys, "n", "success")}
    for m in METRICS:
        columns.update({m: [], f"{m}_low": [], f"{m}_high": []})
    columns.update({k: [] for k in CELL_COLUMNS})
    for group in dict.fromkeys(groups):
        rows = np.array([g == group for g in groups])
        for k, v in zip(keys, group, strict=True):
            columns[k].append(v)
        ok = rows & table["success"].astype(bool)
        columns["n"].append(int(rows.sum()))
        columns["success"].append(float(ok.sum() / rows.sum()))
        for m in METRICS:
            mean, low, high = (
                mean_interval(table[m][ok]) if ok.sum() >= 2 else (math.nan,) * 3
            )
            columns[m].append(mean)
            columns[f"{m}_low"].append(low)
            columns[f"{m}_high"].append(high)
        first = int(np.flatnonzero(rows)[0])
        for k in CELL_COLUMNS:
            columns[k].append(table[k][first].item())
    return StudyTable(
        {k: np.asarray(v) for k, v in columns.items()},
        {**table.metadata, "summary_of": "nav2.csv"},
    )


def _mm(summary: StudyTable, metric: str, i: int) -> str:
    mean, low, high = (
        summary[k][i] for k in (metric, f"{metric}_low", f"{metric}_high")
    )
    if not np.isfinite(mean):
        return "failed"
    text = f"{1e3 * mean:.0f} [{1e3 * low:.0f}, {1e3 * high:.0f}]"
    if summary["success"][i] < 1.0:
        text += f" ({summary['success'][i]:.0%} ok)"
    return text


def _markdown(summary: StudyTable) -> list[str]:
    meta = summary.metadata
    controllers = [c for c in CONTROLLERS if c in set(summary["controller"].tolist())]
    lines = [
        f"Nav2 scenarios: {meta['n']} seeds per cell "
        "(MPPI's too), MPPI with "
        f"{meta['mppi_batch']} samples per robot, followers at {meta['speed']} "
        "m/s; physics: the MuJoCo TurtleBot3 Burger fed its true pose; "
        "cross-track error "
        "to the planned path in mm, mean and 95 % Student-t interval over the "
        "seeds (a cell where a robot did not reach its goal says how many did; "
        f"its statistics are over those). Wall time {meta['wall_time_s']} s.",
        "",
    ]
    for condition in [c for c in CONDITIONS if c in set(summary["condition"].tolist())]:
        for metric, title in (
            ("max_cross_track", "worst cross-track error [mm]"),
            ("rms_cross_track", "RMS cross-track error [mm]"),
        ):
            lines += [
                f"### {condition}: {title}",
                "",
                "| scenario | rate [Hz] | " + " | ".join(controllers) + " |",
                "|---|---|" + "---|" * len(controllers),
            ]
            for scenario in dict.fromkeys(summary["scenario"].tolist()):
                for rate in sorted(set(summary["rate_hz"].tolist())):
                    cells = []
                    for ctrl in controllers:
                        i = _index(summary, scenario, rate, condition, ctrl)
                        cells.append(
                            "not run" if i is None else _mm(summary, metric, i)
                        )
                    lines.append(f"| {scenario} | {rate} | " + " | ".join(cells) + " |")
            lines.append("")
    lines += _extras(summary, controllers)
    return lines


def _extras(summary: StudyTable, controllers: list[str]) -> list[str]:
    lines = [
        "### nominal, 20 Hz: error left on the second half, time to complete, compute",
        "",
        "| scenario | controller | worst, 2nd half [mm] | time to complete [s] | "
        "RMS angular jerk [rad/s^3] | compute median / p99 [us per robot] |",
        "|---|---|---|---|---|---|",
    ]
    rate = min(set(summary["rate_hz"].tolist()))
    for scenario in dict.fromkeys(summary["scenario"].tolist()):
        for ctrl in controllers:
            i = _index(summary, scenario, rate, "nominal", ctrl)
            if i is None:
                continue
            lines.append(
                f"| {scenario} | {ctrl} | {_mm(summary, 'late_max_cross_track', i)} "
                f"| {summary['time_to_complete'][i]:.1f} "
                f"| {summary['rms_angular_jerk'][i]:.3g} "
                f"| {summary['compute_median_us'][i]:.3g} / "
                f"{summary['compute_p99_us'][i]:.3g} |"
            )
    return lines


def _index(
    summary: StudyTable, scenario: str, rate: int, condition: str, ctrl: str
) -> int | None:
    mask = (
        (summary["scenario"] == scenario)
        & (summary["rate_hz"] == rate)
        & (summary["condition"] == condition)
        & (summary["controller"] == ctrl)
    )
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None
