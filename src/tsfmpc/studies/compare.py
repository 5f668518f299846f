"""``tsfmpc study compare``: every controller on the same scenarios, over seeds.

References x control rates x conditions x controllers, each cell one batched
:func:`~tsfmpc.simulate` run of ``n`` robots (seeds): robot ``i`` starts at a
random offset of its own (std 0.1 m, 0.1 m, 0.1 rad; the same offsets for every
cell, so controllers are compared on the same starts) and draws its own
pose-noise stream. The plant is integrated at 1 ms whatever the control rate.
Every controller is tuned by one rule (docs/comparison.md): its linearized
longitudinal and heading errors decay at 10/s (``h = 0.1`` s, Kanayama's
``k_x = 10``, the LQR's ``Q = 100 I, R = I``), and the NMPC minimizes the
LQR's own cost. Nav2's path followers, Regulated Pure Pursuit and MPPI,
follow the path the reference drives over the run (its geometry, no clock),
their top speed the reference's peak speed (MPPI's turn rate too, at least
Nav2's 1.9 rad/s); MPPI (Nav2's default batch of
1000, ``use_path_orientations`` as in ``tsfmpc study nav2``) runs at 20 Hz,
Nav2's default rate. Everyone is judged by the clock and on the path. Per
robot: the steady position RMSE and peak error over the second half of the
run, the steady RMS distance there to the path the reference drives
(:func:`~tsfmpc.metrics.path_distance`), the feedback effort
(RMS of ``u - u_ref`` there) and the fraction of commands a limit changed;
per cell: the compute time of every controller call (per robot: a batched
call's time divided by the robots; the NMPC solves robot by robot), its
median and 99th percentile, and the NMPC's fallbacks and solves slower than
the period.
"""

from __future__ import annotations

import hashlib
import json
import time
import warnings
from collections.abc import Callable
from concurrent.futures import Executor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_file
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
from ..metrics import path_distance
from ..montecarlo import StudyTable, mean_interval
from ..polyline import polyline_from_reference
from ..protocols import Capabilities, ReferenceSample, capabilities_of, stable_period_of
from ..references import (
    ReferenceTrajectory,
    circle,
    figure_eight,
    from_curve,
    from_waypoints,
    limacon,
    line,
)
from ..simulation import ActuatorLimits, PlantMismatch, simulate
from ._report import H, feed_forward_peaks, quiet, write_report

__all__ = [
    "CONDITIONS",
    "CONTROLLERS",
    "RATES",
    "REFERENCES",
    "cell_summary",
    "compare",
    "write_compare_report",
]

#: Integration step of the plant [s], whatever the control rate.
PLANT_DT = 1e-3


def _lissajous() -> ReferenceTrajectory:
    # a 2:3 Lissajous curve: not one of the shapes any gain was chosen on
    def position(t: Any) -> Any:
        t = np.asarray(t, dtype=np.float64)
        return np.stack((2.0 * np.sin(0.5 * t), 1.5 * np.sin(0.75 * t + 0.5)), -1)

    return from_curve(position, name="lissajous")


def _u_turn() -> ReferenceTrajectory:
    # out 5 m, a U-turn of radius ~1 m, back: a waypoint path at 1 m/s
    points = [(0, 0), (3, 0), (5, 0), (6, 1), (5, 2), (3, 2), (0, 2)]
    return from_waypoints(np.array(points, dtype=float), speed=1.0)


#: The references, by the name the table uses.
REFERENCES: dict[str, Callable[[], ReferenceTrajectory]] = {
    "figure-eight": figure_eight,
    "limacon": limacon,
    "circle": lambda: circle(radius=2.0, speed=1.0),
    "line": lambda: line(speed=1.0),
    "u-turn": _u_turn,
    "lissajous": _lissajous,
}

#: Control rates [Hz].
RATES = (1000, 100, 50, 20)

#: The conditions: the keyword arguments of :func:`~tsfmpc.simulate` they set.
CONDITIONS = ("nominal", "noise", "mismatch", "limits", "delay")

#: The rates the NMPC runs at: one solve takes ~1-3 ms (IPOPT, horizon 10),
#: which a 1 ms (1 kHz) period cannot hold and a 10 ms one (100 Hz) holds with
#: no margin on a loaded machine; it is not run at those rates.
NMPC_RATES = (50, 20)

#: The rates MPPI runs at: Nav2's default ``controller_frequency``. One call
#: of 1000 samples costs ~5 ms per robot (``benchmarks/bench_nav2.py``).
MPPI_RATES = (20,)

#: MPPI's samples per robot and call: Nav2's default ``batch_size``.
MPPI_BATCH = 1000

#: The path followers: they read the path in ``reset``, not a timed reference.
FOLLOWERS = ("RPP", "MPPI")


class DrivenPath:
    """A reference with an end: the path it drives over ``[0, t_end]``.

    Parameters
    ----------
    inner : callable
        The reference.
    t_end : float
        The path's end in s (the run's duration).

    Attributes
    ----------
    t_max : float
        The path's end, as :func:`~tsfmpc.polyline.polyline_from_reference`
        reads it.
    """

    def __init__(self, inner: Any, t_end: float) -> None:
        self.inner = inner
        self.t_max = float(t_end)

    def __call__(self, t: Any, /) -> ReferenceSample:
        """Return the inner reference at time(s) `t`."""
        sample: ReferenceSample = self.inner(t)
        return sample


@dataclass(frozen=True)
class Cell:
    """One cell of the grid: a reference, a rate, a condition, a controller."""

    reference: str
    rate: int
    condition: str
    controller: str


def _limits(reference: ReferenceTrajectory, t_final: float) -> ActuatorLimits:
    # the reference's peaks with 25 % headroom, as a TurtleBot3 Burger (0.22 m/s,
    # 2.84 rad/s) driven near its top speed: the bounds act in the transient
    v_peak, w_peak = feed_forward_peaks(reference, t_final)
    return ActuatorLimits(v_max=1.25 * v_peak, omega_max=1.25 * w_peak)


def _controller(
    name: str,
    period: float,
    reference: ReferenceTrajectory,
    limits: Any,
    speed: float = 1.0,
    turn_rate: float = 1.9,
    seed: int = 0,
    batch: int = MPPI_BATCH,
) -> Any:
    builders: dict[str, Callable[[], Any]] = {
        "TaylorMPC": lambda: TaylorMPC(h=H),
        "TaylorMPC(period)": lambda: TaylorMPC(h=H, period=period),
        "TS-FMPC": lambda: TSFMPC(h=H),
        "TS-FMPC(period)": lambda: TSFMPC(h=H, period=period),
        "Lookahead": lambda: LookaheadTaylorMPC(h=H),
        "Kanayama": Kanayama,
        "Kanayama(period)": lambda: Kanayama(period=period),
        "LQR": LQRTracker,
        "LQR(period)": lambda: LQRTracker(period=period),
        "NMPC": lambda: NMPC(
            period=period, horizon=10, reference=reference, limits=limits
        ),
        "RPP": lambda: RegulatedPurePursuit(period, max_linear_vel=speed),
        "MPPI": lambda: MPPI(
            period,
            batch_size=batch,
            vx_max=speed,
            wz_max=max(1.9, turn_rate),
            critics=Critics(path_align_orientations=True),
            rng=np.random.SeedSequence([seed, 2]),
        ),
    }
    return builders[name]()


#: The controllers, by the name the table uses.
CONTROLLERS = (
    "TaylorMPC",
    "TaylorMPC(period)",
    "TS-FMPC",
    "TS-FMPC(period)",
    "Lookahead",
    "Kanayama",
    "Kanayama(period)",
    "LQR",
    "LQR(period)",
    "NMPC",
    "RPP",
    "MPPI",
)


class Timed:
    """A controller whose every call is timed; it declares what the inner one does.

    Parameters
    ----------
    inner : callable
        Any controller ``u = inner(t, q, ref)``.

    Attributes
    ----------
    seconds : list of float
        The wall-clock time of every call, in s.
    """

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.seconds: list[float] = []

    def capabilities(self) -> Capabilities:
        """Return the inner controller's declaration."""
        return capabilities_of(self.inner)

    def largest_stable_period(self, reference: ReferenceSample) -> float | None:
        """Return the inner controller's stability bound on `reference`."""
        return stable_period_of(self.inner, reference)

    def __call__(self, t: float, q: Any, ref: ReferenceSample) -> FloatArray:
        """Return the inner controller's input, timing the call."""
        start = time.perf_counter()
        u: FloatArray = self.inner(t, q, ref)
        self.seconds.append(time.perf_counter() - start)
        return u


def _offsets(n: int, seed: int) -> FloatArray:
    """Return the robots' initial offsets: the same in every cell."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0]))
    return rng.normal(scale=0.1, size=(n, 3))


#: A cell's job: the cell, its robots, the seed, the run's length [s] and
#: MPPI's batch.
Job = tuple[Cell, int, int, float, int]


def _run_cell(job: Job) -> dict[str, Any]:
    """Run one cell (in a worker): one batched run of `n` robots."""
    cell, n, seed, t_final, batch = job
    ref = REFERENCES[cell.reference]()
    period = 1.0 / cell.rate
    limits = _limits(ref, t_final) if cell.condition == "limits" else None
    path = DrivenPath(ref, t_final)
    speed, turn_rate = feed_forward_peaks(ref, t_final)
    inner = _controller(
        cell.controller, period, ref, limits, speed, turn_rate, seed, batch
    )
    if cell.controller in FOLLOWERS:
        inner.reset(path)
    timed = Timed(inner)
    noise_seeds = np.random.SeedSequence([seed, 1]).spawn(n)
    by_condition: dict[str, dict[str, Any]] = {
        "noise": {"measurement_noise": 1e-3, "rng": noise_seeds},
        "mismatch": {"plant": PlantMismatch(0.8, 0.8)},
        "limits": {"limits": limits},
        "delay": {"measurement_delay": 1},
        "nominal": {},
    }
    kwargs = by_condition[cell.condition]
    q0 = ref(0.0).q + _offsets(n, seed)
    with warnings.catch_warnings():
        # what they warn about (saturation, a period above the bound, e_y left
        # on straights) is what the table measures
        warnings.simplefilter("ignore", UserWarning)
        res = simulate(
            timed,
            ref,
            q0,
            t_final=t_final,
            dt=PLANT_DT,
            control_period=period,
            record_every=10,
            ignore_errors=True,
            **kwargs,
        )
    late = res.t >= 0.5 * t_final
    e = res.e[late]
    distance = np.hypot(e[..., 0], e[..., 1])
    held = late[:-1]  # u[k] is held over [t_k, t_k+1)
    u_ref = np.stack((res.v_ref[:-1], res.omega_ref[:-1]), -1)[held]
    du = res.u[held] - u_ref[:, None, :]
    if isinstance(inner, NMPC):  # solved robot by robot: one time per solve
        per_robot = call_seconds = inner.log.seconds
    else:  # one batched call for all robots: its share per robot
        call_seconds = np.asarray(timed.seconds)
        per_robot = call_seconds / n
    saturated = res.metadata["saturated_fraction_per_robot"]
    ok = np.asarray(res.success)
    # judged on the path too: the distance to the path the reference drives
    # (the nearest point of the whole path: these robots start 0.1 m off and
    # some leave it, where a search along the path loses its place)
    path_dist = np.full(n, np.inf)
    if ok.any():
        d = path_distance(res.q[late][:, ok], polyline_from_reference(path))
        path_dist[ok] = np.sqrt(np.mean(d**2, axis=0))
    return {
        "cell": cell,
        "rmse": np.where(ok, np.sqrt(np.mean(distance**2, axis=0)), np.inf),
        "peak": np.where(ok, distance.max(axis=0), np.inf),
        "path_distance": path_dist,
        "effort": np.where(ok, np.sqrt(np.mean((du**2).sum(-1), axis=0)), np.inf),
        "saturated": np.zeros(n) if saturated is None else np.asarray(saturated),
        "converged": ok,
        "compute_median_us": float(np.median(per_robot) * 1e6),
        "compute_p99_us": float(np.percentile(per_robot, 99) * 1e6),
        "fallback_fraction": (
            inner.log.fallbacks / max(len(inner.log), 1)
            if isinstance(inner, NMPC)
            else 0.0
        ),
        # calls (the NMPC: solves) slower than the period they must fit in
        "late_fraction": float(
            np.mean(per_robot * (1 if isinstance(inner, NMPC) else n) > period)
        ),
    }


def _grid(quick: bool) -> list[Cell]:
    refs = ("figure-eight", "line") if quick else tuple(REFERENCES)
    rates = (50, 20) if quick else RATES
    conditions = ("nominal", "noise") if quick else CONDITIONS
    cells = [
        Cell(r, rate, c, ctrl)
        for r in refs
        for rate in rates
        for c in conditions
        for ctrl in CONTROLLERS
        if (ctrl != "NMPC" or rate in NMPC_RATES)
        and (ctrl != "MPPI" or rate in MPPI_RATES)
    ]
    # the longest first (MPPI's, the NMPC's, then the fastest rates): the pool
    # stays busy
    return sorted(
        cells, key=lambda c: (c.controller != "MPPI", c.controller != "NMPC", -c.rate)
    )


def compare(
    out: Path,
    *,
    n: int = 20,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Compare every controller on the same references, rates and conditions.

    The grid: references :data:`REFERENCES` x rates :data:`RATES` (the NMPC at
    :data:`NMPC_RATES` only) x conditions :data:`CONDITIONS` (nominal; 1e-3
    pose noise; 20 % actuator mismatch ``k_v = k_omega = 0.8``; actuator
    limits at 1.25x the reference's peak speed and turn rate; a one-sample
    measurement delay) x :data:`CONTROLLERS`, each cell `n` seeded robots over
    8 s (``quick``: figure-eight and line, 50 and 20 Hz, nominal and noise, 3
    robots, 4 s). Writes ``compare.csv`` (one row per robot and cell),
    ``compare_summary.csv`` (per cell: mean and 95 % t-interval over the
    seeds), ``compare.md`` and ``compare.png``.

    Parameters
    ----------
    out : Path
        Output folder.
    n : int, optional
        Robots (seeds) per cell, at least 2.
    seed : int, optional
        Seed of the initial offsets and of the noise.
    quick : bool, optional
        A smoke run of the grid's corners.
    executor : concurrent.futures.Executor, optional
        Runs the cells (one task per cell); None: in this process.
    progress : callable, optional
        Called with a message per finished cell.

    Returns
    -------
    StudyTable
        One row per robot and cell: ``reference``, ``rate_hz``, ``condition``,
        ``controller``, ``seed`` (the robot), ``rmse``, ``peak``, ``effort``,
        ``saturated``, ``converged``, and the cell's ``compute_median_us``,
        ``compute_p99_us``, ``fallback_fraction``, ``late_fraction``.
    """
    out.mkdir(parents=True, exist_ok=True)
    say = progress or quiet
    n = 3 if quick else n
    if n < 2:
        raise ValueError(f"`n` must be at least 2 (an interval needs two), got {n}")
    t_final = 4.0 if quick else 8.0
    cells = _grid(quick)
    # finished cells are kept until the report: an interrupted study resumes them
    partial = out / ".compare.partial"
    partial.mkdir(exist_ok=True)
    batch = 32 if quick else MPPI_BATCH  # the quick run's: a smoke test
    jobs: list[Job] = [(cell, n, seed, t_final, batch) for cell in cells]
    started = time.perf_counter()
    results: dict[Cell, dict[str, Any]] = {}
    todo = []
    for job in jobs:
        kept = _load_cell(partial, job)
        if kept is None:
            todo.append(job)
        else:
            results[job[0]] = kept
    if results:
        say(f"compare: {len(results)} cells done before, kept")
    done = len(results)

    def finished(job: Job, result: dict[str, Any]) -> None:
        nonlocal done
        _save_cell(partial, job, result)
        results[job[0]] = result
        done += 1
        say(f"compare: {done}/{len(jobs)} cells")

    if executor is None:
        for job in todo:
            finished(job, _run_cell(job))
    else:
        futures = {executor.submit(_run_cell, job): job for job in todo}
        for future in as_completed(futures):
            finished(futures[future], future.result())
    metadata = {
        "study": "compare",
        "n": n,
        "seed": seed,
        "quick": quick,
        "t_final": t_final,
        "steady_window": [0.5 * t_final, t_final],
        "plant_dt": PLANT_DT,
        "h": H,
        "initial_offset_std": [0.1, 0.1, 0.1],
        "nmpc": {"horizon": 10, "rates_hz": list(NMPC_RATES), "preview": True},
        "mppi": {
            "batch_size": batch,
            "rates_hz": list(MPPI_RATES),
            "path_align_orientations": True,
        },
        "followers": "RPP and MPPI: top speed (MPPI: turn rate, at least 1.9 "
        "rad/s) the reference's peak",
        "wall_time_s": round(time.perf_counter() - started, 1),
        "interval": "Student-t 95 % interval of the mean over the seeds",
    }
    table = _table([results[c] for c in _grid_order(cells)], metadata)
    write_compare_report(out, table)
    return table


def write_compare_report(out: Path, table: StudyTable) -> None:
    """Write the comparison's summary, Markdown and figure beside its table.

    ``compare.csv`` (with ``compare.json``), ``compare_summary.csv``,
    ``compare.md`` and ``compare.png``, the manifest last. A report can be
    redrawn from a saved table: ``write_compare_report(out,
    StudyTable.from_csv(out / "compare.csv"))``.

    Parameters
    ----------
    out : Path
        The output folder.
    table : StudyTable
        A table of :func:`compare`.
    """
    summary = cell_summary(table)
    summary.to_csv(out / "compare_summary.csv")
    from ..plotting.compare import plot_compare  # matplotlib only to draw

    markdown = _markdown(summary) + _compensator(table)
    write_report(out, "compare", table, markdown, plot_compare(summary))


#: The per-robot columns of a cell's result, then its per-cell ones.
ROBOT_COLUMNS = ("rmse", "peak", "path_distance", "effort", "saturated", "converged")
CELL_COLUMNS = (
    "compute_median_us",
    "compute_p99_us",
    "fallback_fraction",
    "late_fraction",
)


def _table(results: list[dict[str, Any]], metadata: dict[str, Any]) -> StudyTable:
    """One row per robot and cell, in the cells' order."""
    keys = ("reference", "rate_hz", "condition", "controller", "seed")
    columns: dict[str, list[Any]] = {
        name: [] for name in (*keys, *ROBOT_COLUMNS, *CELL_COLUMNS)
    }
    for r in results:
        cell = r["cell"]
        n = len(r["rmse"])
        columns["reference"] += [cell.reference] * n
        columns["rate_hz"] += [cell.rate] * n
        columns["condition"] += [cell.condition] * n
        columns["controller"] += [cell.controller] * n
        columns["seed"] += list(range(n))
        for key in ROBOT_COLUMNS:
            columns[key] += np.asarray(r[key]).tolist()
        for key in CELL_COLUMNS:
            columns[key] += [float(r[key])] * n
    return StudyTable({k: np.asarray(v) for k, v in columns.items()}, metadata)


def _cell_file(partial: Path, job: Job) -> Path:
    cell, n, seed, t_final, batch = job
    key = json.dumps([__version__, asdict(cell), n, seed, t_final, batch])
    return partial / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz"


def _save_cell(partial: Path, job: Job, result: dict[str, Any]) -> None:
    arrays: dict[str, Any] = {
        k: np.asarray(result[k]) for k in (*ROBOT_COLUMNS, *CELL_COLUMNS)
    }
    with atomic_file(_cell_file(partial, job)) as f:
        np.savez(f, **arrays)


def _load_cell(partial: Path, job: Job) -> dict[str, Any] | None:
    try:
        with np.load(_cell_file(partial, job), allow_pickle=False) as data:
            result: dict[str, Any] = {k: data[k] for k in data.files}
    except (OSError, ValueError):
        return None  # not run yet, or not whole
    if set(result) != {*ROBOT_COLUMNS, *CELL_COLUMNS}:
        return None
    return {**result, "cell": job[0]}


def _grid_order(cells: list[Cell]) -> list[Cell]:
    """Return the cells in reading order: reference, rate, condition, controller."""
    refs, conds = list(REFERENCES), list(CONDITIONS)
    return sorted(
        cells,
        key=lambda c: (
            refs.index(c.reference),
            -c.rate,
            conds.index(c.condition),
            CONTROLLERS.index(c.controller),
        ),
    )


#: The metrics :func:`cell_summary` gives a mean and an interval.
METRICS = ("rmse", "peak", "path_distance", "effort", "saturated")


def cell_summary(table: StudyTable) -> StudyTable:
    """Return one row per cell: each metric's mean and 95 % interval over seeds.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`compare`.

    Returns
    -------
    StudyTable
        Columns ``reference``, ``rate_hz``, ``condition``, ``controller``,
        ``n``, ``diverged`` and, per metric of :data:`METRICS`, ``METRIC``,
        ``METRIC_low`` and ``METRIC_high`` (Student-t interval of the mean;
        all ``inf`` when a robot diverged), then the cell's compute and NMPC
        columns.
    """
    keys = ("reference", "rate_hz", "condition", "controller")
    groups = list(
        zip(*(table[k].tolist() for k in keys), strict=True)
    )  # one tuple per row
    columns: dict[str, list[Any]] = {k: [] for k in keys}
    columns.update({"n": [], "diverged": []})
    for m in METRICS:
        columns.update({m: [], f"{m}_low": [], f"{m}_high": []})
    cell_columns = (
        "compute_median_us",
        "compute_p99_us",
        "fallback_fraction",
        "late_fraction",
    )
    columns.update({k: [] for k in cell_columns})
    for group in dict.fromkeys(groups):
        rows = np.array([g == group for g in groups])
        for k, v in zip(keys, group, strict=True):
            columns[k].append(v)
        columns["n"].append(int(rows.sum()))
        columns["diverged"].append(int((~table["converged"][rows]).sum()))
        for m in METRICS:
            mean, low, high = mean_interval(table[m][rows])
            columns[m].append(mean)
            columns[f"{m}_low"].append(low)
            columns[f"{m}_high"].append(high)
        first = int(np.flatnonzero(rows)[0])
        for k in cell_columns:
            columns[k].append(table[k][first].item())
    return StudyTable(
        {k: np.asarray(v) for k, v in columns.items()},
        {**table.metadata, "summary_of": "compare.csv"},
    )


def _fmt(mean: float, low: float, high: float) -> str:
    if not np.isfinite(mean):
        return "diverged"
    # the raw t-interval, even below 0: a negative lower bound flags a cell
    # whose seeds disagree (some converge, some do not), not a small error
    return f"{mean:.2e} [{low:.2e}, {high:.2e}]"


def _markdown(summary: StudyTable) -> list[str]:
    meta = summary.metadata
    t_final = meta["t_final"]
    lines = [
        f"Comparison: {meta['n']} seeds per cell (initial offset std 0.1 m, 0.1 m, "
        f"0.1 rad, and the noise stream), plant at {PLANT_DT * 1e3:g} ms, "
        f"{t_final:g} s runs, metrics over t >= {0.5 * t_final:g} s; mean and "
        f"{meta['interval']} (a lower bound below 0 marks a cell whose seeds "
        "disagree: read its mean with care). Wall time "
        f"{meta['wall_time_s']} s.",
        "",
    ]
    has = set(summary["condition"].tolist())
    for rate in sorted(set(summary["rate_hz"].tolist()) & set(NMPC_RATES), key=int):
        for condition in [c for c in ("nominal", "noise") if c in has]:
            lines += [
                f"### figure-eight, {rate} Hz, {condition}",
                "",
                "| controller | steady RMSE [m] | peak [m] | steady RMS distance to "
                "the path [m] | compute median / p99 [us per robot] | NMPC fallbacks |",
                "|---|---|---|---|---|---|",
            ]
            for i in _rows(summary, "figure-eight", rate, condition):
                ctrl = summary["controller"][i]
                fallbacks = (
                    f"{summary['fallback_fraction'][i]:.1%}" if ctrl == "NMPC" else ""
                )
                lines.append(
                    f"| {ctrl} "
                    + "".join(
                        f"| {_fmt(*(summary[k][i] for k in _triple(m)))} "
                        for m in ("rmse", "peak", "path_distance")
                    )
                    + f"| {summary['compute_median_us'][i]:.3g} / "
                    f"{summary['compute_p99_us'][i]:.3g} | {fallbacks} |"
                )
            lines.append("")
    lines += _ranking(summary, "rmse", "steady RMSE")
    lines += [""] + _ranking(
        summary, "path_distance", "steady RMS distance to the path"
    )
    return lines


def _triple(metric: str) -> tuple[str, str, str]:
    return metric, f"{metric}_low", f"{metric}_high"


def _rows(summary: StudyTable, reference: str, rate: int, condition: str) -> list[int]:
    mask = (
        (summary["reference"] == reference)
        & (summary["rate_hz"] == rate)
        & (summary["condition"] == condition)
    )
    return [int(i) for i in np.flatnonzero(mask)]


def _ranking(summary: StudyTable, metric: str, title: str) -> list[str]:
    """Per rate and controller: in how many cells its mean `metric` is lowest."""
    lines = [
        f"### Lowest mean {title}: cells won per rate (over references and conditions)",
        "",
        "| rate [Hz] | " + " | ".join(CONTROLLERS) + " | cells |",
        "|---|" + "---|" * (len(CONTROLLERS) + 1),
    ]
    for rate in sorted(set(summary["rate_hz"].tolist()), key=lambda r: -r):
        wins = dict.fromkeys(CONTROLLERS, 0)
        cells = 0
        for reference in dict.fromkeys(summary["reference"].tolist()):
            for condition in dict.fromkeys(summary["condition"].tolist()):
                idx = _rows(summary, reference, rate, condition)
                if not idx:
                    continue
                cells += 1
                best = min(idx, key=lambda i: summary[metric][i])
                wins[str(summary["controller"][best])] += 1
        lines.append(
            f"| {rate} | "
            + " | ".join(str(wins[c]) for c in CONTROLLERS)
            + f" | {cells} |"
        )
    return lines


def _compensator(table: StudyTable) -> list[str]:
    """Under 20 % mismatch: TaylorMPC's RMSE over TS-FMPC's, seed by seed."""
    mismatch = table["condition"] == "mismatch"
    if not mismatch.any():
        return []
    rates = sorted(set(table["rate_hz"][mismatch].tolist()), key=lambda r: -r)
    lines = [
        "",
        "### The compensator under 20 % actuator mismatch (k_v = k_omega = 0.8)",
        "",
        "TaylorMPC's steady RMSE over TS-FMPC's with the same seed, mean and 95 % "
        "interval; without / with `period=`.",
        "",
        "| reference | " + " | ".join(f"{r} Hz" for r in rates) + " |",
        "|---|" + "---|" * len(rates),
    ]

    def rmse(ref: str, rate: int, ctrl: str) -> FloatArray:
        m = (
            mismatch
            & (table["reference"] == ref)
            & (table["rate_hz"] == rate)
            & (table["controller"] == ctrl)
        )
        values: FloatArray = table["rmse"][m]
        return values

    for ref in dict.fromkeys(table["reference"][mismatch].tolist()):
        cells = []
        for rate in rates:
            pair = []
            for plain, fuzzy in (
                ("TaylorMPC", "TS-FMPC"),
                ("TaylorMPC(period)", "TS-FMPC(period)"),
            ):
                a, b = rmse(ref, rate, plain), rmse(ref, rate, fuzzy)
                if not (np.isfinite(a).all() and np.isfinite(b).all()):
                    pair.append("diverged")
                    continue
                mean, low, high = mean_interval(a / b)
                pair.append(f"{mean:.3g} [{low:.3g}, {high:.3g}]")
            cells.append(" / ".join(pair))
        lines.append(f"| {ref} | " + " | ".join(cells) + " |")
    return lines
