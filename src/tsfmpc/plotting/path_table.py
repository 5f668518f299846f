"""The figure of ``tsfmpc study paths``: every controller on every path.

:func:`plot_path_table` takes the per-cell summary of
:func:`tsfmpc.studies.path_table.path_summary` and draws a new figure; it
never calls ``plt.show()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..montecarlo import StudyTable

__all__ = ["plot_path_table"]


def plot_path_table(summary: StudyTable) -> Figure:
    """Plot each cell's mean position RMSE with its 95 % interval (log scale).

    One panel per condition (rows) and rate (columns); in each, the paths
    along x and one marker per controller. A diverged cell is drawn at the
    top of its panel as an ``x``.

    Parameters
    ----------
    summary : StudyTable
        The summary of :func:`tsfmpc.studies.path_table.path_summary`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    cols = summary.columns
    conditions = list(dict.fromkeys(str(c) for c in cols["condition"]))
    rates = list(dict.fromkeys(float(r) for r in cols["rate"]))
    paths = list(dict.fromkeys(str(p) for p in cols["path"]))
    controllers = list(dict.fromkeys(str(c) for c in cols["controller"]))
    fig, axes = plt.subplots(
        len(conditions),
        len(rates),
        figsize=(5.5 * len(rates), 2.6 * len(conditions) + 0.8),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    finite = cols["rmse"][np.isfinite(cols["rmse"])]
    top = float(finite.max()) * 3.0 if finite.size else 1.0
    width = 0.8 / len(controllers)
    for i, condition in enumerate(conditions):
        for j, rate in enumerate(rates):
            ax = axes[i, j]
            for k, ctrl in enumerate(controllers):
                x, mean, low, high, bad = [], [], [], [], []
                for p, path in enumerate(paths):
                    hit = np.flatnonzero(
                        (cols["path"] == path)
                        & (cols["rate"] == rate)
                        & (cols["condition"] == condition)
                        & (cols["controller"] == ctrl)
                    )
                    if hit.size == 0:
                        continue
                    m = hit[0]
                    xp = p - 0.4 + (k + 0.5) * width
                    if not np.isfinite(cols["rmse"][m]):
                        bad.append(xp)
                        continue
                    x.append(xp)
                    mean.append(cols["rmse"][m])
                    low.append(max(cols["rmse_low"][m], 1e-9))
                    high.append(cols["rmse_high"][m])
                mean_a = np.asarray(mean)
                err = np.vstack(
                    [mean_a - np.minimum(low, mean_a), np.asarray(high) - mean_a]
                )
                ax.errorbar(
                    x,
                    mean_a,
                    yerr=err,
                    fmt="o",
                    ms=4,
                    capsize=2,
                    color=f"C{k}",
                    label=ctrl if i == 0 and j == 0 else None,
                )
                if bad:
                    ax.plot(bad, [top] * len(bad), "x", color=f"C{k}")
            ax.set_yscale("log")
            ax.set_title(f"{condition}, {rate:g} Hz", fontsize=9)
            ax.grid(True, which="major", alpha=0.3)
            if j == 0:
                ax.set_ylabel("RMSE after 5 s [m]")
    for ax in axes[-1]:
        ax.set_xticks(range(len(paths)))
        ax.set_xticklabels(paths, rotation=25, ha="right", fontsize=8)
    fig.suptitle(
        "Position RMSE after 5 s, mean and 95 % interval over seeds (x: diverged)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.legend(
        loc="upper center",
        bbox_to_anchor=(0.5, 0.975),
        ncol=len(controllers),
        fontsize=8,
        frameon=False,
    )
    return fig
