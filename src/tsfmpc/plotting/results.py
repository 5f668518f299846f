"""Figures of simulation results (import explicitly: ``from tsfmpc import plotting``).

Every function takes an optional axes, creates a figure only when none is given,
returns the axes and never calls ``plt.show()``. For a batch result, robots are
drawn as separate lines.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from ..simulation import SimulationResult

if TYPE_CHECKING:
    from ..controllers import TSFMPC
    from ..simulation import ActuatorLimits

__all__ = [
    "plot_compensator_activity",
    "plot_errors",
    "plot_inputs",
    "plot_path",
    "plot_positions",
    "zoom_to",
]

REFERENCE_STYLE: dict[str, Any] = {
    "color": "k",
    "lw": 1.0,
    "ls": "--",
    "label": "reference",
    "zorder": 3,
}
ROBOT_STYLE: dict[str, Any] = {"lw": 1.6}


def plot_path(
    result: SimulationResult,
    *,
    ax: Axes | None = None,
    label: str | Sequence[str] = "robot",
    arrows: bool | None = None,
) -> Axes:
    """Plot the robot path and the reference path in the plane.

    Starts are circles (the robot's) and a square (the reference's), ends are
    crosses; arrows along the paths give the direction of travel (a robot
    that backs up and returns on the same line shows both). Results drawn on
    the same axes (`ax`) share one legend entry per label.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure is made if missing.
    label : str or sequence of str, optional
        Legend label of the robot path (of the first robot's for a batch), or
        one label per robot.
    arrows : bool, optional
        Draw direction arrows (default: for up to 10 robots).

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 5), layout="constrained")
    ref = result.q_ref
    ax.plot(ref[:, 0], ref[:, 1], **REFERENCE_STYLE)
    q = result.q.reshape(len(result.t), -1, 3)
    arrows = q.shape[1] <= 10 if arrows is None else arrows
    ax.plot(ref[0, 0], ref[0, 1], "ks", ms=6, mfc="none", label="reference start")
    if arrows:
        _direction_arrows(ax, ref[:, :2], "k", 4)
    labels = [label] + [None] * (q.shape[1] - 1) if isinstance(label, str) else label
    if len(labels) != q.shape[1]:
        raise ValueError(
            f"`label` must be one string or one per robot ({q.shape[1]}), "
            f"got {len(labels)}"
        )
    for i in range(q.shape[1]):
        line = ax.plot(q[:, i, 0], q[:, i, 1], label=labels[i], **ROBOT_STYLE)
        color = line[0].get_color()
        ax.plot(q[0, i, 0], q[0, i, 1], "o", color=color, ms=5, zorder=4)
        ax.plot(q[-1, i, 0], q[-1, i, 1], "x", color=color, ms=7, mew=2, zorder=4)
        if arrows:
            speed = result.u.reshape(len(result.t) - 1, -1, 2)[:, i, 0]
            _direction_arrows(ax, q[:, i, :2], color, 6, speed)
    # one legend entry per marker kind, in the robots' neutral colour
    ax.plot([], [], "o", color="0.4", ms=5, label="start")
    ax.plot([], [], "x", color="0.4", ms=7, mew=2, label="end")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    # below the axes: a path fills its own plane; one entry per label, so that
    # paths drawn on the same axes share the reference and marker entries
    once: dict[str, Any] = {}
    for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
        once.setdefault(text, handle)
    ax.legend(
        once.values(),
        once.keys(),
        loc="upper center",
        bbox_to_anchor=(0.5, -0.12),
        ncols=3,
        fontsize=8,
    )
    return ax


def _direction_arrows(ax: Axes, xy: Any, color: Any, n: int, speed: Any = None) -> None:
    """Draw arrowheads along the path `xy`.

    `n` evenly spaced in arc length, and one on every stretch driven forwards
    or backwards (`speed`), a third of the way in (of the shorter of it and the
    stretch before), so that a robot that backs up and returns on the same
    line shows both ways, at two points.
    """
    step = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    total = float(arc[-1])
    if not np.isfinite(total) or total <= 0:
        return
    where = list(total * (np.arange(n) + 0.5) / n)
    if speed is not None:
        sign = np.sign(speed)
        cuts = np.flatnonzero(np.diff(sign) != 0) + 1
        before = np.inf
        for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, len(sign)], strict=True):
            length = float(arc[hi] - arc[lo])
            if length > 0.01 * total:
                where.append(float(arc[lo]) + min(length, before) / 3)
                before = length
    for s in where:
        k = min(int(np.searchsorted(arc, s)), len(xy) - 2)
        j = k + 1
        while j < len(xy) - 1 and arc[j] - arc[k] < 1e-3 * total:
            j += 1  # a visible span, so that the arrow has a direction
        ax.annotate(
            "",
            xy=tuple(xy[j]),
            xytext=tuple(xy[k]),
            arrowprops={
                "arrowstyle": "-|>",
                "color": color,
                "lw": 0,
                "mutation_scale": 14,
            },
            zorder=5,
        )


def plot_positions(result: SimulationResult, *, axes: Any = None) -> Any:
    """Plot ``x(t)`` and ``y(t)`` of the robot against the reference.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    axes : sequence of 2 Axes, optional
        Axes for x and y; a new figure is made if missing.

    Returns
    -------
    ndarray of Axes, shape (2,)
        The axes.
    """
    axes = _axes(axes, 2)
    q = result.q.reshape(len(result.t), -1, 3)
    for k, (ax, name) in enumerate(zip(axes, ("x", "y"), strict=True)):
        ax.plot(result.t, result.q_ref[:, k], **REFERENCE_STYLE)
        ax.plot(result.t, q[:, :, k], **ROBOT_STYLE)
        ax.set_ylabel(f"{name} [m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(["reference", "robot"], loc="upper right")
    axes[-1].set_xlabel("t [s]")
    return axes


def plot_errors(result: SimulationResult, *, axes: Any = None) -> Any:
    """Plot the tracking errors ``e_x``, ``e_y`` and ``e_theta`` over time.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    axes : sequence of 3 Axes, optional
        Axes for the three errors; a new figure is made if missing.

    Returns
    -------
    ndarray of Axes, shape (3,)
        The axes.
    """
    axes = _axes(axes, 3)
    e = result.e.reshape(len(result.t), -1, 3)
    for k, (ax, name) in enumerate(
        zip(axes, ("$e_x$ [m]", "$e_y$ [m]", r"$e_\theta$ [rad]"), strict=True)
    ):
        ax.plot(result.t, e[:, :, k], **ROBOT_STYLE)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return axes


def plot_inputs(
    result: SimulationResult, *, axes: Any = None, limits: ActuatorLimits | None = None
) -> Any:
    """Plot the commanded ``v`` and ``omega`` against the feed-forward (and limits).

    ``result.u[k]`` is the command held over ``[t[k], t[k+1])`` (zero-order
    hold), so ``u`` has one sample fewer than ``t``; it is drawn as steps.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    axes : sequence of 2 Axes, optional
        Axes for v and omega; a new figure is made if missing.
    limits : ActuatorLimits, optional
        Bounds ``v_max``, ``omega_max`` to draw (those that are set).

    Returns
    -------
    ndarray of Axes, shape (2,)
        The axes.
    """
    axes = _axes(axes, 2)
    u = result.u.reshape(len(result.t) - 1, -1, 2)
    t = result.t[:-1]
    bounds = (None, None) if limits is None else (limits.v_max, limits.omega_max)
    for k, (ax, name, ff, bound) in enumerate(
        zip(
            axes,
            ("v [m/s]", r"$\omega$ [rad/s]"),
            (result.v_ref, result.omega_ref),
            bounds,
            strict=True,
        )
    ):
        lines = ax.step(t, u[:, :, k], where="post", **ROBOT_STYLE)
        lines[0].set_label("command" if u.shape[1] == 1 else "commands")
        ax.plot(result.t, ff, **{**REFERENCE_STYLE, "label": "feed-forward"})
        if bound is not None:
            for sign in (1, -1):
                ax.axhline(
                    sign * bound,
                    color="tab:red",
                    ls=":",
                    lw=1.2,
                    label="limit" if sign == 1 else None,
                )
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    return axes


def zoom_to(axes: Any, t_start: float, series: Any) -> None:
    """Show ``t >= t_start`` on `axes`, the y-range fitted to `series` there.

    Parameters
    ----------
    axes : sequence of Axes
        Axes sharing the time axis, one per series.
    t_start : float
        Start of the window [s].
    series : sequence of (t, values)
        Per axes, the times and the values drawn (any trailing shape).
    """
    for ax, (t, values) in zip(axes, series, strict=True):
        shown = np.asarray(values)[np.asarray(t) >= t_start]
        shown = shown[np.isfinite(shown)]
        lo, hi = (float(shown.min()), float(shown.max())) if shown.size else (-1, 1)
        pad = 0.08 * (hi - lo) + 1e-12
        ax.set_xlim(t_start, float(np.asarray(t)[-1]))
        ax.set_ylim(lo - pad, hi + pad)


def plot_compensator_activity(
    result: SimulationResult, controller: TSFMPC, *, axes: Any = None
) -> Any:
    """Plot what the fuzzy compensator did: error, compensation, set memberships.

    The compensation is recomputed from the poses the controller saw
    (``result.q_measured``); the compensator is static, so this replays it.

    Parameters
    ----------
    result : SimulationResult
        A one-robot record of a run of `controller`.
    controller : TSFMPC
        The controller of that run.
    axes : sequence of 3 Axes, optional
        Axes for the position error, the compensation and the memberships of
        the compensator's inputs in their fuzzy sets (NB ... PB).

    Returns
    -------
    ndarray of Axes, shape (3,)
        The axes.

    Raises
    ------
    ValueError
        For a batch result.
    """
    if result.q.ndim != 2:
        raise ValueError(
            f"`result` must be a one-robot run, got poses of shape {result.q.shape}"
        )
    if axes is None:  # the heat map needs room for its 15 rows
        _, axes = plt.subplots(
            3,
            1,
            figsize=(8, 8.5),
            sharex=True,
            height_ratios=(1, 1, 2.2),
            layout="constrained",
        )
    axes = _axes(axes, 3)
    t = result.t[:-1]
    sample = result.reference[:-1]  # the reference at the control samples
    phi, act = controller.compensation(
        result.q_measured, sample, return_activations=True
    )
    distance = np.hypot(result.e[:, 0], result.e[:, 1])
    axes[0].semilogy(result.t, np.maximum(distance, 1e-9), **ROBOT_STYLE)
    axes[0].set_ylabel("position error [m]")
    axes[1].step(t, phi[:, 0], where="post", label=r"$\phi_1$ [m/s]", **ROBOT_STYLE)
    axes[1].step(t, phi[:, 1], where="post", label=r"$\phi_2$ [rad/s]", **ROBOT_STYLE)
    axes[1].set_ylabel("compensation\n" r"$\phi_1$ [m/s], $\phi_2$ [rad/s]")
    axes[1].legend(loc="upper right")
    for ax in axes[:2]:
        ax.grid(True, alpha=0.3)
    channels = ("$y_1$", "$y_2$", "$e_y$")
    labels = [f"{c} {r}" for c in channels for r in ("NB", "NS", "ZE", "PS", "PB")]
    image = axes[2].imshow(
        act.reshape(len(t), -1).T,
        aspect="auto",
        interpolation="nearest",
        origin="upper",
        extent=(float(t[0]), float(result.t[-1]), len(labels) - 0.5, -0.5),
        cmap="viridis",
        vmin=0.0,
        vmax=1.0,
    )
    axes[2].set_yticks(range(len(labels)), labels, fontsize=8.5)
    axes[2].set_ylabel("membership of the input sets")
    # an inset colorbar keeps the three panels' time axes aligned
    bar = axes[2].inset_axes((1.01, 0.0, 0.015, 1.0))
    axes[2].figure.colorbar(image, cax=bar, label="membership degree [-]")
    axes[-1].set_xlabel("t [s]")
    return axes


def _axes(axes: Any, n: int) -> Any:
    if axes is None:
        _, axes = plt.subplots(
            n, 1, figsize=(7, 1.9 * n + 0.6), sharex=True, layout="constrained"
        )
    axes = np.atleast_1d(np.asarray(axes, dtype=object))
    if axes.shape != (n,):
        raise ValueError(f"`axes` must hold {n} Axes, got {axes.shape}")
    return axes
