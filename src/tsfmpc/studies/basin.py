"""``tsfmpc study basin``: convergence from random initial errors."""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path

from ..controllers import TSFMPC, TaylorMPC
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

__all__ = ["basin"]


def basin(
    out: Path,
    *,
    n: int = 1000,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Measure the fraction of robots that converge from random initial errors.

    ``n`` initial errors uniform in ``|e_x|, |e_y| <= 1 m``, ``|e_theta| <= pi``,
    the same for every case; TaylorMPC and TS-FMPC (h = 0.1 s), each without
    and with saturation at twice the reference's largest ``|v_r|`` and
    ``|omega_r|`` (the latter at least 0.5 rad/s, for the straight line; scaled,
    curvature kept); 200 Hz, 20 s (``quick``: 100
    robots, 10 s). Converged: every error below 1e-3 over the last 10 %.

    Parameters
    ----------
    out : Path
        Folder for ``basin.csv``, ``basin.json``, ``basin.md`` and ``basin.png``.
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
        All cases stacked, with columns ``reference``, ``controller``,
        ``saturation``.
    """
    out.mkdir(parents=True, exist_ok=True)
    say = progress or quiet
    n = 100 if quick else n
    t_final = 10.0 if quick else 20.0
    e0 = random_initial_errors(n, seed, (1.0, 1.0, math.pi))
    tables: list[StudyTable] = []
    for ref_name, ref in references(
        "circle, omega_r h = 0.1",
        "circle, omega_r h = 0.5",
        "figure-eight",
        "straight line",
    ).items():
        v_max, w_max = feed_forward_peaks(ref, t_final)
        limits = ActuatorLimits(v_max=2.0 * v_max, omega_max=2.0 * w_max)
        for ctrl_name, ctrl in (
            ("TaylorMPC", TaylorMPC(h=H)),
            ("TS-FMPC", TSFMPC(h=H)),
        ):
            for saturation, lim in (("none", None), ("2x feed-forward", limits)):
                case = len(tables) + 1  # 4 references x 2 controllers x 2
                say(
                    f"[{case}/16] basin: {ref_name}, {ctrl_name}, "
                    f"saturation {saturation}"
                )
                labels = {
                    "reference": ref_name,
                    "controller": ctrl_name,
                    "saturation": saturation,
                }
                tables.append(
                    run_case(
                        ctrl,
                        ref,
                        e0,
                        t_final=t_final,
                        limits=lim,
                        seed=seed,
                        executor=executor,
                        labels=labels,
                        checkpoint=partial_folder(out, "basin", labels),
                    )
                )
    table = stack(
        tables,
        {
            "study": "basin",
            "n": n,
            "seed": seed,
            "quick": quick,
            "h": H,
            "dt": DT,
            "t_final": t_final,
        },
    )
    from ..plotting.studies import plot_basin  # matplotlib only to draw

    write_report(out, "basin", table, _markdown(table), plot_basin(table))
    return table


def _markdown(table: StudyTable) -> list[str]:
    rows = table.summary("tail_max_error", by=("reference", "controller", "saturation"))
    lines = [
        f"Convergence basin: {rows[0]['n']} robots per case, seed "
        f"{table.metadata['seed']}, h = {table.metadata['h']} s, "
        f"{1 / table.metadata['dt']:.0f} Hz, {table.metadata['t_final']:g} s.",
        "",
        "| reference | controller | saturation | converged | Wilson 95 % "
        "| e_x, e_theta converged | median tail error [m] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['reference']} | {r['controller']} | {r['saturation']} "
            f"| {r['converged']:.1%} | [{r['converged_low']:.3f}, "
            f"{r['converged_high']:.3f}] | {r['converged_x_theta']:.1%} "
            f"| {r['median']:.2g} |"
        )
    return lines
