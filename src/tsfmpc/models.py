"""The unicycle model, the robot-frame tracking error and its dynamics.

Implements Eqs. (2)-(6) of Yang et al. (2022). All functions are vectorized over
leading axes: a pose ``q`` is ``(..., 3)`` = ``(x, y, theta)``, an input ``u`` is
``(..., 2)`` = ``(v, omega)``, an error ``e`` is ``(..., 3)`` =
``(e_x, e_y, e_theta)``. Leading axes broadcast against each other.

References
----------
.. [1] Yang, Guo, Mohammadzadeh, Mosavi, "Taylor Series-Based Fuzzy Model
   Predictive Control for Wheeled Robots", Mathematics 10 (2022) 2498.
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt

from ._kernels import error_components, split
from ._ops import ARRAY
from ._typing import FloatArray
from ._validation import (
    as_components,
    as_finite_array,
    check_positive,
    finite_output,
)

__all__ = [
    "error_dynamics",
    "tracking_error",
    "unicycle",
    "unicycle_from_wheel_speeds",
    "wheel_speeds_from_unicycle",
]

POSE = ("x", "y", "theta")
INPUT = ("v", "omega")
ERROR = ("e_x", "e_y", "e_theta")
WHEELS = ("w_left", "w_right")


@finite_output
def unicycle(t: float, q: npt.ArrayLike, u: npt.ArrayLike) -> FloatArray:
    """Return the time derivative of the pose of a unicycle, Eq. (2).

    Parameters
    ----------
    t : float
        Time in s (unused: the model is time-invariant; kept for the ``(t, q, u)``
        convention of :func:`~tsfmpc.rk4_step` and scipy).
    q : array_like, shape (..., 3)
        Pose ``(x, y, theta)`` in m, m, rad.
    u : array_like, shape (..., 2)
        Input ``(v, omega)`` in m/s, rad/s.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(v cos theta, v sin theta, omega)``.

    Examples
    --------
    >>> unicycle(0.0, [0.0, 0.0, np.pi / 2], [2.0, 0.5]).round(12)
    array([0. , 2. , 0.5])
    """
    q = as_components(q, "q", 3, POSE)
    u = as_components(u, "u", 2, INPUT)
    theta, v, omega = q[..., 2], u[..., 0], u[..., 1]
    return np.stack(
        np.broadcast_arrays(v * np.cos(theta), v * np.sin(theta), omega), -1
    )


@finite_output
def tracking_error(q: npt.ArrayLike, q_ref: npt.ArrayLike) -> FloatArray:
    """Return the tracking error in the robot frame, Eq. (3).

    ``e = R(theta)^T (q_ref - q)``, with ``e_theta`` wrapped to (-pi, pi] (the paper
    does not wrap; without it a pose that differs by a full turn would be told to
    turn back by 2 pi).

    Parameters
    ----------
    q : array_like, shape (..., 3)
        Robot pose ``(x, y, theta)`` in m, m, rad.
    q_ref : array_like, shape (..., 3)
        Reference pose in the same units.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(e_x, e_y, e_theta)``: longitudinal and lateral error in m (robot frame),
        heading error in rad.

    Examples
    --------
    >>> tracking_error([0.0, 0.0, np.pi / 2], [1.0, 0.0, np.pi / 2]).round(12)
    array([ 0., -1.,  0.])
    """
    q = as_components(q, "q", 3, POSE)
    q_ref = as_components(q_ref, "q_ref", 3, POSE)
    e = error_components(*split(q), *split(q_ref), ARRAY)
    return np.stack(np.broadcast_arrays(*e), -1)


@finite_output
def error_dynamics(
    e: npt.ArrayLike,
    u: npt.ArrayLike,
    v_ref: npt.ArrayLike,
    omega_ref: npt.ArrayLike,
) -> FloatArray:
    """Return the time derivative of the tracking error, Eqs. (5)-(6).

    ``e_x' = v_ref cos e_theta - v + e_y omega``,
    ``e_y' = v_ref sin e_theta - e_x omega``,
    ``e_theta' = omega_ref - omega``.

    Parameters
    ----------
    e : array_like, shape (..., 3)
        Tracking error ``(e_x, e_y, e_theta)`` in m, m, rad.
    u : array_like, shape (..., 2)
        Robot input ``(v, omega)`` in m/s, rad/s.
    v_ref : array_like, shape (...)
        Reference speed in m/s.
    omega_ref : array_like, shape (...)
        Reference turn rate in rad/s.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(e_x', e_y', e_theta')``.
    """
    e = as_components(e, "e", 3, ERROR)
    u = as_components(u, "u", 2, INPUT)
    v_ref = as_finite_array(v_ref, "v_ref")
    omega_ref = as_finite_array(omega_ref, "omega_ref")
    ex, ey, eth = split(e)
    v, omega = u[..., 0], u[..., 1]
    de = (
        v_ref * np.cos(eth) - v + ey * omega,
        v_ref * np.sin(eth) - ex * omega,
        omega_ref - omega,
    )
    return np.stack(np.broadcast_arrays(*de), -1)


@finite_output
def wheel_speeds_from_unicycle(
    u: npt.ArrayLike,
    *,
    wheel_radius: float,
    track: float | None = None,
    track_width: float | None = None,
) -> FloatArray:
    """Return the wheel speeds of a differential-drive robot for an input ``u``.

    Inverse of :func:`unicycle_from_wheel_speeds`:
    ``w_left = (v - omega l / 2) / r``, ``w_right = (v + omega l / 2) / r``.

    Parameters
    ----------
    u : array_like, shape (..., 2)
        Input ``(v, omega)`` in m/s, rad/s.
    wheel_radius : float
        Wheel radius ``r`` in m, positive.
    track : float
        Distance ``l`` between the wheels in m, positive (the name
        :class:`~tsfmpc.ActuatorLimits` uses).
    track_width : float, optional
        Deprecated name of `track`.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(w_left, w_right)`` in rad/s.
    """
    u = as_components(u, "u", 2, INPUT)
    r = check_positive(wheel_radius, "wheel_radius")
    half = 0.5 * _track(track, track_width)
    v, omega = u[..., 0], u[..., 1]
    return np.stack(((v - omega * half) / r, (v + omega * half) / r), -1)


@finite_output
def unicycle_from_wheel_speeds(
    w: npt.ArrayLike,
    *,
    wheel_radius: float,
    track: float | None = None,
    track_width: float | None = None,
) -> FloatArray:
    """Return the unicycle input of a differential-drive robot.

    ``v = r (w_right + w_left) / 2``, ``omega = r (w_right - w_left) / l``.

    Parameters
    ----------
    w : array_like, shape (..., 2)
        Wheel speeds ``(w_left, w_right)`` in rad/s.
    wheel_radius : float
        Wheel radius ``r`` in m, positive.
    track : float
        Distance ``l`` between the wheels in m, positive (the name
        :class:`~tsfmpc.ActuatorLimits` uses).
    track_width : float, optional
        Deprecated name of `track`.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(v, omega)`` in m/s, rad/s.
    """
    w = as_components(w, "w", 2, WHEELS)
    r = check_positive(wheel_radius, "wheel_radius")
    l_ = _track(track, track_width)
    w_left, w_right = w[..., 0], w[..., 1]
    return np.stack((0.5 * r * (w_right + w_left), r * (w_right - w_left) / l_), -1)


def _track(track: float | None, track_width: float | None) -> float:
    """Return the validated track, accepting its deprecated name once more."""
    if track_width is not None:
        if track is not None:
            raise TypeError("give `track` only (`track_width` is its deprecated name)")
        warnings.warn(
            "`track_width` is deprecated: pass `track` (as ActuatorLimits does)",
            DeprecationWarning,
            stacklevel=4,  # the caller of the public function (under finite_output)
        )
        track = track_width
    if track is None:
        raise TypeError("missing the keyword argument `track` (wheel distance, m)")
    return check_positive(track, "track")
