"""Figures of the paper's reproduction (:mod:`tsfmpc.paper`): Figs. 4-11 and extras.

Every function draws new figures from runs made by :func:`tsfmpc.paper.reproduce`
and returns them; ``reproduce`` saves them with the run's metadata. None calls
``plt.show()``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import matplotlib.pyplot as plt
import numpy as np

from .results import (
    REFERENCE_STYLE,
    plot_compensator_activity,
    plot_errors,
    plot_inputs,
    plot_path,
    plot_positions,
    zoom_to,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..controllers import TSFMPC
    from ..paper import Maneuver
    from ..simulation import SimulationResult

__all__ = [
    "plot_activity",
    "plot_h_sweep",
    "plot_initial_poses",
    "plot_maneuver",
    "plot_maneuver_inputs",
]


def plot_maneuver(
    maneuver: Maneuver, result: SimulationResult, h: float, *, t_steady: float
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
    t_steady : float
        Start of the steady state [s]: the errors' right column shows
        ``t >= t_steady`` at its own scale.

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
    path.set_title(
        f"Fig. {f_path}: {maneuver.name}, path (TS-FMPC)\narrows: direction of travel",
        fontsize=10,
    )
    note = _unbounded_start(result)
    if note is not None:  # on the figures that show the jump
        for ax, sep in ((positions[0], " "), (path, "\n")):
            ax.set_title(f"{ax.get_title()}\n{sep.join(note)}", fontsize=9)
    fig, axes = plt.subplots(
        3, 2, figsize=(11, 6.6), sharex="col", layout="constrained"
    )
    plot_errors(result, axes=axes[:, 0])
    plot_errors(result, axes=axes[:, 1])
    e = result.e.reshape(len(result.t), -1, 3)
    zoom_to(axes[:, 1], t_steady, [(result.t, e[..., k]) for k in range(3)])
    axes[0, 0].set_title("whole run")
    axes[0, 1].set_title(f"steady state, t >= {t_steady:g} s (own scale)")
    fig.suptitle(f"Fig. {f_err}: {maneuver.name}, tracking errors (TS-FMPC)")
    return positions[0].figure, cast("Figure", path.figure), fig


def plot_maneuver_inputs(
    maneuver: Maneuver, result: SimulationResult, h: float, *, t_steady: float
) -> Figure:
    """Plot the figure the paper lacks: the commanded ``v`` and ``omega``.

    Parameters
    ----------
    maneuver : Maneuver
        The maneuver.
    result : SimulationResult
        Its TS-FMPC run.
    h : float
        The prediction time of that run [s].
    t_steady : float
        Start of the steady state [s], shown at its own scale on the right.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the whole run on a symmetric log scale (the transient's commands
        are far above the feed-forward); right: the steady state.
    """
    fig, axes = plt.subplots(2, 2, figsize=(11, 5), sharex="col", layout="constrained")
    plot_inputs(result, axes=axes[:, 0])
    plot_inputs(result, axes=axes[:, 1])
    for ax in axes[:, 0]:
        ax.set_yscale("symlog", linthresh=1.0)
    u = result.u.reshape(len(result.t) - 1, -1, 2)
    t = result.t[:-1]
    zoom_to(axes[:, 1], t_steady, [(t, u[..., k]) for k in range(2)])
    peak_v, peak_w = np.abs(u[..., 0]).max(), np.abs(u[..., 1]).max()
    axes[0, 0].set_title(
        f"whole run (symmetric log scale); largest |v| {peak_v:.3g} m/s, "
        f"|omega| {peak_w:.3g} rad/s",
        fontsize=9,
    )
    axes[0, 1].set_title(f"steady state, t >= {t_steady:g} s", fontsize=9)
    fig.suptitle(
        f"{maneuver.name}: commanded inputs against the feed-forward "
        f"(TS-FMPC, h = {h} s, with pose noise)"
    )
    return fig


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
    """Plot Fig. 7 (or its maneuver-2 twin): heading error and inputs against h.

    Parameters
    ----------
    maneuver : Maneuver
        The maneuver.
    runs : mapping of float to SimulationResult
        TaylorMPC runs by their prediction time ``h`` [s].

    Returns
    -------
    matplotlib.figure.Figure
        ``|e_theta|`` on a log scale, ``v`` and ``omega`` on symmetric log
        scales with the feed-forward, one line per ``h``.
    """
    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, layout="constrained")
    first = next(iter(runs.values()))
    for h, res in runs.items():
        label = f"h = {h} s"
        # |e_theta| floored at 1e-6 rad: its zero crossings would fill the axis
        axes[0].semilogy(res.t, np.maximum(np.abs(res.e[:, 2]), 1e-6), label=label)
        axes[1].step(res.t[:-1], res.u[:, 0], where="post")
        axes[2].step(res.t[:-1], res.u[:, 1], where="post")
    for ax, ff in zip(axes[1:], (first.v_ref, first.omega_ref), strict=True):
        ax.plot(first.t, ff, **{**REFERENCE_STYLE, "label": "feed-forward"})
    axes[1].set_yscale("symlog", linthresh=1.0)  # transient commands >> feed-forward
    axes[0].set_ylim(1e-6, None)
    axes[0].set_ylabel(r"$|e_\theta|$ [rad]")
    axes[1].set_ylabel("v [m/s] (symmetric log)")
    axes[2].set_ylabel(r"$\omega$ [rad/s]")
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right", ncols=4)
    axes[1].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"{maneuver.name}: heading error and commanded inputs for several h\n"
        "(TaylorMPC, no noise; a line per h, the feed-forward dashed)"
    )
    return fig


def plot_initial_poses(
    maneuver: Maneuver,
    panels: Sequence[tuple[str, SimulationResult, Sequence[Sequence[float]]]],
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
    panels : sequence of (str, SimulationResult, poses)
        Two panels: a title, a batch run from several initial poses and those
        poses' offsets ``(dx, dy, dtheta)`` from the reference's start (the
        legend's labels, as in the table of ``fig11_initial_poses.md``).
    h : float
        The prediction time of the runs [s].
    t_final : float
        Their horizon [s].
    dt : float
        Their step [s].

    Returns
    -------
    matplotlib.figure.Figure
        The paths, one panel per group of poses; the first panel is zoomed
        on the transients (wherever a robot is more than 1 cm off; the
        reference runs on beyond it).
    """
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), layout="constrained")
    for n, (ax, (title, res, poses)) in enumerate(zip(axes, panels, strict=True)):
        # as the table of fig11_initial_poses.md writes them
        labels = [f"({p[0]:g}, {p[1]:g}, {p[2]:.3g})" for p in poses]
        plot_path(res, ax=ax, label=labels)
        final = float(np.hypot(res.e[-1, :, 0], res.e[-1, :, 1]).max())
        if n == 0:  # zoom on the transients: where a robot is > 1 cm off
            off = np.hypot(res.e[..., 0], res.e[..., 1]) > 1e-2
            off[0] = True  # and every start
            early = res.q[..., :2][off]
            lo, hi = early.min(axis=0) - 0.5, early.max(axis=0) + 0.5
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal", adjustable="box")  # keep the zoom's limits
            _inset_around(ax, res.q[0, :, :2], margin=1.0)
        ax.legend(
            fontsize=7,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.1),
            ncols=3,
            title="initial offset (dx [m], dy [m], dtheta [rad]) from the "
            "reference's start, as in fig11_initial_poses.md",
            title_fontsize=7,
        )
        ax.set_title(
            f"{title}\nlargest final distance {final:.1e} m (TS-FMPC)", fontsize=10
        )
    fig.suptitle(
        f"Fig. 11: {maneuver.name}, TS-FMPC (h = {h} s, no noise) from several "
        f"initial poses, {t_final:g} s, dt = {dt} s"
    )
    return fig


def _unbounded_start(result: SimulationResult) -> tuple[str, str] | None:
    """Return a note, in two parts, on the run's first burst of speed.

    A burst: commanded ``|v|`` above twice the reference's largest speed (the
    paper's law has no input bound). None when the run has none.
    """
    v = np.abs(result.u.reshape(len(result.t) - 1, -1, 2)[:, 0, 0])
    fast = v > 2.0 * float(np.abs(result.v_ref).max())
    if not fast.any():
        return None
    first = int(np.argmax(fast))
    last = len(v) if fast[first:].all() else first + int(np.argmin(fast[first:]))
    q = result.q.reshape(len(result.t), -1, 3)[:, 0, :2]
    jump = float(np.hypot(*(q[last] - q[first])))
    t0, t1 = float(result.t[first]), float(result.t[last])
    when = f"the first {t1:.2g} s" if first == 0 else f"{t1 - t0:.2g} s from {t0:g} s"
    return (
        f"no input bound (as in the paper): the robot jumps {jump:.3g} m",
        f"in {when}, |v| up to {v.max():.3g} m/s",
    )


def _inset_around(ax: Any, points: Any, *, margin: float) -> None:
    """Repeat the lines of `ax` in an inset zoomed on `points` (lower left)."""
    inset = ax.inset_axes((0.1, 0.05, 0.45, 0.45))
    for line in ax.get_lines():
        inset.plot(
            line.get_xdata(),
            line.get_ydata(),
            color=line.get_color(),
            ls=line.get_linestyle(),
            lw=line.get_linewidth(),
            marker=line.get_marker(),
            ms=line.get_markersize(),
            mfc=line.get_markerfacecolor(),
            mew=line.get_markeredgewidth(),
        )
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    inset.set_xlim(lo[0], hi[0])
    inset.set_ylim(lo[1], hi[1])
    inset.set_aspect("equal", adjustable="box")
    inset.tick_params(labelsize=7)
    inset.set_title(f"the starts and {margin:g} m around them", fontsize=7)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")
