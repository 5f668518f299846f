"""Tracking metrics: time-indexed (RMSE, IAE, ISE, energy) and on the path.

Time-indexed metrics judge a trajectory tracker: where the robot is against
where the clock says it should be. A path follower (Regulated Pure Pursuit,
MPPI) has no clock, and is judged on the path: :func:`path_errors` and
:func:`path_metrics` measure the signed cross-track error to the path
polyline, the heading error to its tangent, the along-track lag behind the
timed reference, the time to complete, the length driven, the RMS jerk of the
commands (what Nav2's controller benchmark reports) and success.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._typing import BoolArray, FloatArray
from ._validation import (
    as_finite_array,
    check_finite_float,
    check_positive,
    finite_output,
)
from .angles import wrap_angle
from .polyline import Polyline, polyline_from_reference
from .simulation import SimulationResult

__all__ = [
    "Metrics",
    "PathErrors",
    "PathMetrics",
    "control_energy",
    "iae",
    "ise",
    "path_distance",
    "path_errors",
    "path_metrics",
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


@dataclass(frozen=True)
class PathErrors:
    """Where robots were relative to a path, at every recorded time.

    Attributes
    ----------
    s : ndarray, shape (n_t, N)
        Arc length of the closest point of the path, m.
    cross_track : ndarray, shape (n_t, N)
        Signed distance to the path, m: positive to the left of its direction.
    heading : ndarray, shape (n_t, N)
        Heading minus the path tangent's at the closest point, rad, wrapped.
    """

    s: FloatArray
    cross_track: FloatArray
    heading: FloatArray


def path_errors(q: npt.ArrayLike, path: Any, *, margin: float = 1.5) -> PathErrors:
    """Return the cross-track and heading errors of pose series to a path.

    The closest point is searched, sample after sample, only within the
    length driven since the last one, back along the path, and that length
    plus `margin` ahead: a robot that cuts a U-turn is measured against the
    turn, not against the leg beyond it (which may be nearer), and a robot
    that backs up is measured against the stretch it backs along, not held
    at the furthest point it had reached.

    Parameters
    ----------
    q : array_like, shape (n_t, 3) or (n_t, N, 3)
        Poses over time (a record's ``q``), finite.
    path : Polyline or reference
        The path, or a reference with an end whose path it is
        (:func:`~tsfmpc.polyline.polyline_from_reference`).
    margin : float, optional
        How much further than the length driven the search reaches, m (1.5:
        the window Nav2's path handler searches on a TurtleBot, half its 3 m
        local costmap). Legs of a path closer in arc length than that (the
        two sides of a U-turn are 1 to 2 m apart along it) are told apart
        by the robot's distance to each.

    Returns
    -------
    PathErrors
        Arc length, signed cross-track error and heading error, each
        ``(n_t, N)`` (N = 1 for one robot).
    """
    poly, poses = _path_and_poses(path, q)
    reach = check_positive(margin, "margin")
    n_t, n = poses.shape[:2]
    s = np.empty((n_t, n))
    lateral = np.empty((n_t, n))
    tangent = np.empty((n_t, n))
    first = poly.project(poses[0, :, :2], s_from=np.zeros(n), window=reach)
    s[0], lateral[0], tangent[0] = first.s, first.lateral, first.tangent
    step = np.hypot(*np.diff(poses[..., :2], axis=0).transpose(2, 0, 1))  # (n_t-1, N)
    for k in range(1, n_t):
        # back: what the robot drove, what its closest point moves on the
        # path or outside a curve (inside one it moves faster, v / (1 - k d));
        # ahead, the margin lets the search catch up with a robot off the path
        driven = step[k - 1]
        proj = poly.project(
            poses[k, :, :2],
            s_from=s[k - 1] - driven,
            window=float(2.0 * driven.max()) + reach,
        )
        s[k], lateral[k], tangent[k] = proj.s, proj.lateral, proj.tangent
    heading = wrap_angle(poses[..., 2] - tangent)
    return PathErrors(s=s, cross_track=lateral, heading=heading)


def _path_and_poses(path: Any, q: npt.ArrayLike) -> tuple[Polyline, FloatArray]:
    """Return the path as a polyline and the poses as ``(n_t, N, 3)``, checked."""
    poly = _as_polyline(path)
    poses = as_finite_array(q, "q")
    if poses.ndim not in (2, 3) or poses.shape[-1] != 3:
        raise ValueError(
            f"`q` must have shape (n_t, 3) or (n_t, N, 3), got {poses.shape}"
        )
    return poly, poses.reshape(poses.shape[0], -1, 3)


def path_distance(q: npt.ArrayLike, path: Any) -> FloatArray:
    """Return the distance of pose series to the nearest point of a whole path.

    Unlike :func:`path_errors`, nothing ties a sample to the stretch of path
    the robot was on: it is the plain distance to the path, bounded by the
    distance to any point of it (a timed reference's among them). A robot
    that cuts a U-turn is credited with the far leg when it is near it.

    Parameters
    ----------
    q : array_like, shape (n_t, 3) or (n_t, N, 3)
        Poses over time (a record's ``q``), finite.
    path : Polyline or reference
        The path, or a reference with an end whose path it is.

    Returns
    -------
    ndarray, shape (n_t, N)
        Distance in m (N = 1 for one robot).
    """
    poly, poses = _path_and_poses(path, q)
    out = np.empty(poses.shape[:2])
    for k in range(len(poses)):  # one sample at a time: (N, segments) arrays
        xy = poses[k, :, :2]
        # from the closest point itself: beyond a path's end, on the line of
        # its last segment, the projection's signed lateral error reads 0
        foot = poly.project(xy).point
        out[k] = np.hypot(xy[:, 0] - foot[:, 0], xy[:, 1] - foot[:, 1])
    return out


@dataclass(frozen=True)
class PathMetrics:
    """A run judged on its path: one entry per robot.

    Attributes
    ----------
    t_start : float
        Start of the window of the error statistics, s.
    rms_cross_track : ndarray, shape (N,)
        RMS cross-track error over the window, m.
    max_cross_track : ndarray, shape (N,)
        Largest ``|cross-track error|`` over the window, m.
    rms_heading : ndarray, shape (N,)
        RMS heading error to the path tangent over the window, rad.
    lag : ndarray, shape (N,)
        RMS along-track lag behind the timed reference over the window, m
        (the reference's arc length minus the robot's; positive: behind).
    time_to_complete : ndarray, shape (N,)
        First time within `goal_tolerance` of the path's end, s (inf: never).
    path_length : ndarray, shape (N,)
        Length driven over the whole run, m.
    rms_linear_jerk, rms_angular_jerk : ndarray, shape (N,)
        RMS of the second difference of the commanded ``v`` and ``omega``
        on the record's grid over its step squared, m/s^3 and rad/s^3.
    success : ndarray of bool, shape (N,)
        The run went on to its end (no robot stopped) and the robot reached
        the goal within `goal_tolerance` by the end.
    """

    t_start: float
    rms_cross_track: FloatArray
    max_cross_track: FloatArray
    rms_heading: FloatArray
    lag: FloatArray
    time_to_complete: FloatArray
    path_length: FloatArray
    rms_linear_jerk: FloatArray
    rms_angular_jerk: FloatArray
    success: BoolArray


def path_metrics(
    result: SimulationResult,
    path: Any,
    *,
    goal_tolerance: float = 0.25,
    path_length_tolerance: float = 1.0,
    t_start: float = 0.0,
) -> PathMetrics:
    """Return the path metrics of a run (one entry per robot).

    Parameters
    ----------
    result : SimulationResult
        A simulation record (one robot or a batch); robots that were stopped
        get NaN errors, ``inf`` time and ``success = False``.
    path : Polyline or reference
        The path the robots were to follow (a reference with an end: its
        path).
    goal_tolerance : float, optional
        Distance to the path's end that counts as arrived, m (0.25: Nav2's
        ``xy_goal_tolerance`` in its TurtleBot configuration).
    path_length_tolerance : float, optional
        The goal counts only with at most this much of the path left (m;
        Nav2's goal checker's 1.0): a lap that ends where it starts is not
        completed at its start.
    t_start : float, optional
        Start of the window of the error statistics, s.

    Returns
    -------
    PathMetrics
        Cross-track, heading, lag, completion, length, jerk and success.

    Raises
    ------
    ValueError
        If the window holds no sample.
    """
    poly = _as_polyline(path)
    tol = check_positive(goal_tolerance, "goal_tolerance")
    left = check_positive(path_length_tolerance, "path_length_tolerance")
    t0 = check_finite_float(t_start, "t_start")
    t = result.t
    window = t >= t0 - 1e-12
    if not window.any():
        raise ValueError(
            f"`t_start` must leave samples in the window, got {t0} > t_end = {t[-1]}"
        )
    q = result.q.reshape(len(t), -1, 3)
    n = q.shape[1]
    ok = np.broadcast_to(np.asarray(result.success, dtype=bool), (n,)).copy()
    ok &= np.isfinite(q).all(axis=(0, 2))
    nan = np.full(n, np.nan)
    out = {name: nan.copy() for name in ("rms", "max", "heading", "lag", "length")}
    jerk_v, jerk_w = nan.copy(), nan.copy()
    completed = np.full(n, np.inf)
    if ok.any():
        qs = q[:, ok]
        err = path_errors(qs, poly)
        ref_s = path_errors(result.q_ref.reshape(len(t), -1, 3)[:, :1], poly).s
        ct, hd = err.cross_track[window], err.heading[window]
        out["rms"][ok] = np.sqrt(np.mean(ct**2, axis=0))
        out["max"][ok] = np.abs(ct).max(axis=0)
        out["heading"][ok] = np.sqrt(np.mean(hd**2, axis=0))
        out["lag"][ok] = np.sqrt(np.mean((ref_s - err.s)[window] ** 2, axis=0))
        out["length"][ok] = np.hypot(
            *np.diff(qs[..., :2], axis=0).transpose(2, 0, 1)
        ).sum(0)
        near = np.hypot(*(qs[..., :2] - poly.goal).transpose(2, 0, 1)) <= tol
        arrived = near & (poly.length - err.s <= left)
        first = np.argmax(arrived, axis=0)
        completed[ok] = np.where(arrived.any(axis=0), t[first], np.inf)
        u = result.u.reshape(len(t) - 1, -1, 2)[:, ok]
        if len(u) >= 3:
            dt = float(np.mean(np.diff(t)))
            jerk = np.diff(u, n=2, axis=0) / dt**2
            jerk_v[ok] = np.sqrt(np.mean(jerk[..., 0] ** 2, axis=0))
            jerk_w[ok] = np.sqrt(np.mean(jerk[..., 1] ** 2, axis=0))
    return PathMetrics(
        t_start=t0,
        rms_cross_track=out["rms"],
        max_cross_track=out["max"],
        rms_heading=out["heading"],
        lag=out["lag"],
        time_to_complete=completed,
        path_length=out["length"],
        rms_linear_jerk=jerk_v,
        rms_angular_jerk=jerk_w,
        success=ok & np.isfinite(completed),
    )


def _as_polyline(path: Any) -> Polyline:
    if isinstance(path, Polyline):
        return path
    if callable(path):
        return polyline_from_reference(path)
    raise TypeError(
        f"`path` must be a Polyline or a reference with an end, got {path!r}"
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
