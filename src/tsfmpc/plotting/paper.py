"""Figures of the paper's reproduction (:mod:`tsfmpc.paper`): Figs. 4-11 and extras.

Every function draws new figures from runs made by :func:`tsfmpc.paper.reproduce`
and returns them; ``reproduce`` saves them with the run's metadata. None calls
``plt.show()``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, cast

import matplotlib.pyplot as plt
import numpy as np

from .results import (
    plot_compensator_activity,
    plot_errors,
    plot_path,
    plot_positions,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..controllers import TSFMPC
    from ..paper import Maneuver
    from ..simulation import SimulationResult

__all__ = ["plot_activity", "plot_h_sweep", "plot_initial_poses", "plot_maneuver"]


def plot_maneuver(
    maneuver: Maneuver, result: SimulationResult, h: float
) -> tuple[Figure, Figure, Figure]:
    """Plot a maneuver's positions, path and errors (Figs. 4-6 or 8-10).

    Parameters
    ----------
    maneuver : Maneuver
        The maneuver (its name and figure numbers go into the titles).
    result : SimulationResult
        Its TS-FMPC run.
    h : float
        The prediction time of that run [s].

    Returns
    -------
    tuple of matplotlib.figure.Figure
        The positions, the path and the errors.
    """
    f_pos, f_path, f_err = maneuver.figures
    positions = plot_positions(result)
    positions[0].set_title(
        f"Fig. {f_pos}: {maneuver.name}, positions (TS-FMPC, h = {h} s)"
    )
    path = plot_path(result)
    path.set_title(f"Fig. {f_path}: {maneuver.name}, path (TS-FMPC)")
    errors = plot_errors(result)
    errors[0].set_title(f"Fig. {f_err}: {maneuver.name}, tracking errors (TS-FMPC)")
    return positions[0].figure, cast("Figure", path.figure), errors[0].figure


def plot_activity(
    maneuver: Maneuver, result: SimulationResult, controller: TSFMPC
) -> Figure:
    """Plot the figure the paper lacks: what the fuzzy compensator did.

    Parameters
    ----------
    maneuver : Maneuver
        The maneuver.
    result : SimulationResult
        Its run with `controller`.
    controller : TSFMPC
        The controller of that run.

    Returns
    -------
    matplotlib.figure.Figure
        See :func:`~tsfmpc.plotting.plot_compensator_activity`.
    """
    axes = plot_compensator_activity(result, controller)
    axes[0].set_title(
        f"{maneuver.name}: fuzzy compensator activity "
        f"(TS-FMPC, h = {controller.h} s, with pose noise)"
    )
    return cast("Figure", axes[0].figure)


def plot_h_sweep(maneuver: Maneuver, runs: Mapping[float, SimulationResult]) -> Figure:
    """Plot Fig. 7 (or its maneuver-2 twin): e_theta and control effort against h.

    Parameters
    ----------
    maneuver : Maneuver
        The maneuver.
    runs : mapping of float to SimulationResult
        TaylorMPC runs by their prediction time ``h`` [s].

    Returns
    -------
    matplotlib.figure.Figure
        The heading error and ``|u|`` over time, one line per ``h``.
    """
    fig, (ax_e, ax_u) = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
    for h, res in runs.items():
        ax_e.plot(res.t, res.e[:, 2], label=f"h = {h} s")
        ax_u.plot(res.t[:-1], np.hypot(res.u[:, 0], res.u[:, 1]), label=f"h = {h} s")
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel(r"$e_\theta$ [rad]")
    ax_u.set_xlabel("t [s]")
    ax_u.set_ylabel(r"$|u| = \sqrt{v^2 + \omega^2}$ [SI]")
    ax_u.set_yscale("log")
    for ax in (ax_e, ax_u):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(
        f"{maneuver.name}: heading error and control effort for several h (TaylorMPC)"
    )
    return fig


def plot_initial_poses(
    maneuver: Maneuver,
    panels: Sequence[tuple[str, SimulationResult]],
    *,
    h: float,
    t_final: float,
    dt: float,
) -> Figure:
    """Plot Fig. 11: TS-FMPC from poses near (a) and far (b) from the path.

    Parameters
    ----------
    maneuver : Maneuver
        The maneuver.
    panels : sequence of (str, SimulationResult)
        Two panels: a title and a batch run from several initial poses.
    h : float
        The prediction time of the runs [s].
    t_final : float
        Their horizon [s].
    dt : float
        Their step [s].

    Returns
    -------
    matplotlib.figure.Figure
        The paths, one panel per group of poses.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    for ax, (title, res) in zip(axes, panels, strict=True):
        plot_path(res, ax=ax, label="robots")
        final = float(np.hypot(res.e[-1, :, 0], res.e[-1, :, 1]).max())
        ax.set_title(f"{title}; largest final error {final:.1e} m")
    fig.suptitle(
        f"Fig. 11: {maneuver.name}, TS-FMPC (h = {h} s) from several initial poses, "
        f"{t_final:g} s, dt = {dt} s"
    )
    return fig
