"""The figure of ``tsfmpc study compare``: accuracy against compute and rate.

:func:`plot_compare` takes the per-cell summary of
:func:`tsfmpc.studies.compare.cell_summary` (``compare_summary.csv``) and draws
a new figure; it never calls ``plt.show()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import NullFormatter

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..montecarlo import StudyTable

__all__ = ["plot_compare"]


def plot_compare(summary: StudyTable, reference: str = "figure-eight") -> Figure:
    """Plot steady RMSE against compute per call, and against the control rate.

    Both panels show one reference under pose noise (nominal if the summary
    has no noise condition): (a) each controller at the NMPC's rates, its mean
    RMSE with the 95 % interval against its median compute per robot and
    call; (b) every controller's mean RMSE (with interval) against the rate.

    Parameters
    ----------
    summary : StudyTable
        A per-cell summary of :func:`tsfmpc.studies.compare.cell_summary`.
    reference : str, optional
        The reference shown.

    Returns
    -------
    matplotlib.figure.Figure
        The two panels.
    """
    conditions = set(summary["condition"].tolist())
    condition = "noise" if "noise" in conditions else "nominal"
    mask = (summary["reference"] == reference) & (summary["condition"] == condition)
    controllers = list(dict.fromkeys(summary["controller"][mask].tolist()))
    rates = sorted(set(summary["rate_hz"][mask].tolist()))
    nmpc_rates = (
        sorted(
            set(summary["rate_hz"][mask & (summary["controller"] == "NMPC")].tolist())
        )
        or rates[:2]
    )
    fig, (ax_compute, ax_rate) = plt.subplots(
        1, 2, figsize=(12, 4.8), layout="constrained"
    )
    # one color and one marker per controller: twelve of them, none shared
    colors = plt.get_cmap("tab20")
    markers = ("o", "s", "^", "v", "D", "P", "X", "*", "h", "p", "<", ">")
    for j, ctrl in enumerate(controllers):
        mine = mask & (summary["controller"] == ctrl)
        color, marker = colors((2 * j) % 20 + (2 * j) // 20), markers[j % len(markers)]
        for k, rate in enumerate(nmpc_rates):
            i = np.flatnonzero(mine & (summary["rate_hz"] == rate))
            if i.size:
                _point(
                    ax_compute,
                    summary["compute_median_us"][i[0]],
                    summary,
                    int(i[0]),
                    color=color,
                    marker=marker,
                    filled=k == 0,
                    label=ctrl if k == 0 else None,
                )
        order = np.flatnonzero(mine)[np.argsort(summary["rate_hz"][mine])]
        finite = order[np.isfinite(summary["rmse"][order])]
        if finite.size:
            mean = summary["rmse"][finite]
            ax_rate.errorbar(
                summary["rate_hz"][finite],
                mean,
                yerr=_yerr(summary, finite),
                color=color,
                marker=marker,
                capsize=3,
                label=ctrl,
            )
    rate_text = " and ".join(f"{r} Hz" for r in nmpc_rates)
    ax_compute.set(
        xscale="log",
        yscale="log",
        xlabel="compute per call and robot, median [us]",
        ylabel="steady position RMSE [m]",
        title=f"(a) accuracy against compute: {rate_text} (filled: {nmpc_rates[0]} Hz)",
    )
    ax_rate.set(
        xscale="log",
        yscale="log",
        xlabel="control rate [Hz]",
        ylabel="steady position RMSE [m]",
        title="(b) accuracy against control rate",
    )
    ax_rate.set_xticks(rates, [str(r) for r in rates])
    ax_rate.xaxis.set_minor_formatter(NullFormatter())
    for ax in (ax_compute, ax_rate):
        ax.grid(True, which="both", alpha=0.3)
    # one legend for both panels: a controller has one color and marker
    ax_rate.legend(fontsize=8, loc="best")
    n = int(summary["n"][0])
    fig.suptitle(
        f"{reference}, {condition}: mean and 95 % interval over {n} seeds "
        "(plant at 1 ms; diverged cells not drawn)"
    )
    return fig


def _yerr(summary: StudyTable, rows: np.ndarray) -> np.ndarray:
    mean = summary["rmse"][rows]
    low = np.maximum(summary["rmse_low"][rows], 0.0)
    high = summary["rmse_high"][rows]
    # a log axis cannot show an interval reaching 0: clip it at a tenth of the mean
    low = np.maximum(low, 0.1 * mean)
    return np.stack((mean - low, high - mean))


def _point(
    ax: Axes,
    x: float,
    summary: StudyTable,
    i: int,
    *,
    color: object,
    marker: str,
    filled: bool,
    label: str | None,
) -> None:
    if not np.isfinite(summary["rmse"][i]):
        return
    ax.errorbar(
        [x],
        [summary["rmse"][i]],
        yerr=_yerr(summary, np.array([i])),
        color=color,
        marker=marker,
        markerfacecolor=color if filled else "white",
        linestyle="none",
        capsize=3,
        label=label,
    )
