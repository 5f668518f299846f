"""The robustness studies behind ``tsfmpc study NAME`` (RELIABILITY section 3).

Each study runs :func:`~tsfmpc.study.monte_carlo` over its grid, saves a tidy
CSV (with its JSON metadata) and a figure, and returns the table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from .compensator import TSFMPC
from .limits import ActuatorLimits
from .study import StudyTable, monte_carlo, random_initial_errors
from .trajectories import ReferenceTrajectory, circle, figure_eight, line
from .tsmpc import TaylorMPC

__all__ = ["STUDIES", "basin"]

H = 0.1


def _basin_references() -> dict[str, ReferenceTrajectory]:
    """R1's references at h = 0.1 s: circles at |omega_r| h = 0.1 and 0.5."""
    return {
        "circle, |w|h = 0.1": circle(radius=1.0, speed=1.0),
        "circle, |w|h = 0.5": circle(radius=0.2, speed=1.0),
        "figure-eight": figure_eight(),
        "straight line": line(speed=1.0),
    }


def basin(
    out: Path,
    *,
    n: int = 1000,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """R1: the fraction of robots that converge from random initial errors.

    ``n`` initial errors uniform in ``|e_x|, |e_y| <= 1 m``, ``|e_theta| <= pi``,
    the same for every case; TaylorMPC and TS-FMPC (h = 0.1 s), each without
    and with saturation at twice the reference's largest ``|v_r|`` and
    ``|omega_r|`` (scaled, curvature kept); 200 Hz, 20 s (``quick``: 100
    robots, 10 s). Converged: every error below 1e-3 over the last 10 %.

    Parameters
    ----------
    out : Path
        Folder for ``basin.csv``, ``basin.json`` and ``basin.png``.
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
    n = 100 if quick else n
    t_final = 10.0 if quick else 20.0
    e0 = random_initial_errors(n, seed, (1.0, 1.0, math.pi))
    tables = []
    for ref_name, ref in _basin_references().items():
        sample = ref(np.linspace(0.0, t_final, 2001))
        limits = ActuatorLimits(
            v_max=2.0 * float(np.abs(sample.v).max()),
            omega_max=2.0 * max(float(np.abs(sample.omega).max()), 0.5),
        )
        for ctrl_name, ctrl in (
            ("TaylorMPC", TaylorMPC(h=H)),
            ("TS-FMPC", TSFMPC(h=H)),
        ):
            for saturation, lim in (("none", None), ("2x feed-forward", limits)):
                if progress is not None:
                    progress(f"basin: {ref_name}, {ctrl_name}, saturation {saturation}")
                import warnings

                with warnings.catch_warnings():
                    # the straight-line and saturation warnings are the finding
                    warnings.simplefilter("ignore", UserWarning)
                    tables.append(
                        monte_carlo(
                            ctrl,
                            ref,
                            e0,
                            t_final=t_final,
                            dt=5e-3,
                            limits=lim,
                            seed=seed,
                            executor=executor,
                            labels={
                                "reference": ref_name,
                                "controller": ctrl_name,
                                "saturation": saturation,
                            },
                        )
                    )
    table = _stack(
        tables,
        {
            "study": "basin",
            "n": n,
            "seed": seed,
            "quick": quick,
            "h": H,
            "dt": 5e-3,
            "t_final": t_final,
        },
    )
    table.to_csv(out / "basin.csv")
    _basin_figure(table, out / "basin.png")
    (out / "basin.md").write_text(_basin_markdown(table))
    return table


def _basin_markdown(table: StudyTable) -> str:
    rows = table.summary("tail_max_error", by=("reference", "controller", "saturation"))
    lines = [
        f"R1 convergence basin: {rows[0]['n']} robots per case, seed "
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
    return "\n".join(lines) + "\n"


def _stack(tables: list[StudyTable], metadata: dict[str, Any]) -> StudyTable:
    names = list(tables[0].columns)
    columns = {k: np.concatenate([t.columns[k] for t in tables]) for k in names}
    return StudyTable(columns, {**metadata, "cases": [t.metadata for t in tables]})


def _basin_figure(table: StudyTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table.summary("tail_max_error", by=("reference", "controller", "saturation"))
    refs = list(dict.fromkeys(r["reference"] for r in rows))
    variants = list(dict.fromkeys((r["controller"], r["saturation"]) for r in rows))
    fig, ax = plt.subplots(figsize=(10, 4.2), layout="constrained")
    width = 0.8 / len(variants)
    for j, (ctrl, sat) in enumerate(variants):
        mine = [
            next(
                r
                for r in rows
                if r["reference"] == ref
                and r["controller"] == ctrl
                and r["saturation"] == sat
            )
            for ref in refs
        ]
        x = np.arange(len(refs)) + (j - (len(variants) - 1) / 2) * width
        frac = np.array([r["converged"] for r in mine])
        # Wilson bounds can sit 1e-16 inside the estimate at 0 % or 100 %
        err = np.clip(
            [
                [r["converged"] - r["converged_low"] for r in mine],
                [r["converged_high"] - r["converged"] for r in mine],
            ],
            0.0,
            None,
        )
        ax.bar(x, frac, width, yerr=err, capsize=3, label=f"{ctrl}, saturation: {sat}")
    ax.set_xticks(np.arange(len(refs)), refs)
    ax.set_ylabel("fraction converged (Wilson 95 %)")
    ax.set_ylim(0, 1.05)
    ax.set_title(
        f"R1: convergence from {rows[0]['n']} random initial errors "
        r"($|e_x|, |e_y| \leq 1$ m, $|e_\theta| \leq \pi$), seed "
        f"{table.metadata['seed']}"
    )
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.savefig(path, dpi=110)
    plt.close(fig)


STUDIES: dict[str, Callable[..., StudyTable]] = {"basin": basin}
