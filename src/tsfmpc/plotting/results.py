"""Figures of simulation results (import explicitly: ``from tsfmpc import plotting``).

Every function takes an optional axes, creates a figure only when none is given,
returns the axes and never calls ``plt.show()``. For a batch result, robots are
drawn as separate lines.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from ..simulation import SimulationResult

if TYPE_CHECKING:
    from ..controllers import TSFMPC

__all__ = [
    "plot_compensator_activity",
    "plot_errors",
    "plot_inputs",
    "plot_path",
    "plot_positions",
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
    result: SimulationResult, *, ax: Axes | None = None, label: str = "robot"
) -> Axes:
    """Plot the robot path and the reference path in the plane.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure is made if missing.
    label : str, optional
        Legend label of the robot path.

    Returns
    -------
    matplotlib.axes.Axes
        The axes.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 5), layout="constrained")
    ax.plot(result.q_ref[:, 0], result.q_ref[:, 1], **REFERENCE_STYLE)
    q = result.q.reshape(len(result.t), -1, 3)
    for i in range(q.shape[1]):
        line = ax.plot(
            q[:, i, 0], q[:, i, 1], label=label if i == 0 else None, **ROBOT_STYLE
        )
        ax.plot(q[0, i, 0], q[0, i, 1], "o", color=line[0].get_color(), ms=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return ax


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


def plot_inputs(result: SimulationResult, *, axes: Any = None) -> Any:
    """Plot the held inputs ``v`` and ``omega`` with the feed-forward.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    axes : sequence of 2 Axes, optional
        Axes for v and omega; a new figure is made if missing.

    Returns
    -------
    ndarray of Axes, shape (2,)
        The axes.
    """
    axes = _axes(axes, 2)
    u = result.u.reshape(len(result.t) - 1, -1, 2)
    t = result.t[:-1]
    for k, (ax, name, ff) in enumerate(
        zip(
            axes,
            ("v [m/s]", r"$\omega$ [rad/s]"),
            (result.v_ref, result.omega_ref),
            strict=True,
        )
    ):
        ax.plot(result.t, ff, **REFERENCE_STYLE)
        ax.step(t, u[:, :, k], where="post", **ROBOT_STYLE)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return axes


def plot_compensator_activity(
    result: SimulationResult, controller: TSFMPC, *, axes: Any = None
) -> Any:
    """Plot what the fuzzy compensator did: error, compensation, rule activity.

    The compensation is recomputed from the poses the controller saw
    (``result.q_measured``); the compensator is static, so this replays it.

    Parameters
    ----------
    result : SimulationResult
        A one-robot record of a run of `controller`.
    controller : TSFMPC
        The controller of that run.
    axes : sequence of 3 Axes, optional
        Axes for the position error, the compensation and the activations.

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
    axes[1].set_ylabel("compensation")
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
    axes[2].set_yticks(range(len(labels)), labels, fontsize=7)
    axes[2].set_ylabel("rule")
    # an inset colorbar keeps the three panels' time axes aligned
    bar = axes[2].inset_axes((1.01, 0.0, 0.015, 1.0))
    axes[2].figure.colorbar(image, cax=bar, label="activation")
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
