"""``tsfmpc study saturation``: convergence and tracking under actuator limits."""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from ..controllers import TaylorMPC
from ..montecarlo import StudyTable, random_initial_errors
from ..simulation import ActuatorLimits
from ._report import (
    DT,
    H,
    feed_forward_peaks,
    partial_folder,
    quiet,
    references,
    run_case,
    stack,
    write_report,
)

__all__ = ["saturation"]


def saturation(
    out: Path,
    *,
    n: int = 300,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Convergence and tracking under actuator limits.

    Limits at ``ratio`` times the reference's largest ``|v_r|`` and ``|omega_r|``
    (the latter at least 0.5 rad/s; ratio in {1.1, 1.5, 2, 4, inf}), scaled or
    clipped, for TaylorMPC (h = 0.1 s) from `n` initial errors drawn as in
    :func:`basin` on a circle (|omega_r| h = 0.1) and on the figure-eight,
    200 Hz, 20 s (``quick``: 50 robots, 10 s).

    Parameters
    ----------
    out : Path
        Folder for ``saturation.csv``, ``.json``, ``.md`` and ``.png``.
    n : int, optional
        Robots per case.
    seed : int, optional
        Seed of the initial errors.
    quick : bool, optional
        A smoke run.
    executor : concurrent.futures.Executor, optional
        Runs the chunks.
    progress : callable, optional
        Called with a message per case.

    Returns
    -------
    StudyTable
        All cases stacked, with columns ``reference``, ``ratio`` (``inf``: no
        limit) and ``mode`` (``scale``, ``clip`` or ``none``).
    """
    out.mkdir(parents=True, exist_ok=True)
    say = progress or quiet
    n = 50 if quick else n
    t_final = 10.0 if quick else 20.0
    e0 = random_initial_errors(n, seed, (1.0, 1.0, math.pi))
    tables: list[StudyTable] = []
    for ref_name, ref in references("circle, omega_r h = 0.1", "figure-eight").items():
        v_max, w_max = feed_forward_peaks(ref, t_final)
        for ratio in (1.1, 1.5, 2.0, 4.0, math.inf):
            for mode in ("scale", "clip") if math.isfinite(ratio) else ("none",):
                # 2 references x (4 finite ratios x 2 modes + unlimited)
                say(f"[{len(tables) + 1}/18] saturation: {ref_name}, {ratio}x, {mode}")
                limits = (
                    ActuatorLimits(
                        v_max=ratio * v_max, omega_max=ratio * w_max, mode=mode
                    )
                    if math.isfinite(ratio)
                    else None
                )
                labels = {
                    "reference": ref_name,
                    "ratio": ratio,
                    "mode": mode,
                }
                tables.append(
                    run_case(
                        TaylorMPC(h=H),
                        ref,
                        e0,
                        t_final=t_final,
                        limits=limits,
                        seed=seed,
                        executor=executor,
                        labels=labels,
                        checkpoint=partial_folder(out, "saturation", labels),
                    )
                )
    table = stack(
        tables,
        {
            "study": "saturation",
            "n": n,
            "seed": seed,
            "quick": quick,
            "h": H,
            "dt": DT,
            "t_final": t_final,
        },
    )
    from ..plotting.studies import plot_saturation  # matplotlib only to draw

    write_report(out, "saturation", table, _markdown(table), plot_saturation(table))
    return table


def _markdown(table: StudyTable) -> list[str]:
    meta = table.metadata
    lines = [
        f"{meta['n']} robots per case (the basin study's initial errors), TaylorMPC "
        f"h = {meta['h']} s, 200 Hz, {meta['t_final']:g} s, seed {meta['seed']}.",
        "",
        "| reference | limit / feed-forward | mode | converged | Wilson 95 % "
        "| median tail RMSE [m] | saturated commands |",
        "|---|---|---|---|---|---|---|",
    ]
    sat = table["saturated_fraction"]
    for r in table.summary("tail_rmse_position", by=("reference", "ratio", "mode")):
        mask = (
            (table["reference"] == r["reference"])
            & (table["ratio"] == r["ratio"])
            & (table["mode"] == r["mode"])
        )
        lines.append(
            f"| {r['reference']} | {r['ratio']:g} | {r['mode']} | {r['converged']:.1%} "
            f"| [{r['converged_low']:.3f}, {r['converged_high']:.3f}] "
            f"| {r['median']:.3g} | {float(np.mean(sat[mask])):.1%} |"
        )
    return lines
