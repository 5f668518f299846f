"""The figure of ``tsfmpc study nav2``: the hard paths driven, and the worst errors.

:func:`plot_nav2` draws a new figure from the study's per-cell summary, the
scenarios' paths and one robot's trace per scenario and controller; it never
calls ``plt.show()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..montecarlo import StudyTable

__all__ = ["plot_nav2"]

#: The scenarios whose paths are drawn (the ones Nav2's users report).
SHOWN = ("u-turn", "corner-60", "corner-30")


def plot_nav2(
    summary: StudyTable,
    paths: dict[str, Any],
    traces: dict[tuple[str, str], Any],
) -> Figure:
    """Plot the U-turn and the acute corners as driven, and the worst errors.

    Top: the U-turn and the two corners, the planned path (grey) and robot
    0's trace for each controller at 20 Hz, nominal. Bottom: each
    controller's worst cross-track error per scenario (mean over the seeds
    with its 95 % interval) at 20 Hz, nominal, on a log scale.

    Parameters
    ----------
    summary : StudyTable
        The per-cell summary of :func:`tsfmpc.studies.nav2.nav2_summary`.
    paths : dict of str to ndarray, shape (M, 2)
        Each scenario's path.
    traces : dict of (str, str) to ndarray, shape (n_t, 2)
        One robot's positions per (scenario, controller).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    controllers = list(dict.fromkeys(summary["controller"].tolist()))
    scenarios = list(dict.fromkeys(summary["scenario"].tolist()))
    shown = [s for s in SHOWN if s in paths] or scenarios[:3]
    colors = plt.get_cmap("tab10")
    fig = plt.figure(figsize=(13, 8.5), layout="constrained")
    grid = fig.add_gridspec(2, max(len(shown), 1), height_ratios=(1.1, 1.0))
    for j, scenario in enumerate(shown):
        ax = fig.add_subplot(grid[0, j])
        path = np.asarray(paths[scenario])
        ax.plot(path[:, 0], path[:, 1], color="0.6", lw=6, alpha=0.5, label="path")
        for k, ctrl in enumerate(controllers):
            trace = traces.get((scenario, ctrl))
            if trace is not None:
                ax.plot(trace[:, 0], trace[:, 1], color=colors(k), lw=1.2, label=ctrl)
        ax.set_aspect("equal")
        ax.set_title(f"{scenario}, 20 Hz, nominal (robot 0)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        if j == 0:
            ax.legend(fontsize=7, loc="best")
    ax = fig.add_subplot(grid[1, :])
    rate = min(set(summary["rate_hz"].tolist()))
    width = 0.8 / max(len(controllers), 1)
    for k, ctrl in enumerate(controllers):
        means, lows, highs = [], [], []
        for scenario in scenarios:
            mask = (
                (summary["scenario"] == scenario)
                & (summary["controller"] == ctrl)
                & (summary["rate_hz"] == rate)
                & (summary["condition"] == "nominal")
            )
            i = np.flatnonzero(mask)
            if i.size == 0:
                means.append(np.nan)
                lows.append(np.nan)
                highs.append(np.nan)
                continue
            means.append(1e3 * summary["max_cross_track"][i[0]])
            lows.append(1e3 * summary["max_cross_track_low"][i[0]])
            highs.append(1e3 * summary["max_cross_track_high"][i[0]])
        m = np.asarray(means)
        err = np.vstack((m - np.maximum(lows, 1e-3), np.asarray(highs) - m))
        x = np.arange(len(scenarios)) + (k - 0.5 * (len(controllers) - 1)) * width
        ax.bar(x, m, width, color=colors(k), label=ctrl)
        ax.errorbar(
            x,
            m,
            yerr=np.where(np.isfinite(err), err, 0.0),
            fmt="none",
            ecolor="k",
            lw=0.8,
        )
    ax.set_xticks(np.arange(len(scenarios)), scenarios)
    ax.set_yscale("log")
    ax.set_ylabel("worst cross-track error [mm]")
    ax.set_title(
        f"Worst cross-track error, {rate} Hz, nominal: mean over the seeds, "
        "95 % interval"
    )
    ax.legend(fontsize=8, ncols=min(len(controllers), 6))
    return fig
