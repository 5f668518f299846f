"""``tsfmpc study paths``: every controller on the paths a small robot drives.

Six paths (a straight line, a 1 m square with corners, a 0.6 m U-turn, a
figure-eight, a limacon, and a path driven backwards), each built by
:func:`~tsfmpc.feasible_path` for the TurtleBot3 Burger's limits (0.5 m/s^2,
10 % headroom), so that each starts and ends at rest; two control rates (20
and 50 Hz, the input held between samples, 10 integration steps per sample);
four conditions (nominal; 20 % actuator mismatch, the four pairs ``k_v,
k_omega`` in {0.8, 1.2}, five robots each; the TurtleBot3's actuator limits;
pose noise of 1 cm, 1 cm, 0.01 rad); 20 seeds, each a robot of one batched
simulation starting at rest near the path (uniform errors up to 2 cm behind,
5 cm across, 0.1 rad; the reference ahead), the same 20 for every
controller.

Per robot: the position RMSE after 5 s (time-indexed, the error to the
reference's pose at the same time), the worst cross-track error after 5 s
(distance to the path, whatever the timing), whether it drove the wrong way
(against the path's direction, faster than 1 mm/s) in the first second, and
per cell the fraction of commands the limits changed. The summary gives each
cell's mean with its 95 % Student-t interval over the seeds.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._typing import FloatArray
from ..controllers import TSFMPC, Kanayama, LookaheadTaylorMPC, TaylorMPC
from ..montecarlo import StudyTable, mean_interval, poses_from_errors
from ..paths import PathReference, feasible_path
from ..protocols import Controller, ReferencePoint, ReferenceSample
from ..simulation import TURTLEBOT3_BURGER, PlantMismatch, SimulationResult, simulate
from ._report import Rows, Runs, quiet, write_report

__all__ = [
    "CONDITIONS",
    "CONTROLLERS",
    "RATES",
    "CellMetrics",
    "DrivenBackwards",
    "cross_track",
    "path_summary",
    "path_table",
    "paths",
    "run_cell",
    "wins",
    "write_path_report",
]

#: Prediction time [s] of the Taylor-series designs (the issue's first script).
H = 0.2
#: Control rates [Hz].
RATES = (20.0, 50.0)
#: The conditions, in table order.
CONDITIONS = ("nominal", "mismatch", "limits", "noise")
#: The four 20 % mismatch pairs ``(k_v, k_omega)``; robot ``i`` gets pair ``i % 4``.
MISMATCH_PAIRS = ((0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2))
#: Standard deviation of the pose noise (m, m, rad).
NOISE = (0.01, 0.01, 0.01)
#: Bounds of the uniform initial error (robot frame: along, across, heading);
#: along the path's travel the robot is behind (the reference is ahead), so a
#: robot that drives against the travel in the first second drives the wrong way.
START = (0.02, 0.05, 0.1)
#: Metrics are taken from this time on [s].
T_SETTLE = 5.0

#: The controllers by label, each built for a control period.
CONTROLLERS: dict[str, Callable[[float], Controller]] = {
    "TSFMPC look-ahead": lambda ts: TSFMPC(h=H, lookahead=0.2, period=ts),
    "LookaheadTaylorMPC": lambda ts: LookaheadTaylorMPC(h=H, period=ts),
    "TSFMPC (paper)": lambda ts: TSFMPC(h=H, period=ts),
    "TaylorMPC (paper)": lambda ts: TaylorMPC(h=H, period=ts),
    "Kanayama": lambda ts: Kanayama(period=ts),
}


@dataclass(frozen=True)
class CellMetrics:
    """The metrics of one cell, per robot (``(N,)`` arrays) and per cell.

    Parameters
    ----------
    rmse : ndarray, shape (N,)
        Position RMSE after :data:`T_SETTLE`, m (``inf`` if it failed).
    worst_cross_track : ndarray, shape (N,)
        Largest distance to the path after :data:`T_SETTLE`, m.
    wrong_way : ndarray of bool, shape (N,)
        Drove against the path's direction in the first second.
    failed : ndarray of bool, shape (N,)
        Diverged (stopped by the simulator).
    saturated : float
        Fraction of the cell's commands the limits changed.
    """

    rmse: FloatArray
    worst_cross_track: FloatArray
    wrong_way: npt.NDArray[np.bool_]
    failed: npt.NDArray[np.bool_]
    saturated: float


@dataclass(frozen=True)
class DrivenBackwards:
    """A reference driven backwards: the same path, the robot facing against it.

    ``q = (x, y, theta + pi)``, ``v = -v``, ``omega = omega``: a robot backing
    along the path of `reference` (reversing out of a bay).

    Parameters
    ----------
    reference : PathReference
        The path driven forwards.
    """

    reference: PathReference

    @property
    def t_max(self) -> float:
        """The end of the path, s."""
        return self.reference.t_max

    def __call__(self, t: npt.ArrayLike, /) -> ReferenceSample:
        """Evaluate the reference at time(s) `t`."""
        s = self.reference(t)
        q = s.q.copy()
        q[..., 2] = q[..., 2] + math.pi
        return ReferenceSample.trusted(s.t, q, -s.v, s.omega)

    def evaluate_one(self, t: float, /) -> ReferencePoint:
        """Return the reference at time `t` (s) as floats."""
        p = self.reference.evaluate_one(t)
        return ReferencePoint(p.x, p.y, p.theta + math.pi, -p.v, p.omega)


def paths() -> dict[str, PathReference | DrivenBackwards]:
    """Return the six paths by name (``feasible_path``, TurtleBot3 Burger).

    Returns
    -------
    dict of str to reference
        ``straight line`` (2 m), ``square`` (1 m, waypoints every 10 cm, the
        issue's first script), ``U-turn`` (1 m out, a half circle of 0.6 m
        diameter, 1 m back), ``figure-eight`` (the paper's curve at a quarter
        of its size), ``limacon`` (the paper's at a twentieth), ``reversing``
        (0.6 m straight and a quarter circle of 0.5 m radius, backwards).
    """
    s = np.linspace(0.0, 1.0, 11)
    one = np.ones(10)
    square = np.concatenate(
        [
            np.c_[s, 0 * s],
            np.c_[one, s[1:]],
            np.c_[1 - s[1:], one],
            np.c_[0 * one, 1 - s[1:]],
        ]
    )
    arc = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 13)
    leg = np.linspace(-1.0, 0.0, 11)
    u_turn = np.concatenate(
        [
            np.c_[leg[:-1], np.full(10, -0.3)],
            np.c_[0.3 * np.cos(arc), 0.3 * np.sin(arc)],
            np.c_[leg[::-1][1:], np.full(10, 0.3)],
        ]
    )
    w = np.linspace(0.0, 2.0 * np.pi, 73)
    eight = np.c_[0.75 * np.sin(w), 0.75 * np.sin(2.0 * w)]
    c = np.linspace(0.0, 2.0 * np.pi, 73)
    radius = 1.0 + 0.75 * np.cos(c)  # the paper's 20 m and 15 m, / 20
    limacon = np.c_[radius * np.cos(c) - 1.75, radius * np.sin(c)]
    quarter = np.linspace(0.0, 0.5 * np.pi, 9)
    back = np.concatenate(
        [
            np.c_[np.linspace(0.0, 0.6, 7)[:-1], np.zeros(6)],
            np.c_[0.6 + 0.5 * np.sin(quarter), 0.5 - 0.5 * np.cos(quarter)],
        ]
    )

    def build(points: FloatArray) -> PathReference:
        return feasible_path(points, TURTLEBOT3_BURGER, accel_max=0.5)

    return {
        "straight line": build(np.c_[np.linspace(0.0, 2.0, 21), np.zeros(21)]),
        "square": build(square),
        "U-turn": build(u_turn),
        "figure-eight": build(eight),
        "limacon": build(limacon),
        "reversing": DrivenBackwards(build(back)),
    }


def cross_track(positions: FloatArray, path: FloatArray) -> FloatArray:
    """Return the distance from each position to a dense polyline.

    The nearest vertex (a k-d tree), then the nearest point of its two
    segments: exact wherever the nearest point of the polyline lies on a
    segment next to the nearest vertex, which holds for a smooth path
    sampled finely against its radius of curvature.

    Parameters
    ----------
    positions : ndarray, shape (..., 2)
        Points ``(x, y)`` in m (non-finite rows give NaN).
    path : ndarray, shape (m, 2)
        The polyline's vertices, m >= 2.

    Returns
    -------
    ndarray, shape (...)
        The distance to the polyline, m.
    """
    from scipy.spatial import cKDTree

    flat = positions.reshape(-1, 2)
    ok = np.isfinite(flat).all(-1)
    out = np.full(flat.shape[0], np.nan)
    p = flat[ok]
    _, j = cKDTree(path).query(p)
    best = np.full(p.shape[0], np.inf)
    for lo in (j - 1, j):  # the segments before and after the nearest vertex
        lo = np.clip(lo, 0, len(path) - 2)
        a, d = path[lo], path[lo + 1] - path[lo]
        s = ((p - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300)
        gap = p - (a + np.clip(s, 0.0, 1.0)[:, None] * d)
        best = np.minimum(best, np.hypot(gap[:, 0], gap[:, 1]))
    out[ok] = best
    return np.asarray(out.reshape(positions.shape[:-1]), dtype=np.float64)


def initial_poses(
    reference: Callable[[float], ReferenceSample], n: int, seed: int
) -> FloatArray:
    """Return `n` seeded poses near the reference's start (uniform, :data:`START`).

    Parameters
    ----------
    reference : callable
        The reference.
    n : int
        Robots.
    seed : int
        Seed of the draw.

    Returns
    -------
    ndarray, shape (n, 3)
        The poses.
    """
    rng = np.random.default_rng(seed)
    e = rng.uniform(-1.0, 1.0, (n, 3)) * START
    # behind the reference's start along its travel (ahead of a robot's nose
    # when the path is driven backwards)
    e[:, 0] = np.abs(e[:, 0]) * (1.0 if float(reference(1.0).v) >= 0.0 else -1.0)
    return poses_from_errors(reference(0.0).q, e)


def run_cell(
    controller: Controller,
    reference: PathReference | DrivenBackwards,
    q0: FloatArray,
    *,
    rate: float,
    condition: str,
    seed: int,
    runs: Runs | None = None,
) -> tuple[SimulationResult, CellMetrics]:
    """Run one cell (a batch of robots) and return its result and metrics.

    Parameters
    ----------
    controller : Controller
        Designed for the period ``1 / rate``.
    reference : PathReference or DrivenBackwards
        The path.
    q0 : ndarray, shape (N, 3)
        The robots' initial poses.
    rate : float
        Control rate in Hz.
    condition : str
        One of :data:`CONDITIONS`.
    seed : int
        Seed of the pose noise (robot ``i``: ``seed + i``).
    runs : Runs, optional
        Keeps the run until the study's report, so that an interrupted study
        resumes it (default: run it).

    Returns
    -------
    tuple of SimulationResult and CellMetrics
        The record (once per control sample) and its metrics.
    """
    if condition not in CONDITIONS:
        raise ValueError(f"`condition` must be one of {CONDITIONS}, got {condition!r}")
    ts = 1.0 / rate
    n = q0.shape[0]
    pairs = np.array([MISMATCH_PAIRS[i % 4] for i in range(n)])
    plant = PlantMismatch(pairs[:, 0], pairs[:, 1]) if condition == "mismatch" else None
    noisy = condition == "noise"
    t_final = math.floor((reference.t_max - ts) / ts) * ts
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # what they say is measured
        res = (simulate if runs is None else runs.simulate)(
            controller,
            reference,
            q0,
            t_final=t_final,
            dt=ts / 10,
            control_period=ts,
            plant=plant,
            limits=TURTLEBOT3_BURGER if condition == "limits" else None,
            measurement_noise=NOISE if noisy else 0.0,
            rng=[seed + i for i in range(n)] if noisy else None,
            record_every=10,
            ignore_errors=True,
        )
    late = res.t >= T_SETTLE - 1e-9
    dist = np.hypot(res.e[late, :, 0], res.e[late, :, 1])
    # the path every ~1 mm (a 2 m straight: 2,001 points)
    m = max(2001, int(reference.t_max * 0.22 / 1e-3))
    path = reference(np.linspace(0.0, reference.t_max, m)).q[:, :2]
    track = cross_track(res.q[late, :, :2], path)
    first = res.t[:-1] < 1.0
    direction = np.sign(res.v_ref[:-1][first])[:, None]
    wrong = np.asarray((res.u[first, :, 0] * direction < -1e-3).any(0), dtype=bool)
    failed = np.zeros(n, dtype=bool)
    failed[res.failed_robots] = True
    with np.errstate(invalid="ignore"):
        rmse = np.sqrt(np.mean(dist**2, 0))
        worst = track.max(0)
    rmse[failed] = np.inf
    worst[failed] = np.inf
    return res, CellMetrics(rmse, worst, wrong, failed, res.saturated_fraction)


def path_table(
    out: Path,
    *,
    n: int = 20,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Run every controller on every path, rate and condition (module docstring).

    Parameters
    ----------
    out : Path
        Folder for ``paths.csv``, ``.json``, ``.md`` and ``.png``.
    n : int, optional
        Robots (seeds) per cell, at least 2.
    seed : int, optional
        Seed of the initial poses (the same for every controller) and noise.
    quick : bool, optional
        A smoke run: 3 robots, the 20 Hz rate and the square and reversing
        paths only.
    executor : concurrent.futures.Executor, optional
        Unused: each cell is one batched simulation.
    progress : callable, optional
        Called with a message per cell.

    Returns
    -------
    StudyTable
        One row per robot: ``path``, ``rate``, ``condition``, ``controller``,
        ``robot``, ``rmse``, ``worst_cross_track`` (m), ``wrong_way``,
        ``failed``, ``saturated``.
    """
    n = 3 if quick else n
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f"`n` must be an int >= 2, got {n!r}")
    out.mkdir(parents=True, exist_ok=True)
    runs = Runs(out, "paths")  # an interrupted study resumes its finished runs
    say = progress or quiet
    references = paths()
    if quick:
        references = {k: references[k] for k in ("square", "reversing")}
    rates = RATES[:1] if quick else RATES
    rows = Rows(
        "path",
        "rate",
        "condition",
        "controller",
        "robot",
        "rmse",
        "worst_cross_track",
        "wrong_way",
        "failed",
        "saturated",
    )
    for k, (name, reference) in enumerate(references.items()):
        q0 = initial_poses(reference, n, seed + 1000 * k)
        for rate in rates:
            for condition in CONDITIONS:
                for label, build in CONTROLLERS.items():
                    say(f"paths: {name}, {rate:g} Hz, {condition}, {label}")
                    _, m = run_cell(
                        build(1.0 / rate),
                        reference,
                        q0,
                        rate=rate,
                        condition=condition,
                        seed=seed + 1000 * k,
                        runs=runs,
                    )
                    for i in range(n):
                        rows.add(
                            path=name,
                            rate=rate,
                            condition=condition,
                            controller=label,
                            robot=i,
                            rmse=float(m.rmse[i]),
                            worst_cross_track=float(m.worst_cross_track[i]),
                            wrong_way=float(m.wrong_way[i]),
                            failed=float(m.failed[i]),
                            saturated=m.saturated,
                        )
    metadata = {
        "study": "paths",
        "quick": quick,
        "n": n,
        "seed": seed,
        "h": H,
        "t_settle": T_SETTLE,
        "noise": list(NOISE),
        "start": list(START),
        "mismatch_pairs": [list(p) for p in MISMATCH_PAIRS],
    }
    table = rows.table(metadata)
    write_path_report(out, table)
    return table


def write_path_report(out: Path, table: StudyTable) -> None:
    """Write the study's files from its table (without simulating again).

    ``tsfmpc study paths`` calls it; so can a script that redraws the report
    from ``paths.csv`` (:meth:`~tsfmpc.montecarlo.StudyTable.from_csv`).

    Parameters
    ----------
    out : Path
        The output folder (existing).
    table : StudyTable
        The table of :func:`path_table`.
    """
    from ..plotting.path_table import plot_path_table  # matplotlib only to draw

    summary = path_summary(table)
    n = int(table.metadata.get("n", 0))
    write_report(out, "paths", table, _markdown(summary, n), plot_path_table(summary))


def path_summary(table: StudyTable) -> StudyTable:
    """Return one row per cell: means with their 95 % intervals over robots.

    Parameters
    ----------
    table : StudyTable
        The table of :func:`path_table`.

    Returns
    -------
    StudyTable
        Columns ``path``, ``rate``, ``condition``, ``controller``; ``rmse``,
        ``rmse_low``, ``rmse_high``; the same for ``worst_cross_track``;
        ``wrong_way`` and ``failed`` (fractions of robots); ``saturated``.
    """
    cols = table.columns
    keys = ("path", "rate", "condition", "controller")
    cells: dict[tuple[Any, ...], list[int]] = {}
    for i, key in enumerate(zip(*(cols[k] for k in keys), strict=True)):
        cells.setdefault(key, []).append(i)
    rows = Rows(
        *keys,
        "rmse",
        "rmse_low",
        "rmse_high",
        "worst_cross_track",
        "worst_low",
        "worst_high",
        "wrong_way",
        "failed",
        "saturated",
    )
    for key, index in cells.items():
        r = mean_interval(cols["rmse"][index])
        w = mean_interval(cols["worst_cross_track"][index])
        rows.add(
            **dict(zip(keys, key, strict=True)),
            rmse=r[0],
            rmse_low=r[1],
            rmse_high=r[2],
            worst_cross_track=w[0],
            worst_low=w[1],
            worst_high=w[2],
            wrong_way=float(np.mean(cols["wrong_way"][index])),
            failed=float(np.mean(cols["failed"][index])),
            saturated=float(cols["saturated"][index][0]),
        )
    return rows.table(table.metadata)


def wins(summary: StudyTable) -> dict[str, int]:
    """Count, per controller, the cells where its mean RMSE is the lowest.

    Parameters
    ----------
    summary : StudyTable
        The summary of :func:`path_summary`.

    Returns
    -------
    dict of str to int
        Cells won, by controller (ties to the first in table order).
    """
    cols = summary.columns
    best: dict[tuple[Any, ...], tuple[float, str]] = {}
    for path, rate, cond, ctrl, rmse in zip(
        cols["path"],
        cols["rate"],
        cols["condition"],
        cols["controller"],
        cols["rmse"],
        strict=True,
    ):
        key = (path, rate, cond)
        if key not in best or rmse < best[key][0]:
            best[key] = (float(rmse), str(ctrl))
    counts = dict.fromkeys(dict.fromkeys(str(c) for c in cols["controller"]), 0)
    for _, ctrl in best.values():
        counts[ctrl] += 1
    return counts


def _keys(cols: dict[str, Any]) -> tuple[Any, Any, Any]:
    return cols["path"], cols["rate"], cols["condition"]


def _cell(mean: float, low: float, high: float) -> str:
    if not math.isfinite(mean):
        return "diverged"
    return f"{mean:.2g} [{max(low, 0.0):.2g}, {high:.2g}]"


def _markdown(summary: StudyTable, n: int) -> list[str]:
    cols = summary.columns
    controllers = list(dict.fromkeys(str(c) for c in cols["controller"]))
    lines = [
        f"Position RMSE after {T_SETTLE:g} s in m, mean [95 % interval] over "
        f"{n} robots (seeds) per cell; `tsfmpc study paths` "
        "(src/tsfmpc/studies/path_table.py describes the set-up).",
        "",
        "Cells won (lowest mean RMSE): "
        + ", ".join(f"{c} {k}" for c, k in wins(summary).items())
        + f" of {len(set(zip(*_keys(cols), strict=True)))}.",
    ]
    for condition in dict.fromkeys(str(c) for c in cols["condition"]):
        lines += [
            "",
            f"### {condition}",
            "",
            "| path | rate [Hz] | " + " | ".join(controllers) + " |",
            "|---|---|" + "---|" * len(controllers),
        ]
        keys = dict.fromkeys(
            (str(p), float(r))
            for p, r, c in zip(
                cols["path"], cols["rate"], cols["condition"], strict=True
            )
            if c == condition
        )
        for path, rate in keys:
            cells = []
            for ctrl in controllers:
                (i,) = np.flatnonzero(
                    (cols["path"] == path)
                    & (cols["rate"] == rate)
                    & (cols["condition"] == condition)
                    & (cols["controller"] == ctrl)
                )
                text = _cell(cols["rmse"][i], cols["rmse_low"][i], cols["rmse_high"][i])
                if cols["wrong_way"][i] > 0 and condition != "noise":
                    text += f" (wrong way {cols['wrong_way'][i]:.0%})"
                if cols["saturated"][i] > 0:
                    text += f" (sat. {cols['saturated'][i]:.1%})"
                cells.append(text)
            lines.append(f"| {path} | {rate:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "(wrong way N %: that share of the robots drove against the path's "
        "direction, faster than 1 mm/s, in the first second, though the "
        "reference started ahead of them; not shown under noise, where every "
        "feedback law does it. sat.: the share of commands the TurtleBot3's "
        "limits changed.)",
    ]
    lines += [
        "",
        f"Worst cross-track error after {T_SETTLE:g} s in m (distance to the path), "
        "mean [95 % interval]:",
        "",
        "| path | rate [Hz] | condition | " + " | ".join(controllers) + " |",
        "|---|---|---|" + "---|" * len(controllers),
    ]
    keys3 = dict.fromkeys(
        (str(p), float(r), str(c))
        for p, r, c in zip(cols["path"], cols["rate"], cols["condition"], strict=True)
    )
    for path, rate, condition in keys3:
        cells = []
        for ctrl in controllers:
            (i,) = np.flatnonzero(
                (cols["path"] == path)
                & (cols["rate"] == rate)
                & (cols["condition"] == condition)
                & (cols["controller"] == ctrl)
            )
            cells.append(
                _cell(
                    cols["worst_cross_track"][i],
                    cols["worst_low"][i],
                    cols["worst_high"][i],
                )
            )
        lines.append(f"| {path} | {rate:g} | {condition} | " + " | ".join(cells) + " |")
    return lines
