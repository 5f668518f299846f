"""``tsfmpc study mismatch``: wheel-radius and track errors, wheel asymmetry."""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from .._typing import FloatArray
from ..controllers import TSFMPC, TaylorMPC
from ..grids import RadiusTrackGrid, radius_track_grids
from ..montecarlo import StudyTable
from ..references import circle, line
from ..simulation import PlantMismatch
from ._report import H, Rows, Runs, quiet, references, write_report

__all__ = ["RadiusTrackGrid", "mismatch", "radius_track_grids"]


def mismatch(
    out: Path,
    *,
    n: int = 13,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Steady-state RMSE over wheel-radius and track errors, and wheel asymmetry.

    (a) A robot whose wheels have radius ``r`` and track ``l`` while the
    controller assumes ``r_hat`` and ``l_hat``: ``r / r_hat`` and ``l / l_hat`` on an
    ``n x n`` grid over [0.7, 1.3] (``quick``: 5 x 5), TaylorMPC (h = 0.1 s) at
    100 Hz from the reference's start with the paper-like pose noise (1e-3, seeded),
    RMSE over the second half of 20 s, on a circle (|omega_r| h = 0.1) and on the
    figure-eight. (b) Unequal radii
    ``(r_R - r_L) / r_hat`` in [-5 %, 5 %] (h = 0.5 s, 0.5 m/s): the drift of
    ``e_y`` on a straight line against ``v_r sin(h b / k_omega)`` (the
    closed form of docs/robustness.md) and the offset on a circle.

    Parameters
    ----------
    out : Path
        Folder for ``mismatch.csv``, ``.json``, ``.md`` and ``.png``.
    n : int, optional
        Grid points per ratio in (a).
    seed : int, optional
        Seed of the pose noise in (a).
    quick : bool, optional
        A smoke run: a 5 x 5 grid and 5 asymmetries (else 11).
    executor : concurrent.futures.Executor, optional
        Unused (each case of (a) is one batched run).
    progress : callable, optional
        Called with a message per case.

    Returns
    -------
    StudyTable
        Columns ``panel`` (``radius-track`` or ``asymmetry``), ``reference``
        (with the controller in (a)), ``radius_ratio``, ``track_ratio``,
        ``asymmetry``, ``value`` (the RMSE in (a), ``inf`` if diverged; the
        drift or the offset in (b)), ``theory`` and ``converged``.
    """
    out.mkdir(parents=True, exist_ok=True)
    runs = Runs(out, "mismatch")  # an interrupted study resumes its finished runs
    say = progress or quiet
    n = 5 if quick else n
    grid = np.linspace(0.7, 1.3, n)
    rows = Rows(
        "panel",
        "reference",
        "radius_ratio",
        "track_ratio",
        "asymmetry",
        "value",
        "theory",
        "converged",
    )
    controllers: dict[str, Any] = {"TaylorMPC": TaylorMPC(h=H), "TS-FMPC": TSFMPC(h=H)}
    for (ref_name, ref), (ctrl_name, ctrl) in itertools.product(
        references("circle, omega_r h = 0.1", "figure-eight").items(),
        controllers.items(),
    ):
        say(f"mismatch: {ref_name}, {ctrl_name}, {n} x {n} plants")
        # every plant is one robot of a single batched run (per-robot gains);
        # equal wheels of radius r and track l: k_v = r, k_omega = r / l
        r_all, l_all = (v.ravel() for v in np.meshgrid(grid, grid, indexing="ij"))
        q0 = np.repeat(ref(0.0).q[None, :], len(r_all), axis=0)
        for rmse, r, ell in zip(
            _steady_rmse(
                runs, ctrl, ref, q0, PlantMismatch(r_all, r_all / l_all), seed
            ),
            r_all,
            l_all,
            strict=True,
        ):
            rows.add(
                panel="radius-track",
                reference=f"{ref_name}, {ctrl_name}",
                radius_ratio=float(r),
                track_ratio=float(ell),
                asymmetry=0.0,
                value=rmse,
                theory=math.nan,
                converged=bool(np.isfinite(rmse)),
            )
    say("mismatch: unequal wheel radii")
    for asym in np.linspace(-0.05, 0.05, 5 if quick else 11):
        plant = PlantMismatch.from_wheels(
            0.05 * (1 - asym / 2),
            0.05 * (1 + asym / 2),
            0.3,
            nominal_radius=0.05,
            nominal_track=0.3,
        )
        b = plant.omega_per_v * 0.5
        theta = -0.5 * b / plant.k_omega
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the straight-line warning
            res = runs.simulate(
                TaylorMPC(h=0.5),
                line(speed=0.5),
                line(speed=0.5)(0.0).q,
                t_final=40.0,
                dt=0.01,
                plant=plant,
                record_every=10,
            )
        late = res.t >= 20.0
        rows.add(
            panel="asymmetry",
            reference="straight line",
            radius_ratio=1.0,
            track_ratio=1.0,
            asymmetry=float(asym),
            value=float(np.polyfit(res.t[late], res.e[late, 1], 1)[0]),
            theory=0.5 * math.sin(theta),
            converged=True,
        )
        ref = circle(radius=1.0, speed=0.5)
        res = runs.simulate(
            TaylorMPC(h=0.5),
            ref,
            ref(0.0).q,
            t_final=40.0,
            dt=0.01,
            plant=plant,
            record_every=10,
        )
        rows.add(
            panel="asymmetry",
            reference="circle, 0.5 m/s",
            radius_ratio=1.0,
            track_ratio=1.0,
            asymmetry=float(asym),
            value=float(res.e[-1, 1]),
            theory=math.nan,
            converged=True,
        )
    table = rows.table(
        {"study": "mismatch", "n": n, "quick": quick, "h": H, "dt": 0.01}
    )
    from ..plotting.studies import plot_mismatch  # matplotlib only to draw

    write_report(out, "mismatch", table, _markdown(table), plot_mismatch(table))
    return table


def _steady_rmse(
    runs: Runs, ctrl: Any, ref: Any, q0: FloatArray, plant: PlantMismatch, seed: int
) -> list[float]:
    """Position RMSE over the second half of 20 s at 100 Hz, one per robot.

    One batched run; a robot that diverged gets ``inf``.
    """
    res = runs.simulate(
        ctrl,
        ref,
        q0,
        plant=plant,
        t_final=20.0,
        dt=0.01,
        measurement_noise=1e-3,
        rng=seed,
        record_every=10,
        ignore_errors=True,
    )
    late = res.t >= 10.0
    e = res.e[late]
    rmse = np.sqrt(np.mean(e[..., 0] ** 2 + e[..., 1] ** 2, axis=0))
    return [float(v) for v in np.where(res.success, rmse, np.inf)]


def _markdown(table: StudyTable) -> list[str]:
    lines = [
        "TaylorMPC (h = 0.1 s, 100 Hz, pose noise 1e-3) with true wheel radius r "
        "and track l against the nominal ones; steady-state position RMSE (second "
        "half of 20 s).",
        "",
        "| reference, controller | nominal RMSE [m] | box with RMSE <= 2x nominal "
        "| box with RMSE <= 1 cm | worst RMSE in the grid [m] | diverged cells |",
        "|---|---|---|---|---|---|",
    ]
    for grid in radius_track_grids(table):
        diverged = grid.diverged
        lines.append(
            f"| {grid.case} | {grid.nominal:.3g} "
            f"| {grid.describe_box(grid.box(2.0 * grid.nominal))} "
            f"| {grid.describe_box(grid.box(0.01))} "
            f"| {np.nanmax(grid.converged_rmse):.3g} "
            f"| {int(diverged.sum())} of {diverged.size} |"
        )
    line_m = (table["panel"] == "asymmetry") & (table["reference"] == "straight line")
    err = np.abs(table["value"][line_m] - table["theory"][line_m])
    scale = np.abs(table["theory"][line_m]).max()
    lines += [
        "",
        "Unequal wheel radii, straight line: e_y drift against "
        f"v_r sin(h b / k_omega); largest difference {err.max():.2g} m/s "
        f"({err.max() / scale:.1%} of the largest drift).",
    ]
    return lines
