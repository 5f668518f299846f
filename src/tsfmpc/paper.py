"""Regenerate the paper's maneuvers: figures, RMSE table and a summary.

Called by ``tsfmpc reproduce``. The runs are made here and drawn by
:mod:`tsfmpc.plotting.paper`. Every number written comes from a simulation
run here; the metadata (library version, parameters, seed) goes beside it, in
``table1.json``, in every CSV row and in every PNG's text chunks. The RMSE
bounds the run must meet are declared here (`BOUNDS`) and checked at the end.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_file, save_figure, write_text
from ._outputs import StagedFolder
from ._version import __version__
from .controllers import TSFMPC, Kanayama, LQRTracker, TaylorMPC
from .metrics import summarize
from .montecarlo import mean_interval
from .protocols import Controller
from .references import ReferenceTrajectory, figure_eight, limacon
from .simulation import SimulationResult, simulate

__all__ = [
    "BOUNDS",
    "CONTROLLERS",
    "MANEUVERS",
    "Maneuver",
    "expected_files",
    "reproduce",
]

#: White noise on the measured pose (m, m, rad), per control sample: the paper
#: adds "white noise to the state variables" without a level; this one is ours.
NOISE_STD = (1e-3, 1e-3, 1e-3)
SEED = 2022
#: The other noise seeds of the intervals beside Table 1: SEED + 1 ... SEED + 20.
N_SEEDS = 20
RMSE_DEFINITION = (
    "RMSE of the true position error sqrt(e_x^2 + e_y^2) over every simulation "
    "step with t >= t_steady (maneuver 1: 10 s, maneuver 2: 50 s; halved with --quick)"
)


@dataclass(frozen=True)
class Maneuver:
    """One of the paper's maneuvers with its initial pose and time windows.

    Parameters
    ----------
    name : str
        ``maneuver1`` or ``maneuver2``, in the file names and titles.
    reference : callable
        Builds the reference trajectory.
    q0 : tuple of float
        The paper's initial pose ``(x, y, theta)``.
    t_final : float
        Horizon [s] of the full run (halved with ``quick``).
    t_steady : float
        Start [s] of the RMSE window, after the transient (halved with ``quick``).
    figures : tuple of int
        The paper's numbers of the positions, path and errors figures.
    """

    name: str
    reference: Callable[[], ReferenceTrajectory]
    q0: tuple[float, float, float]
    t_final: float
    t_steady: float  # RMSE window start: after the transient
    figures: tuple[int, int, int]


MANEUVERS = (
    Maneuver("maneuver1", figure_eight, (0.0, 2.0, math.pi / 4), 20.0, 10.0, (4, 5, 6)),
    Maneuver("maneuver2", limacon, (-20.0, -5.0, math.pi / 3), 80.0, 50.0, (8, 9, 10)),
)

PAPER_TABLE1 = {
    "maneuver1": {"proposed": 0.0011, "[25]": 0.0018, "[27]": 0.0025},
    "maneuver2": {"proposed": 0.0096, "[25]": 0.0108, "[27]": 0.0110},
}

#: The controllers of Table 1, by the name used in the tables; all at the same
#: ``h``-matched tuning (see ``docs/reproduction.md``).
CONTROLLERS: dict[str, Callable[[float], Controller]] = {
    "TaylorMPC": lambda h: TaylorMPC(h=h),
    "TS-FMPC": lambda h: TSFMPC(h=h),
    "Kanayama": lambda h: Kanayama(),
    "LQR": lambda h: LQRTracker(),
}

#: Upper bounds on the steady-state position RMSE [m] that a run must meet, per
#: mode, maneuver and controller: 1.5x the values measured with tsfmpc 0.1.0
#: (printed by ``tsfmpc reproduce``; see docs/reproduction.md), so that a change
#: making any controller 50 % worse fails ``test_reproduce``.
BOUNDS: dict[str, dict[str, dict[str, float]]] = {
    "full": {
        "maneuver1": {
            "TaylorMPC": 1.2e-3,  # measured 7.83e-4
            "TS-FMPC": 1.2e-3,  # 7.83e-4
            "Kanayama": 6.1e-4,  # 4.04e-4
            "LQR": 5.9e-4,  # 3.90e-4
        },
        "maneuver2": {
            "TaylorMPC": 4.0e-4,  # 2.63e-4
            "TS-FMPC": 4.2e-4,  # 2.80e-4
            "Kanayama": 1.6e-4,  # 1.02e-4
            "LQR": 1.6e-4,  # 1.04e-4
        },
    },
    "quick": {
        "maneuver1": {
            "TaylorMPC": 1.2e-2,  # 7.79e-3
            "TS-FMPC": 6.9e-3,  # 4.56e-3
            "Kanayama": 5.9e-3,  # 3.92e-3
            "LQR": 5.7e-3,  # 3.74e-3
        },
        "maneuver2": {
            "TaylorMPC": 2.8e-2,  # 1.83e-2: e_y still decaying after 40 s
            "TS-FMPC": 2.3e-3,  # 1.51e-3
            "Kanayama": 5.0e-4,  # 3.31e-4
            "LQR": 5.0e-4,  # 3.32e-4
        },
    },
}


def expected_files() -> list[str]:
    """Return the names of every file `reproduce` writes (tables, figures).

    The folder also holds ``manifest.json``, which lists these with their
    SHA-256.
    """
    names = [
        "summary.md",
        "table1.md",
        "table1.csv",
        "table1.json",
        "table1_seeds.md",
        "table1_seeds.csv",
        "fig11_initial_poses.md",
    ]
    for m in MANEUVERS:
        f_pos, f_path, f_err = m.figures
        names += [
            f"fig{f_pos}_{m.name}_positions.png",
            f"fig{f_path}_{m.name}_path.png",
            f"fig{f_err}_{m.name}_errors.png",
            f"extra_{m.name}_compensator_activity.png",
            f"extra_{m.name}_inputs.png",
        ]
    names += [
        "fig7_maneuver1_h_sweep.png",
        "extra_maneuver2_h_sweep.png",
        "fig11_maneuver2_initial_poses.png",
    ]
    return names


DEFAULT_H = 0.1
DEFAULT_DT = 1e-3


def reproduce(
    out: Path,
    *,
    quick: bool = False,
    h: float = DEFAULT_H,
    dt: float = DEFAULT_DT,
    progress: Callable[[str], None] | None = None,
    overwrite: bool = False,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Run the maneuvers, save figures and tables in `out`, return the summary.

    The folder is complete or recognisably not: the run writes into
    ``.OUT.partial`` beside it and moves that into place with a
    ``manifest.json`` (files, SHA-256, configuration, version) only when every
    output is written. Interrupted, it leaves `out` as it was; the same call
    again resumes where it stopped (finished maneuvers are not rerun). While
    it runs it holds the lock of `out` (:func:`tsfmpc._outputs.output_lock`):
    a second run into the same folder is refused with this one's pid and
    command.

    Parameters
    ----------
    out : Path
        Output folder (created; replaced when the run completes).
    quick : bool, optional
        Shorter runs (half the time) and a coarser step (10 ms), for smoke
        tests; checked against the quick `BOUNDS`.
    h : float, optional
        Prediction time in s of the Taylor-series controllers.
    dt : float, optional
        Integration and control step in s. With `h` or `dt` other than the
        defaults the run is 'custom' and no bounds apply.
    progress : callable, optional
        Called with a short message before each stage.
    overwrite : bool, optional
        Replace a complete folder made with another configuration (a folder
        that holds anything else is never replaced).
    executor : concurrent.futures.Executor, optional
        Runs the batches of other noise seeds (one task per maneuver and
        controller) while this process makes the seed-2022 runs and the
        figures; None: they run here, after them.

    Returns
    -------
    dict
        The table rows, the metadata, the bound checks and the intervals over
        :data:`N_SEEDS` other noise seeds written to ``table1.json``.
    """
    import matplotlib.pyplot as plt

    from .plotting import paper as figures

    report = progress or (lambda message: None)
    # every stage numbered, so that a progress bar knows how far the run is
    n_stages = len(MANEUVERS) * (len(CONTROLLERS) + 2) + 2
    stage = 0

    def say(message: str, stages: int = 1) -> None:
        nonlocal stage
        stage += stages
        report(f"[{stage}/{n_stages}] {message}")

    if quick:
        dt = 1e-2
    custom = h != DEFAULT_H or (dt != DEFAULT_DT and not quick)
    mode = "custom" if custom else ("quick" if quick else "full")
    metadata = {
        "version": __version__,
        "mode": mode,
        "h": h,
        "dt": dt,
        "control_period": dt,
        "measurement_noise_std": list(NOISE_STD),
        "seed": SEED,
        "rmse": RMSE_DEFINITION,
    }
    png_info = {
        "Software": f"tsfmpc {__version__}",
        "Description": json.dumps(metadata),
    }
    # what makes two runs the same: the metadata and the run lengths of --quick
    with StagedFolder(
        Path(out), {**metadata, "quick": quick}, overwrite=overwrite
    ) as staged:

        def save(fig: Any, name: str) -> str:
            save_figure(fig, staged.path(name), dpi=110, metadata=png_info)
            plt.close(fig)
            return name

        seeds_done = staged.finished("seeds")
        seed_jobs = [
            (k, label, h, dt, quick)
            for k in range(len(MANEUVERS))
            for label in CONTROLLERS
        ]
        pending = (
            [executor.submit(_seed_batch, job) for job in seed_jobs]
            if seeds_done is None and executor is not None
            else None
        )
        rows: list[dict[str, Any]] = []
        files: list[str] = []
        for m in MANEUVERS:
            done = staged.finished(m.name)
            if done is not None:  # resumed: this maneuver's outputs are intact
                say(f"{m.name}: done before, kept", len(CONTROLLERS) + 2)
                rows += done["rows"]
                files += done["files"]
                continue
            ref = m.reference()
            maneuver_rows: list[dict[str, Any]] = []
            first = len(files)
            t_final = m.t_final / (2 if quick else 1)
            t_steady = m.t_steady / (2 if quick else 1)
            results: dict[str, SimulationResult] = {}
            for label, build in CONTROLLERS.items():
                say(f"{m.name}: {label}")
                res = simulate(
                    build(h),
                    ref,
                    m.q0,
                    t_final=t_final,
                    dt=dt,
                    measurement_noise=NOISE_STD,
                    rng=SEED,
                )
                results[label] = res
                maneuver_rows.append(_row(m, label, res, t_steady, mode))
            say(f"{m.name}: figures")
            main = results["TS-FMPC"]
            f_pos, f_path, f_err = m.figures
            positions, path, errors = figures.plot_maneuver(
                m, main, h, t_steady=t_steady
            )
            inputs = figures.plot_maneuver_inputs(m, main, h, t_steady=t_steady)
            files += [
                save(positions, f"fig{f_pos}_{m.name}_positions.png"),
                save(path, f"fig{f_path}_{m.name}_path.png"),
                save(errors, f"fig{f_err}_{m.name}_errors.png"),
                save(inputs, f"extra_{m.name}_inputs.png"),
            ]
            files.append(
                save(figures.plot_activity(m, main, TSFMPC(h=h)), _activity(m))
            )
            say(f"{m.name}: h sweep")
            name = "fig7" if m.name == "maneuver1" else "extra"
            sweep = figures.plot_h_sweep(m, _h_sweep(m, ref, dt, t_final))
            files.append(save(sweep, f"{name}_{m.name}_h_sweep.png"))
            staged.record(
                m.name, files[first:], {"rows": maneuver_rows, "files": files[first:]}
            )
            rows += maneuver_rows
        fig11_files = ["fig11_maneuver2_initial_poses.png", "fig11_initial_poses.md"]
        excursions = staged.finished("fig11")
        if excursions is None:
            say("maneuver2: initial poses near and far (Fig. 11)")
            fig11, excursions = _initial_poses_figure(MANEUVERS[1], h, quick)
            save(fig11, fig11_files[0])
            lines = _excursion_table(excursions)
            write_text(staged.path(fig11_files[1]), "\n".join(lines) + "\n")
            staged.record("fig11", fig11_files, excursions)
        files.append(fig11_files[0])
        fig11_md = _excursion_table(excursions)
        if seeds_done is None:
            say(f"both maneuvers: {N_SEEDS} other noise seeds")
            if pending is None:
                per_seed = [_seed_batch(job) for job in seed_jobs]
            else:
                per_seed = [future.result() for future in pending]
            seeds_done = {
                "rmse": [
                    {"maneuver": MANEUVERS[k].name, "controller": label, "rmse": rmse}
                    for (k, label, *_), rmse in zip(seed_jobs, per_seed, strict=True)
                ]
            }
            staged.record("seeds", [], seeds_done)
        else:
            say(f"both maneuvers: {N_SEEDS} other noise seeds: done before, kept")
        intervals = _seed_intervals(seeds_done["rmse"], rows)
        _write_seed_csv(staged.path("table1_seeds.csv"), seeds_done["rmse"], metadata)
        seeds_md = _seed_table(intervals)
        write_text(staged.path("table1_seeds.md"), "\n".join(seeds_md) + "\n")
        checks = _check_bounds(rows, mode)
        table = {
            "rows": rows,
            "metadata": metadata,
            "bounds": checks,
            "seed_intervals": intervals,
            "fig11_initial_poses": excursions,
        }
        write_text(staged.path("table1.json"), json.dumps(table, indent=2) + "\n")
        _write_csv(staged.path("table1.csv"), rows, metadata)
        md = _markdown_table(rows)
        write_text(staged.path("table1.md"), "\n".join(md) + "\n")
        summary = [
            "# tsfmpc reproduction",
            "",
            f"tsfmpc {__version__}, {mode} run; h = {h} s, "
            f"dt = control period = {dt} s, pose noise std {NOISE_STD}, seed {SEED}.",
            "",
            RMSE_DEFINITION + ". Paper: Table 1 of Yang et al. (2022), "
            "'proposed' column; its methods [25] and [27] "
            f"({PAPER_TABLE1['maneuver1']['[25]']} / "
            f"{PAPER_TABLE1['maneuver2']['[25]']} "
            f"and {PAPER_TABLE1['maneuver1']['[27]']} / "
            f"{PAPER_TABLE1['maneuver2']['[27]']} m) are not described enough to "
            "rebuild.",
            "",
            *md,
            "",
            f"Over {N_SEEDS} other noise seeds ({SEED + 1} to {SEED + N_SEEDS}; "
            "the same runs otherwise, RMSE of the pose sampled every 10 steps):",
            "",
            *seeds_md,
            "",
            f"Bounds ({mode}): "
            + (
                "all met."
                if all(c["ok"] for c in checks)
                else "NOT ALL MET: see table1.json."
            ),
            "",
            "## Fig. 11: from several initial poses (maneuver 2, no noise)",
            "",
            f"Run at dt = {FIG11_DT['quick' if quick else 'full']} s. Largest distance "
            "from the reference during the run, per controller; the last column is "
            "the largest final distance over every controller (the figure's titles "
            "give TS-FMPC's):",
            "",
            *fig11_md,
            "",
            "## Figures",
            "",
        ]
        summary += [f"![{f}]({f})" for f in files]
        write_text(staged.path("summary.md"), "\n".join(summary) + "\n")
        staged.commit(expected_files())
        return table


def _seed_batch(job: tuple[int, str, float, float, bool]) -> list[float]:
    """One maneuver and controller from the paper's pose: one run of 20 robots.

    Robot ``i`` draws the noise of seed ``SEED + 1 + i`` (as a single run with
    that seed would); the pose is kept every 10 steps, and the RMSE is that of
    the kept samples after the steady-state start.
    """
    k, label, h, dt, quick = job
    m = MANEUVERS[k]
    ref = m.reference()
    t_final = m.t_final / (2 if quick else 1)
    t_steady = m.t_steady / (2 if quick else 1)
    res = simulate(
        CONTROLLERS[label](h),
        ref,
        np.tile(m.q0, (N_SEEDS, 1)),
        t_final=t_final,
        dt=dt,
        measurement_noise=NOISE_STD,
        rng=[SEED + 1 + i for i in range(N_SEEDS)],
        record_every=10,
    )
    rmse = summarize(res, t_start=t_steady).rmse_position
    return [float(v) for v in np.atleast_1d(rmse)]


def _seed_intervals(
    per_seed: list[dict[str, Any]], rows: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """Mean, 95 % t-interval and range per maneuver and controller, and ratios.

    Two ratios, each with its interval over the seeds: the paper's RMSE over
    ours (TS-FMPC, seed by seed), and each controller's RMSE over TaylorMPC's
    with the same noise seed (paired).
    """
    by = {(r["maneuver"], r["controller"]): np.array(r["rmse"]) for r in per_seed}
    table_seed = {(r["maneuver"], r["controller"]): r["rmse_position_m"] for r in rows}
    out = []
    for (maneuver, label), rmse in by.items():
        mean, low, high = mean_interval(rmse)
        paired = rmse / by[(maneuver, "TaylorMPC")]
        paper = PAPER_TABLE1[maneuver]["proposed"] if label == "TS-FMPC" else None
        out.append(
            {
                "maneuver": maneuver,
                "controller": label,
                "n_seeds": len(rmse),
                "seed_2022_m": table_seed.get((maneuver, label)),
                "mean_m": mean,
                "low_m": low,
                "high_m": high,
                "min_m": float(rmse.min()),
                "max_m": float(rmse.max()),
                "paper_m": paper,
                "paper_over_ours": (
                    None if paper is None else list(mean_interval(paper / rmse))
                ),
                "over_taylormpc": list(mean_interval(paired)),
                "over_taylormpc_range": [float(paired.min()), float(paired.max())],
            }
        )
    return out


def _seed_table(intervals: list[dict[str, Any]]) -> list[str]:
    md = [
        "| maneuver | controller | seed 2022 [m] | mean over seeds [m] "
        "| 95 % interval [m] | range [m] | paper [m] | paper / ours "
        "| / TaylorMPC, same seed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in intervals:
        paper = "" if r["paper_m"] is None else f"{r['paper_m']}"
        ratio = (
            ""
            if r["paper_over_ours"] is None
            else "{:.3g} [{:.3g}, {:.3g}]".format(*r["paper_over_ours"])
        )
        mean, low, high = r["over_taylormpc"]
        md.append(
            f"| {r['maneuver']} | {r['controller']} | {r['seed_2022_m']:.3g} "
            f"| {r['mean_m']:.3g} | [{r['low_m']:.3g}, {r['high_m']:.3g}] "
            f"| {r['min_m']:.3g} - {r['max_m']:.3g} | {paper} | {ratio} "
            f"| {mean:.3g} [{low:.3g}, {high:.3g}] |"
        )
    return md


def _write_seed_csv(
    path: Path, per_seed: list[dict[str, Any]], metadata: dict[str, Any]
) -> None:
    """One tidy row per maneuver, controller and noise seed."""
    with atomic_file(path, "w") as f:
        writer = csv.writer(f)
        writer.writerow(["maneuver", "controller", "seed", "rmse_position_m", "mode"])
        for r in per_seed:
            for i, value in enumerate(r["rmse"]):
                writer.writerow(
                    [r["maneuver"], r["controller"], SEED + 1 + i, repr(value)]
                    + [metadata["mode"]]
                )


def _bounds_line(mode: str, checks: list[dict[str, Any]]) -> str:
    if not checks:
        return f"Bounds: none apply to a {mode} run (h or dt changed)."
    if all(c["ok"] for c in checks):
        return f"Bounds ({mode}): all met."
    return f"Bounds ({mode}): NOT ALL MET, see table1.json."


def _row(
    m: Maneuver, label: str, res: SimulationResult, t_steady: float, mode: str
) -> dict[str, Any]:
    bounds = BOUNDS.get(mode)
    metrics = summarize(res, t_start=t_steady)
    paper = PAPER_TABLE1[m.name]["proposed"] if label == "TS-FMPC" else None
    return {
        "maneuver": m.name,
        "controller": label,
        "rmse_position_m": float(metrics.rmse_position),
        "rmse_e_x_m": float(metrics.rmse_e[0]),
        "rmse_e_y_m": float(metrics.rmse_e[1]),
        "rmse_e_theta_rad": float(metrics.rmse_e[2]),
        "t_steady_s": t_steady,
        "paper_rmse_m": paper,
        "bound_m": None if bounds is None else bounds[m.name][label],
    }


def _check_bounds(rows: list[dict[str, Any]], mode: str) -> list[dict[str, Any]]:
    if mode not in BOUNDS:
        return []
    return [
        {
            "maneuver": r["maneuver"],
            "controller": r["controller"],
            "mode": mode,
            "rmse_position_m": r["rmse_position_m"],
            "bound_m": r["bound_m"],
            "ok": bool(r["rmse_position_m"] <= r["bound_m"]),
        }
        for r in rows
    ]


def _write_csv(
    path: Path, rows: list[dict[str, Any]], metadata: dict[str, Any]
) -> None:
    """One tidy row per (maneuver, controller), the run's parameters as columns."""
    fields = [k for k in rows[0] if k != "bound_m"]
    extra = {
        "h_s": metadata["h"],
        "dt_s": metadata["dt"],
        "noise_std": metadata["measurement_noise_std"][0],
        "seed": metadata["seed"],
        "mode": metadata["mode"],
        "version": metadata["version"],
    }
    with atomic_file(path, "w") as f:
        writer = csv.DictWriter(f, fieldnames=fields + list(extra))
        writer.writeheader()
        for r in rows:
            writer.writerow({**{k: r[k] for k in fields}, **extra})


def _markdown_table(rows: list[dict[str, Any]]) -> list[str]:
    md = [
        "| maneuver | controller | RMSE position [m] | RMSE e_x [m] | RMSE e_y [m] "
        "| RMSE e_theta [rad] | paper [m] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        paper = "" if r["paper_rmse_m"] is None else f"{r['paper_rmse_m']}"
        md.append(
            f"| {r['maneuver']} | {r['controller']} | {r['rmse_position_m']:.3g} | "
            f"{r['rmse_e_x_m']:.3g} | {r['rmse_e_y_m']:.3g} | "
            f"{r['rmse_e_theta_rad']:.3g} | {paper} |"
        )
    return md


def _activity(m: Maneuver) -> str:
    return f"extra_{m.name}_compensator_activity.png"


def _h_sweep(
    m: Maneuver, ref: ReferenceTrajectory, dt: float, t_final: float
) -> dict[float, SimulationResult]:
    """Fig. 7's runs (or its maneuver-2 twin): TaylorMPC for several h, whole run."""
    return {
        h: simulate(TaylorMPC(h=h), ref, m.q0, t_final=t_final, dt=dt)
        for h in (0.05, 0.1, 0.2, 0.5)
    }


#: Fig. 11's initial poses relative to the reference start (x, y offsets in m,
#: heading offset in rad): (a) within 1 m, (b) 14-30 m away.
NEAR_POSES = (
    (0.5, 0.5, 0.3),
    (-0.5, 0.5, -0.5),
    (0.8, -0.4, 1.0),
    (-0.7, -0.6, -1.2),
    (0.0, 1.0, 2.0),
    (1.0, 0.0, -2.5),
)
FAR_POSES = (
    (-20.0, -5.0, math.pi / 3 - math.pi / 2),  # the paper's Fig. 8-10 pose
    (10.0, 10.0, 0.5),
    (-15.0, 15.0, -1.5),
    (20.0, -10.0, 3.0),
    (5.0, -25.0, 1.0),
    (-30.0, 0.0, -2.5),
)


#: Fig. 11's step [s]: no noise, so a coarser step than Table 1's suffices.
FIG11_DT = {"quick": 1e-2, "full": 2e-3}


def _initial_poses_figure(
    m: Maneuver, h: float, quick: bool
) -> tuple[Any, list[dict[str, Any]]]:
    """Fig. 11: TS-FMPC from poses near (a) and far (b) from the path.

    Every controller of Table 1 runs from the same poses (no noise); the rows
    give each one's largest distance from the reference and its final error.
    The figure (:func:`~tsfmpc.plotting.paper.plot_initial_poses`) shows the
    TS-FMPC runs.
    """
    from .plotting.paper import plot_initial_poses

    ref = m.reference()
    start = ref(0.0).q
    t_final = m.t_final / (2 if quick else 1)
    dt = FIG11_DT["quick" if quick else "full"]
    panels: list[tuple[str, SimulationResult, Any]] = []
    rows: list[dict[str, Any]] = []
    for group, poses in (("near", NEAR_POSES), ("far", FAR_POSES)):
        away = np.hypot(*np.array(poses)[:, :2].T)
        title = (
            f"({'a' if group == 'near' else 'b'}) initial poses "
            f"{away.min():.2g}-{away.max():.2g} m from the reference's start"
        )
        q0 = start + np.array(poses)
        for label, build in CONTROLLERS.items():
            # every step recorded: far poses move up to ~3 m per 5 steps
            res = simulate(build(h), ref, q0, t_final=t_final, dt=dt)
            distance = np.hypot(res.e[..., 0], res.e[..., 1])  # (time, robot)
            rows += [
                {
                    "group": group,
                    "pose_offset": list(pose),
                    "controller": label,
                    "max_distance_m": float(distance[:, k].max()),
                    "final_distance_m": float(distance[-1, k]),
                }
                for k, pose in enumerate(poses)
            ]
            if label == "TS-FMPC":
                panels.append((title, res, poses))
    figure = plot_initial_poses(m, panels, h=h, t_final=t_final, dt=dt)
    return figure, rows


def _excursion_table(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown: per initial pose, each controller's largest distance [m]."""
    labels = list(CONTROLLERS)
    md = [
        "| group | initial offset (dx, dy, dtheta) | "
        + " | ".join(f"{c} max [m]" for c in labels)
        + " | largest final [m] |",
        "|---|---|" + "---|" * (len(labels) + 1),
    ]
    poses = list(dict.fromkeys((r["group"], tuple(r["pose_offset"])) for r in rows))
    for group, pose in poses:
        mine = [
            r for r in rows if r["group"] == group and tuple(r["pose_offset"]) == pose
        ]
        by = {r["controller"]: r for r in mine}
        final = max(r["final_distance_m"] for r in mine)
        md.append(
            f"| {group} | ({pose[0]:g}, {pose[1]:g}, {pose[2]:.3g}) | "
            + " | ".join(f"{by[c]['max_distance_m']:.3g}" for c in labels)
            + f" | {final:.1e} |"
        )
    return md
