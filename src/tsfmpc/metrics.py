"""Tracking metrics: RMSE, IAE, ISE, control energy and a summary."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ._typing import FloatArray
from ._validation import (
    as_finite_array,
    check_finite_float,
    check_positive,
    finite_output,
)
from .simulation import SimulationResult

__all__ = [
    "Metrics",
    "control_energy",
    "iae",
    "ise",
    "rmse",
    "summarize",
    "time_to_tube",
]


@finite_output
def rmse(e: npt.ArrayLike, *, axis: int = 0) -> FloatArray:
    """Return the root-mean-square of `e` along `axis`.

    Parameters
    ----------
    e : array_like
        Samples, e.g. errors ``(n_t, ..., k)``.
    axis : int, optional
        The time axis.

    Returns
    -------
    ndarray
        ``sqrt(mean(e^2, axis))``.

    Examples
    --------
    >>> rmse([3.0, -3.0, 3.0])
    array(3.)
    """
    e = as_finite_array(e, "e")
    if e.ndim == 0 or e.shape[axis] == 0:
        raise ValueError(f"`e` must hold at least one sample along axis {axis}")
    return np.asarray(np.sqrt(np.mean(e**2, axis=axis)))


@finite_output
def iae(t: npt.ArrayLike, e: npt.ArrayLike) -> FloatArray:
    """Return the integral of ``|e|`` over time (trapezoidal rule).

    Parameters
    ----------
    t : array_like, shape (n_t,)
        Times in s, increasing.
    e : array_like, shape (n_t, ...)
        Samples.

    Returns
    -------
    ndarray, shape (...)
        ``int |e| dt``.
    """
    t, e = _time_series(t, e)
    return np.asarray(np.trapezoid(np.abs(e), t, axis=0))


@finite_output
def ise(t: npt.ArrayLike, e: npt.ArrayLike) -> FloatArray:
    """Return the integral of ``e^2`` over time (trapezoidal rule).

    Parameters
    ----------
    t : array_like, shape (n_t,)
        Times in s, increasing.
    e : array_like, shape (n_t, ...)
        Samples.

    Returns
    -------
    ndarray, shape (...)
        ``int e^2 dt``.
    """
    t, e = _time_series(t, e)
    return np.asarray(np.trapezoid(e**2, t, axis=0))


@finite_output
def control_energy(result: SimulationResult) -> FloatArray:
    """Return ``int (v^2 + omega^2) dt`` of the held input.

    Parameters
    ----------
    result : SimulationResult
        A simulation record; the held input is piecewise constant: ``u[k]``
        acts over ``[t[k], t[k+1])``, so ``u`` has one sample fewer than ``t``.

    Returns
    -------
    ndarray, shape (...)
        Energy in (m/s)^2 s + (rad/s)^2 s, per robot.
    """
    dt = np.diff(result.t).reshape((-1,) + (1,) * (result.u.ndim - 2))
    return np.asarray(np.sum((result.u**2).sum(axis=-1) * dt, axis=0))


def time_to_tube(result: SimulationResult, *, radius: float) -> FloatArray:
    """Return the first time after which the position error stays below `radius`.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    radius : float
        Tube radius in m, positive.

    Returns
    -------
    ndarray, shape (...)
        Time in s; ``inf`` where the robot is outside the tube at the end.
    """
    r = check_positive(radius, "radius")
    dist = np.hypot(result.e[..., 0], result.e[..., 1])
    outside = dist >= r
    # index of the last sample outside the tube, per robot
    rev = outside[::-1]
    any_out = rev.any(axis=0)
    last_out = len(result.t) - 1 - np.argmax(rev, axis=0)
    t_next = np.append(result.t, np.inf)[np.minimum(last_out + 1, len(result.t))]
    times = np.where(any_out, t_next, result.t[0])
    times = np.where(outside[-1], np.inf, times)
    return np.asarray(times, dtype=np.float64)


@dataclass(frozen=True)
class Metrics:
    """Summary of a run over ``t >= t_start``: floats for one robot, arrays per robot.

    Attributes
    ----------
    t_start : float
        Start of the window in s.
    rmse_position : float or ndarray, shape (N,)
        RMSE of the position error ``sqrt(e_x^2 + e_y^2)`` in m.
    rmse_e : ndarray, shape (3,) or (N, 3)
        RMSE of ``e_x``, ``e_y`` (m) and ``e_theta`` (rad).
    max_position_error : float or ndarray, shape (N,)
        Largest position error in the window, m.
    iae_position : float or ndarray, shape (N,)
        Integral of the position error in m s.
    control_energy : float or ndarray, shape (N,)
        ``int (v^2 + omega^2) dt`` over the whole run, in (m/s)^2 s +
        (rad/s)^2 s.
    """

    t_start: float
    rmse_position: float | FloatArray
    rmse_e: FloatArray
    max_position_error: float | FloatArray
    iae_position: float | FloatArray
    control_energy: float | FloatArray


def summarize(result: SimulationResult, *, t_start: float = 0.0) -> Metrics:
    """Return the metrics of `result` over the window ``t >= t_start``.

    Parameters
    ----------
    result : SimulationResult
        A simulation record.
    t_start : float, optional
        Start of the window in s (e.g. after the transient).

    Returns
    -------
    Metrics
        RMSE, worst and integrated errors, control energy.

    Raises
    ------
    ValueError
        If the window holds no sample, or the result has stopped robots
        (their rows are NaN: summarize ``result.select(result.success)``).
    """
    t0 = check_finite_float(t_start, "t_start")
    if not result.all_succeeded:
        raise ValueError(
            f"`result` has robots that were stopped ({result.failed_robots[:10]}): "
            "their record ends at the stop; summarize "
            "result.select(result.success) for the others"
        )
    window = result.t >= t0 - 1e-12
    if not window.any():
        raise ValueError(
            f"`t_start` must leave samples in the window, got {t0} > "
            f"t_end = {result.t[-1]}"
        )
    e = result.e[window]
    dist = np.hypot(e[..., 0], e[..., 1])
    return Metrics(
        t_start=t0,
        rmse_position=_plain(rmse(dist)),
        rmse_e=rmse(e),
        max_position_error=_plain(np.asarray(dist.max(axis=0))),
        iae_position=_plain(
            iae(result.t[window], dist)
            if window.sum() > 1
            else np.zeros(dist.shape[1:])
        ),
        control_energy=_plain(control_energy(result)),
    )


def _plain(value: FloatArray) -> float | FloatArray:
    """Return a plain float for one robot (0-d), the array for a batch."""
    return float(value) if np.ndim(value) == 0 else value


def _time_series(t: npt.ArrayLike, e: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    t = as_finite_array(t, "t")
    e = as_finite_array(e, "e")
    if t.ndim == 1 and np.any(np.diff(t) <= 0.0):
        raise ValueError(f"`t` must be increasing, got {t[:5].tolist()}...")
    if t.ndim != 1 or e.ndim == 0 or e.shape[0] != t.shape[0]:
        raise ValueError(
            f"`e` must have shape (n_t, ...) with n_t = len(t) = {t.shape}, "
            f"got {e.shape}"
        )
    return t, e
