"""Figures of the robustness studies (:mod:`tsfmpc.studies`), one per study.

Every function takes the study's table (as returned, or read back with
:meth:`~tsfmpc.montecarlo.StudyTable.from_csv`), draws a new figure and returns
it; the study saves it as ``NAME.png``. None calls ``plt.show()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from ..grids import radius_track_grids

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..montecarlo import StudyTable

__all__ = [
    "plot_basin",
    "plot_mismatch",
    "plot_noise",
    "plot_sampling",
    "plot_saturation",
]


def plot_basin(table: StudyTable) -> Figure:
    """Plot the basin study: the fraction converged per reference and variant.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`tsfmpc.studies.basin`.

    Returns
    -------
    matplotlib.figure.Figure
        Bars with their Wilson 95 % intervals.
    """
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
        bars = ax.bar(
            x, frac, width, yerr=err, capsize=3, label=f"{ctrl}, saturation: {sat}"
        )
        # the value over every bar: a bar at 0 % is otherwise invisible
        ax.bar_label(
            bars, labels=[f"{f:.1%}" for f in frac], padding=3, fontsize=7, rotation=90
        )
    ax.set_xticks(np.arange(len(refs)), refs)
    ax.set_ylabel("fraction converged (Wilson 95 %)")
    ax.set_ylim(0, 1.2)
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.set_title(
        f"Convergence from {rows[0]['n']} random initial errors "
        r"($|e_x|, |e_y| \leq 1$ m, $|e_\theta| \leq \pi$), seed "
        f"{table.metadata['seed']}"
    )
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=2)
    return fig


def plot_sampling(table: StudyTable) -> Figure:
    """Plot the sampling study: the largest stable ``Ts/h`` against ``|omega_r| h``.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`tsfmpc.studies.sampling`.

    Returns
    -------
    matplotlib.figure.Figure
        The theory as lines, the nonlinear bisections as points.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    theory = table["source"] == "theory"
    for variant, k, style in (
        ("plain", 1.0, "-"),
        ("midpoint", 1.0, "-"),
        ("plain", 0.8, "--"),
        ("plain", 1.25, "--"),
    ):
        m = theory & (table["variant"] == variant) & (table["k_omega"] == k)
        name = "TaylorMPC" if variant == "plain" else "SampledTaylorMPC"
        label = name + ("" if k == 1.0 else f", k_omega = {k}")
        (line,) = ax.plot(table["omega_h"][m], table["bound"][m], style, label=label)
        sim = (table["source"] == "simulation") & (table["variant"] == variant)
        if k == 1.0:
            ax.plot(
                table["omega_h"][sim],
                table["bound"][sim],
                "o",
                color=line.get_color(),
                label=f"{name}, nonlinear bisection",
            )
    # each label where no curve passes: the right end at 2, the left end below
    for value, text, x, align in (
        (2.0, "heading loop alone", 2.0, "right"),
        (1.0, "deadbeat / d = 1", 0.0, "left"),
        (0.618, "heading loop, d = 2", 0.0, "left"),
    ):
        ax.axhline(value, color="k", lw=0.6, ls=":")
        ax.text(x, value, text, ha=align, va="bottom", fontsize=7)
    ax.set_xlabel(r"$|\omega_r| h$")
    ax.set_ylabel("largest stable $T_s / h$")
    ax.set_title("Sampling-stability map (input held over each sample)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def plot_noise(table: StudyTable) -> Figure:
    """Plot the noise study: heading error std and position RMSE against noise.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`tsfmpc.studies.noise`.

    Returns
    -------
    matplotlib.figure.Figure
        Two log-log panels, one line per ``h``.
    """
    fig, (ax_h, ax_p) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    for h in dict.fromkeys(table["h"].tolist()):
        m = table["h"] == h
        (line,) = ax_h.loglog(
            table["sigma"][m], table["heading_std"][m], "o", label=f"h = {h} s"
        )
        ax_h.loglog(
            table["sigma"][m],
            table["heading_std_theory"][m],
            "-",
            color=line.get_color(),
        )
        ax_p.loglog(
            table["sigma"][m],
            table["rmse_position"][m],
            "o-",
            color=line.get_color(),
            label=f"h = {h} s",
        )
    ax_h.set_title(r"heading error std: simulated (o), $\sigma\sqrt{a/(2-a)}$ (line)")
    ax_h.set_xlabel(r"pose noise std $\sigma$ [m, rad]")
    ax_h.set_ylabel(r"std of $e_\theta$ [rad]")
    ax_p.set_title("position RMSE (true error)")
    ax_p.set_xlabel(r"pose noise std $\sigma$ [m, rad]")
    ax_p.set_ylabel("RMSE [m]")
    for ax in (ax_h, ax_p):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def plot_saturation(table: StudyTable) -> Figure:
    """Plot the saturation study: convergence and saturation against the limit.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`tsfmpc.studies.saturation`.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, one line per reference and mode.
    """
    rows = table.summary("tail_rmse_position", by=("reference", "ratio", "mode"))
    fig, (ax_c, ax_s) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    for ref in dict.fromkeys(r["reference"] for r in rows):
        for mode, marker in (("scale", "o-"), ("clip", "s--")):
            mine = [r for r in rows if r["reference"] == ref and r["mode"] == mode]
            free = next(
                r for r in rows if r["reference"] == ref and r["mode"] == "none"
            )
            ratios = [r["ratio"] for r in mine] + [8.0]
            frac = [r["converged"] for r in mine] + [free["converged"]]
            ax_c.plot(ratios, frac, marker, label=f"{ref}, {mode}")
            sat = table["saturated_fraction"]
            fractions = [
                float(
                    np.mean(
                        sat[
                            (table["reference"] == ref)
                            & (table["mode"] == mode)
                            & (table["ratio"] == r["ratio"])
                        ]
                    )
                )
                for r in mine
            ]
            ax_s.plot(ratios[:-1], fractions, marker, label=f"{ref}, {mode}")
    limited = sorted({float(r["ratio"]) for r in rows if r["mode"] != "none"})
    for ax, ticks in ((ax_c, [*limited, 8.0]), (ax_s, limited)):
        ax.set_xscale("log", base=2)
        ax.set_xticks(ticks, [f"{t:.3g}" for t in ticks])
        ax.minorticks_off()
    ax_c.set_xticks([*limited, 8.0], [*(f"{t:.3g}" for t in limited), "no\nlimit"])
    ax_c.set_xlabel("limit / largest feed-forward")
    ax_c.set_ylabel("fraction converged")
    ax_s.set_xlabel("limit / largest feed-forward")
    ax_s.set_ylabel("fraction of saturated commands")
    ax_c.set_title(f"Convergence under actuator limits ({rows[0]['n']} robots)")
    for ax in (ax_c, ax_s):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def plot_mismatch(table: StudyTable) -> Figure:
    """Plot the mismatch study: RMSE over wheel radius and track, and asymmetry.

    Parameters
    ----------
    table : StudyTable
        A table of :func:`tsfmpc.studies.mismatch`.

    Returns
    -------
    matplotlib.figure.Figure
        One map per reference and controller (white: twice the nominal RMSE,
        red: the largest square inside it, hatched: diverged) and the two
        unequal-wheel panels (straight-line drift, circle offset).
    """
    fig, grid_axes = plt.subplots(2, 3, figsize=(15, 8.4), layout="constrained")
    axes = grid_axes.ravel()
    panel = table["panel"] == "radius-track"
    values = table["value"][panel]
    low = float(np.log10(values[np.isfinite(values)].min()))
    high = float(np.log10(values[np.isfinite(values)].max()))
    grids = radius_track_grids(table)
    for ax, grid in zip(axes[: len(grids)], grids, strict=True):
        ratios = grid.ratios
        # one color scale for every panel, so that they compare at a glance
        image = ax.pcolormesh(
            ratios,
            ratios,
            np.log10(grid.converged_rmse).T,
            shading="nearest",
            cmap="viridis",
            vmin=low,
            vmax=high,
        )
        diverged = grid.diverged
        if diverged.any():
            ax.contourf(
                ratios,
                ratios,
                diverged.T.astype(float),
                levels=[0.5, 1.5],
                hatches=["//"],
                colors="none",
            )
        limit = 2.0 * grid.nominal
        ax.contour(
            ratios, ratios, grid.within(limit).T.astype(float), levels=[0.5], colors="w"
        )
        d = grid.box(limit)
        if d > 0:  # a box of zero width has nothing to draw: the title says so
            ax.add_patch(
                Rectangle((1 - d, 1 - d), 2 * d, 2 * d, fill=False, ec="r", lw=1.5)
            )
            box = f"red box: the largest square inside it, {grid.describe_box(d)}"
        else:
            box = f"no square inside it: {grid.describe_box(d)}"
        fig.colorbar(image, ax=ax, label="log10 RMSE [m]")
        ax.set_xlabel("r / r_hat (wheel radius)")
        ax.set_ylabel("l / l_hat (track)")
        ax.set_title(f"{grid.case}\nwhite: RMSE = 2x nominal; {box}", fontsize=9)
    drift, offset = axes[4], axes[5]
    asym = table["panel"] == "asymmetry"
    line_m = asym & (table["reference"] == "straight line")
    circle_m = asym & (table["reference"] != "straight line")
    drift.plot(
        100 * table["asymmetry"][line_m],
        1e3 * table["value"][line_m],
        "o",
        label="simulated",
    )
    drift.plot(
        100 * table["asymmetry"][line_m],
        1e3 * table["theory"][line_m],
        "-",
        label=r"theory $v_r \sin(h b / k_\omega)$",
    )
    drift.set_ylabel(r"$e_y$ drift [mm/s]")
    drift.set_title("unequal wheels, straight line (h = 0.5 s, 0.5 m/s)", fontsize=9)
    offset.plot(
        100 * table["asymmetry"][circle_m],
        1e3 * table["value"][circle_m],
        "s--",
        color="tab:green",
        label="simulated",
    )
    offset.set_ylabel(r"steady $e_y$ offset [mm]")
    offset.set_title("unequal wheels, circle (h = 0.5 s, 0.5 m/s)", fontsize=9)
    for ax in (drift, offset):
        ax.set_xlabel("(r_R - r_L) / r_hat [%]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return fig
