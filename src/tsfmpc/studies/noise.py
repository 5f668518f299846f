"""``tsfmpc study noise``: tracking error against pose noise."""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from ..controllers import TaylorMPC
from ..montecarlo import StudyTable
from ..references import circle
from ._report import Rows, Runs, quiet, write_report

__all__ = ["noise"]


def noise(
    out: Path,
    *,
    n: int = 30,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Tracking error against pose noise, with the heading theory overlaid.

    `n` robots (each its own noise) start on a circle (radius 5 m, 1 m/s) and
    run 40 s at 50 Hz (``quick``: 8 robots, 20 s) for each noise std ``sigma``
    (the same on x, y, theta) and each ``h``; the std of the true heading error
    after ``10 h`` is compared with ``sigma sqrt(a / (2 - a))``, ``a = Ts/h``
    (docs/robustness.md), and the position RMSE is reported.

    Parameters
    ----------
    out : Path
        Folder for ``noise.csv``, ``.json``, ``.md`` and ``.png``.
    n : int, optional
        Robots per cell (one batched run each).
    seed : int, optional
        Seed of the noise (offset per cell).
    quick : bool, optional
        A smoke run.
    executor : concurrent.futures.Executor, optional
        Unused (one batched run per cell).
    progress : callable, optional
        Called with a message per cell.

    Returns
    -------
    StudyTable
        One row per ``(h, sigma)``: columns ``h``, ``sigma``, ``a``,
        ``heading_std``, ``heading_std_theory``, ``rmse_position``,
        ``converged``.
    """
    out.mkdir(parents=True, exist_ok=True)
    say = progress or quiet
    n = 8 if quick else n
    t_final = 20.0 if quick else 40.0
    period = 0.02
    ref = circle(radius=5.0, speed=1.0)
    q0 = np.repeat(ref(0.0).q[None, :], n, axis=0)
    runs = Runs(out, "noise")  # an interrupted study resumes its finished runs
    rows = Rows(
        "h",
        "sigma",
        "a",
        "heading_std",
        "heading_std_theory",
        "rmse_position",
        "converged",
    )
    for h in (0.1, 0.25, 0.5, 1.0):
        for k, sigma in enumerate((1e-3, 3e-3, 1e-2, 3e-2, 1e-1)):
            say(f"noise: h = {h}, sigma = {sigma}")
            res = runs.simulate(
                TaylorMPC(h=h),
                ref,
                q0,
                t_final=t_final,
                dt=period,
                measurement_noise=sigma,
                rng=seed + 100 * k + int(10 * h),
            )
            late = res.t >= 10.0 * h
            a = period / h
            rmse = np.sqrt(np.mean(res.e[late, :, 0] ** 2 + res.e[late, :, 1] ** 2))
            rows.add(
                h=h,
                sigma=sigma,
                a=a,
                heading_std=float(np.std(res.e[late, :, 2])),
                heading_std_theory=sigma * math.sqrt(a / (2.0 - a)),
                rmse_position=float(rmse),
                converged=True,
            )
    table = rows.table(
        {
            "study": "noise",
            "n": n,
            "seed": seed,
            "quick": quick,
            "period": period,
            "t_final": t_final,
            "reference": "circle r = 5 m, 1 m/s",
        }
    )
    from ..plotting.studies import plot_noise  # matplotlib only to draw

    write_report(out, "noise", table, _markdown(table), plot_noise(table))
    return table


def _markdown(table: StudyTable) -> list[str]:
    meta = table.metadata
    lines = [
        f"{meta['n']} robots per cell on a circle (r = 5 m, 1 m/s), 50 Hz, "
        f"{meta['t_final']:g} s, seed {meta['seed']}; statistics after 10 h.",
        "",
        "| h [s] | sigma | std e_theta | theory | ratio | position RMSE [m] |",
        "|---|---|---|---|---|---|",
    ]
    for h, sigma, std, theory, rmse in zip(
        table["h"],
        table["sigma"],
        table["heading_std"],
        table["heading_std_theory"],
        table["rmse_position"],
        strict=True,
    ):
        lines.append(
            f"| {h:g} | {sigma:g} | {std:.3g} | {theory:.3g} | {std / theory:.3f} "
            f"| {rmse:.3g} |"
        )
    lines.append("")
    for h in dict.fromkeys(table["h"].tolist()):
        m = table["h"] == h
        slope = np.polyfit(
            np.log(table["sigma"][m]), np.log(table["rmse_position"][m]), 1
        )[0]
        lines.append(f"log-log slope of the position RMSE at h = {h:g} s: {slope:.3f}")
    return lines
