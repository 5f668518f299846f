"""Reference trajectories with analytic feed-forward.

A reference is a callable of time returning a :class:`ReferenceSample`: the
pose ``q_ref = (x_r, y_r, theta_r)``, the speed ``v_ref`` and the turn rate
``omega_ref``. They follow from a planar curve ``(x_r(t), y_r(t))`` and its first
two time derivatives::

    theta_r = atan2(y_r', x_r'),  v_r = |(x_r', y_r')|,
    omega_r = (x_r' y_r'' - y_r' x_r'') / (x_r'^2 + y_r'^2).

Where the speed vanishes the heading is undefined: evaluating a reference there
raises ``ValueError`` instead of returning NaN.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from ._ops import ARRAY, SCALAR, Ops
from ._typing import FloatArray
from ._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
)
from ._workload import past_end
from .protocols import ReferencePoint, ReferenceSample, new_point

__all__ = [
    "ReferencePoint",
    "ReferenceSample",
    "ReferenceTrajectory",
    "SpinReference",
    "circle",
    "figure_eight",
    "from_curve",
    "from_timed_points",
    "from_waypoints",
    "limacon",
    "line",
    "spin",
]

CurveFunction = Callable[[FloatArray], FloatArray]
#: ``kernel(t, ops) -> (x, y, x', y', x'', y'')``: a curve and its derivatives
#: written once on components, for a float (``SCALAR``) or an array (``ARRAY``).
CurveKernel = Callable[[Any, Ops], tuple[Any, Any, Any, Any, Any, Any]]

#: Below this speed (m/s) the heading ``atan2(y', x')`` is refused as undefined.
MIN_SPEED = 1e-9


@dataclass(frozen=True)
class ReferenceTrajectory:
    """A reference built from a planar curve and its first two derivatives.

    Parameters
    ----------
    position : callable
        ``position(t) -> (..., 2)``: ``(x_r, y_r)`` in m for times ``t (...)``.
    velocity : callable
        ``velocity(t) -> (..., 2)``: the time derivative of `position`, m/s.
    acceleration : callable
        ``acceleration(t) -> (..., 2)``: the second derivative, m/s^2.
    name : str
        A short label used in plots and result metadata.
    params : dict
        The parameters that define the curve (metadata only).
    t_max : float, optional
        The end of the time domain, if the curve has one; evaluating later
        times raises ``ValueError``.

    Examples
    --------
    >>> ref = figure_eight()
    >>> sample = ref(0.0)
    >>> sample.q.round(4)
    array([0.    , 0.    , 1.1071])
    """

    position: CurveFunction
    velocity: CurveFunction
    acceleration: CurveFunction
    name: str = "curve"
    params: dict[str, Any] = field(default_factory=dict)
    t_max: float | None = None
    #: The built-ins' curve as one kernel (see :func:`_from_kernel`): both the
    #: array path and the float path of :meth:`evaluate_one` run it.
    kernel: CurveKernel | None = field(default=None, repr=False, compare=False)

    def __reduce__(self) -> Any:
        """Pickle a built-in reference by its builder and parameters.

        The analytic curves are closures, which pickle cannot carry; the
        built-ins (figure-eight, limacon, circle, line) are rebuilt from their
        name and `params` instead, so that they reach process pools.
        """
        if self.name in _BUILDERS:
            return (_rebuild, (self.name, dict(self.params)))
        raise TypeError(
            f"reference {self.name!r} cannot be pickled: only the built-in "
            f"{sorted(_BUILDERS)} can (build it inside the worker instead)"
        )

    def __call__(self, t: npt.ArrayLike, /) -> ReferenceSample:
        """Evaluate the reference at time(s) `t`.

        Parameters
        ----------
        t : array_like, shape (...)
            Time(s) in s.

        Returns
        -------
        ReferenceSample
            Pose ``(..., 3)``, speed ``(...)`` and turn rate ``(...)``.

        Raises
        ------
        ValueError
            If `t` is non-finite, beyond `t_max`, or where the speed vanishes.
        """
        one_t = t if type(t) is float else one_time(t)  # (a float: the usual call)
        if one_t is not None:
            one = self._sample_one(one_t)
            if one is not None:
                return one
        t = as_finite_array(t, "t")
        try:
            with np.errstate(all="ignore"):  # overflow is caught by _check_sample
                return self._evaluate(t)
        except OverflowError:
            raise ValueError(
                f"reference {self.name!r} overflows floating point at these times "
                "(its parameters are beyond a physical scale)"
            ) from None

    def evaluate_one(self, t: float, /) -> ReferencePoint:
        """Return the reference at one time `t` (s) as floats.

        The same curve as :meth:`__call__` (equal to round-off), on Python
        floats: a few microseconds for the built-ins, for a robot's loop.

        Raises
        ------
        ValueError
            As :meth:`__call__`.
        """
        if self.kernel is None:  # a user curve: its own (array) functions
            return point_of(self(t))
        t = float(t)
        if not math.isfinite(t) or (self.t_max is not None and past_end(t, self.t_max)):
            return point_of(self(t))  # raises the array path's message
        try:
            x, y, dx, dy, ddx, ddy = self.kernel(t, SCALAR)
            speed = math.hypot(dx, dy)
            omega = (dx * ddy - dy * ddx) / (speed * speed)
        except (OverflowError, ZeroDivisionError, ValueError):
            return point_of(self(t))  # raises the array path's message
        if not (speed >= MIN_SPEED and math.isfinite(x + y + omega)):
            return point_of(self(t))  # raises the array path's message
        return new_point((x, y, math.atan2(dy, dx), speed, omega))

    def _sample_one(self, t: float) -> ReferenceSample | None:
        """Return the sample at one time `t` on floats, or None (array path).

        The array path's arithmetic (the kernel's, numpy's ``hypot`` and
        ``arctan2``) on floats, with its checks; None wherever one of them
        fails, so that the array path raises its message.
        """
        if self.kernel is None or not math.isfinite(t):
            return None
        if self.t_max is not None and t > self.t_max:
            return None
        try:
            x, y, dx, dy, ddx, ddy = self.kernel(t, SCALAR)
        except (OverflowError, ValueError, ZeroDivisionError):
            return None
        return curve_sample(t, x, y, dx, dy, ddx, ddy)

    def _evaluate(self, t: FloatArray) -> ReferenceSample:
        if self.t_max is not None and t.size and past_end(float(t.max()), self.t_max):
            raise ValueError(
                f"`t` must be <= t_max = {self.t_max} for reference "
                f"{self.name!r}, got {float(t.max())}"
            )
        if self.kernel is not None:
            x, y, dx, dy, ddx, ddy = self.kernel(t, ARRAY)
            p = np.stack(np.broadcast_arrays(x, y), -1)
            dp = np.stack(np.broadcast_arrays(dx, dy), -1)
            ddp = np.stack(np.broadcast_arrays(ddx, ddy), -1)
        else:
            p = self._curve(self.position, t, "position")
            dp = self._curve(self.velocity, t, "velocity")
            ddp = self._curve(self.acceleration, t, "acceleration")
        speed = np.hypot(dp[..., 0], dp[..., 1])
        if speed.size and float(speed.min()) < MIN_SPEED:
            where = float(np.broadcast_to(t, speed.shape).flat[int(np.argmin(speed))])
            raise ValueError(
                f"reference {self.name!r} has speed below {MIN_SPEED} m/s at "
                f"t = {where}: its heading atan2(y', x') is undefined there"
            )
        theta = np.arctan2(dp[..., 1], dp[..., 0])
        omega = (dp[..., 0] * ddp[..., 1] - dp[..., 1] * ddp[..., 0]) / speed**2
        q = np.stack((p[..., 0], p[..., 1], theta), -1)
        _check_sample(self.name, t, q, speed, omega)
        return ReferenceSample.trusted(t, q, speed, omega)

    def _curve(self, f: CurveFunction, t: FloatArray, what: str) -> FloatArray:
        out = np.asarray(f(t), dtype=np.float64)
        if out.shape != (*t.shape, 2):
            raise ValueError(
                f"the {what} of reference {self.name!r} must return shape "
                f"{(*t.shape, 2)} for t of shape {t.shape}, got {out.shape}"
            )
        if not np.isfinite(out).all():
            raise ValueError(f"the {what} of reference {self.name!r} is not finite")
        return out


def figure_eight(
    *, amplitude: float = 3.0, period: float = 2.0 * math.pi
) -> ReferenceTrajectory:
    """Return the figure-eight of maneuver 1, Eq. (27).

    ``x_r = a sin(w t)``, ``y_r = a sin(2 w t)`` with ``w = 2 pi / period``; the
    paper's curve is ``a = 3``, ``period = 2 pi``, starting at
    ``(0, 0, atan 2) = (0, 0, 1.1071)``. A longer `period` slows the curve down
    (for robots with low speed limits) without changing its shape.

    Parameters
    ----------
    amplitude : float, optional
        ``a`` in m, positive.
    period : float, optional
        Time for one full figure-eight in s, positive.

    Returns
    -------
    ReferenceTrajectory
        The reference.
    """
    a = check_positive(amplitude, "amplitude")
    w = 2.0 * math.pi / check_positive(period, "period")

    # the constant factors once (each the product it was in the kernel, so
    # the same floats): x'' = -a w^2 sin(w t) is (-(a w) w) sin(w t)
    aw = a * w
    aww = aw * w
    w2, aw2, neg_aww, neg4_aww = 2 * w, 2 * aw, -aww, -4 * aww

    def kernel(t: Any, ops: Ops) -> tuple[Any, ...]:
        wt, w2t = w * t, w2 * t
        s1, c1, s2, c2 = ops.sin(wt), ops.cos(wt), ops.sin(w2t), ops.cos(w2t)
        return a * s1, a * s2, aw * c1, aw2 * c2, neg_aww * s1, neg4_aww * s2

    return _from_kernel(
        kernel, "figure_eight", {"amplitude": a, "period": 2.0 * math.pi / w}
    )


def limacon(
    *,
    radius: float = 20.0,
    modulation: float = 15.0,
    rate: float = 0.2,
) -> ReferenceTrajectory:
    """Return the limacon of maneuver 2, Eq. (28) with brackets restored.

    ``x_r = (R + b cos(c t)) cos(c t) - (R + b)``,
    ``y_r = (R + b cos(c t)) sin(c t)``; the paper's curve is ``R = 20``,
    ``b = 15``, ``c = 0.2``, starting at ``(0, 0, pi/2)``. The speed never
    vanishes when ``R > b``.

    Parameters
    ----------
    radius : float, optional
        ``R`` in m, positive.
    modulation : float, optional
        ``b`` in m, with ``0 <= b < R``.
    rate : float, optional
        Angular rate ``c`` of the polar angle in rad/s, positive.

    Returns
    -------
    ReferenceTrajectory
        The reference.
    """
    big = check_positive(radius, "radius")
    b = check_finite_float(modulation, "modulation")
    if not 0.0 <= b < big:
        raise ValueError(f"`modulation` must be in [0, radius={big}), got {b}")
    c = check_positive(rate, "rate")

    # the derivatives are d/dphi of (R cos + b cos^2, R sin + b sin cos),
    # written with double angles
    def kernel(t: Any, ops: Ops) -> tuple[Any, ...]:
        p = c * t
        s1, c1, s2, c2 = ops.sin(p), ops.cos(p), ops.sin(2 * p), ops.cos(2 * p)
        r = big + b * c1
        return (
            r * c1 - (big + b),
            r * s1,
            c * (-big * s1 - b * s2),
            c * (big * c1 + b * c2),
            c * c * (-big * c1 - 2 * b * c2),
            c * c * (-big * s1 - 2 * b * s2),
        )

    return _from_kernel(kernel, "limacon", {"radius": big, "modulation": b, "rate": c})


def circle(
    *,
    radius: float = 1.0,
    speed: float = 0.5,
    center: tuple[float, float] = (0.0, 0.0),
    phase: float = 0.0,
    clockwise: bool = False,
) -> ReferenceTrajectory:
    """Return a circle driven at constant speed.

    Position ``center + radius (cos phi, sin phi)`` with
    ``phi = phase +/- (speed / radius) t``; ``omega_ref = +/- speed / radius``.

    Parameters
    ----------
    radius : float, optional
        Radius in m, positive.
    speed : float, optional
        Speed in m/s, positive.
    center : tuple of float, optional
        Center ``(x, y)`` in m.
    phase : float, optional
        Polar angle of the start point in rad.
    clockwise : bool, optional
        Drive clockwise (``omega_ref < 0``) instead of counter-clockwise.

    Returns
    -------
    ReferenceTrajectory
        The reference.
    """
    r = check_positive(radius, "radius")
    v = check_positive(speed, "speed")
    cx, cy = as_components(center, "center", 2, ("x", "y")).tolist()
    p0 = check_finite_float(phase, "phase")
    w = (-1.0 if clockwise else 1.0) * v / r

    def kernel(t: Any, ops: Ops) -> tuple[Any, ...]:
        p = p0 + w * t
        cp, sp = ops.cos(p), ops.sin(p)
        rw, rww = r * w, r * w * w
        return cx + r * cp, cy + r * sp, -rw * sp, rw * cp, -rww * cp, -rww * sp

    return _from_kernel(
        kernel,
        "circle",
        {
            "radius": r,
            "speed": v,
            "center": [cx, cy],
            "phase": p0,
            "clockwise": bool(clockwise),
        },
    )


def line(
    *,
    start: tuple[float, float] = (0.0, 0.0),
    heading: float = 0.0,
    speed: float = 0.5,
) -> ReferenceTrajectory:
    """Return a straight line driven at constant speed (``omega_ref = 0``).

    The paper's law does not remove a lateral offset on such a segment (see
    :func:`~tsfmpc.tsmpc_input`).

    Parameters
    ----------
    start : tuple of float, optional
        Position at ``t = 0`` in m.
    heading : float, optional
        Direction of travel in rad.
    speed : float, optional
        Speed in m/s, positive.

    Returns
    -------
    ReferenceTrajectory
        The reference.
    """
    x0, y0 = as_components(start, "start", 2, ("x", "y")).tolist()
    th = check_finite_float(heading, "heading")
    v = check_positive(speed, "speed")
    vx, vy = v * math.cos(th), v * math.sin(th)

    def kernel(t: Any, ops: Ops) -> tuple[Any, ...]:
        return x0 + vx * t, y0 + vy * t, vx + 0 * t, vy + 0 * t, 0 * t, 0 * t

    return _from_kernel(kernel, "line", {"start": [x0, y0], "heading": th, "speed": v})


def from_curve(
    position: CurveFunction,
    *,
    velocity: CurveFunction | None = None,
    acceleration: CurveFunction | None = None,
    step: float = 1e-3,
    name: str = "curve",
) -> ReferenceTrajectory:
    """Return a reference for a user curve, with numerical derivatives if needed.

    Missing derivatives are taken by fourth-order central differences of
    `position` with spacing `step`: the truncation error is ``O(step^4)`` and the
    round-off ``~ eps |p| / step`` for the velocity and ``~ 5 eps |p| / step^2``
    for the acceleration. At the default ``step = 1e-3`` s, for curves of unit
    size on a time scale of seconds, that is ~1e-12 relative in ``v_ref`` and
    ~1e-9 in ``omega_ref`` (checked by a test against the analytic figure-eight).

    Parameters
    ----------
    position : callable
        ``position(t) -> (..., 2)``, positions in m for times ``t (...)``.
    velocity : callable, optional
        ``velocity(t) -> (..., 2)``, the exact first derivative.
    acceleration : callable, optional
        ``acceleration(t) -> (..., 2)``, the exact second derivative.
    step : float, optional
        Finite-difference spacing in s, positive.
    name : str, optional
        Label for plots and metadata.

    Returns
    -------
    ReferenceTrajectory
        The reference.
    """
    d = check_positive(step, "step")
    for arg, f in (
        ("position", position),
        ("velocity", velocity),
        ("acceleration", acceleration),
    ):
        if f is not None and not callable(f):
            raise TypeError(f"`{arg}` must be callable, got {f!r}")

    def _p(t: FloatArray, k: int) -> FloatArray:
        return np.asarray(position(t + k * d), dtype=np.float64)

    def numeric_velocity(t: FloatArray) -> FloatArray:
        return (-_p(t, 2) + 8 * _p(t, 1) - 8 * _p(t, -1) + _p(t, -2)) / (12 * d)

    def numeric_acceleration(t: FloatArray) -> FloatArray:
        return (
            -_p(t, 2) + 16 * _p(t, 1) - 30 * _p(t, 0) + 16 * _p(t, -1) - _p(t, -2)
        ) / (12 * d * d)

    return ReferenceTrajectory(
        position,
        velocity if velocity is not None else numeric_velocity,
        acceleration if acceleration is not None else numeric_acceleration,
        name=name,
        params={
            "numeric_velocity": velocity is None,
            "numeric_acceleration": acceleration is None,
            "step": d,
        },
    )


def from_waypoints(
    points: npt.ArrayLike,
    *,
    speed: float,
    bc_type: str = "natural",
) -> ReferenceTrajectory:
    """Return a cubic-spline reference through waypoints at a nominal speed.

    The timing law assigns each waypoint the time at which a point moving at
    `speed` along the polyline would reach it (cumulative chord length / speed);
    :func:`from_timed_points` then interpolates ``x`` and ``y`` in time. The
    actual speed follows the spline and is close to, not equal to, `speed`,
    and nothing bounds the turn rate: a sharp corner or a U-turn can ask for
    more than a robot can do. :func:`~tsfmpc.paths.feasible_path` plans a
    speed profile within a robot's limits instead.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        At least 3 waypoints ``(x, y)`` in m; consecutive points distinct.
    speed : float
        Nominal speed in m/s, positive.
    bc_type : str, optional
        Spline end condition, passed to ``CubicSpline`` ('natural', 'clamped',
        'not-a-knot').

    Returns
    -------
    ReferenceTrajectory
        The reference, with ``t_max`` set to the time of the last waypoint.
    """
    pts = as_components(points, "points", 2, ("x", "y"))
    if pts.ndim != 2 or pts.shape[0] < 3:
        raise ValueError(
            f"`points` must have shape (n, 2) with n >= 3, got {pts.shape}"
        )
    v = check_positive(speed, "speed")
    chords = np.hypot(*np.diff(pts, axis=0).T)
    if float(chords.min()) <= 0.0:
        raise ValueError("`points` must not repeat consecutive waypoints")
    times = np.concatenate(([0.0], np.cumsum(chords) / v))
    ref = from_timed_points(times, pts, bc_type=bc_type)
    params = {"points": pts.tolist(), "speed": v, "bc_type": bc_type}
    return ReferenceTrajectory(
        ref.position,
        ref.velocity,
        ref.acceleration,
        "waypoints",
        params,
        ref.t_max,
        kernel=ref.kernel,
    )


def from_timed_points(
    times: npt.ArrayLike,
    points: npt.ArrayLike,
    *,
    bc_type: str = "natural",
    name: str = "timed_points",
) -> ReferenceTrajectory:
    """Return the cubic spline in time through points reached at given times.

    ``x(t)`` and ``y(t)`` interpolate the points with a
    :class:`scipy.interpolate.CubicSpline`; the heading, speed and turn rate
    follow from its exact derivatives (a recorded or planned path with time
    stamps, such as a ROS ``nav_msgs/Path``). The time domain is
    ``[times[0], times[-1]]``.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing times in s.
    points : array_like, shape (n, 2)
        At least 3 points ``(x, y)`` in m.
    bc_type : str, optional
        Spline end condition ('natural', 'clamped', 'not-a-knot').
    name : str, optional
        Label for plots and metadata.

    Returns
    -------
    ReferenceTrajectory
        The reference, with ``t_max = times[-1]``; evaluating before
        ``times[0]`` extrapolates the first cubic.

    Examples
    --------
    >>> ref = from_timed_points([0.0, 1.0, 2.0, 3.0], [[0, 0], [1, 0], [2, 0], [3, 0]])
    >>> ref.evaluate_one(1.5).v
    1.0
    """
    t = as_finite_array(times, "times")
    pts = as_components(points, "points", 2, ("x", "y"))
    if pts.ndim != 2 or pts.shape[0] < 3 or t.shape != pts.shape[:1]:
        raise ValueError(
            "`times` (n,) and `points` (n, 2) must have matching shapes with "
            f"n >= 3, got {t.shape} and {pts.shape}"
        )
    if np.any(np.diff(t) <= 0.0):
        k = int(np.argmax(np.diff(t) <= 0.0))
        raise ValueError(
            f"`times` must be strictly increasing, got {t[k]} then {t[k + 1]} "
            f"at index {k + 1}"
        )
    if bc_type not in ("natural", "clamped", "not-a-knot"):
        raise ValueError(
            "`bc_type` must be one of 'natural', 'clamped', 'not-a-knot'; "
            f"got {bc_type!r}"
        )
    spline = CubicSpline(t, pts, bc_type=bc_type, axis=0)
    return _from_kernel(
        PiecewiseCubic(spline.x, spline.c),
        name,
        {"times": t.tolist(), "points": pts.tolist(), "bc_type": bc_type},
        t_max=float(t[-1]),
    )


class PiecewiseCubic:
    """A planar piecewise cubic and its derivatives, as a curve kernel.

    One Horner evaluation serves a float (the segment found by bisection) and
    an array (by ``searchsorted``); outside the breakpoints the end cubics
    extrapolate, as scipy's ``PPoly`` does.

    Parameters
    ----------
    breaks : ndarray, shape (m + 1,)
        Increasing breakpoints.
    coefficients : ndarray, shape (4, m, 2)
        ``PPoly`` coefficients, highest power first, for ``x`` and ``y``.
    """

    def __init__(self, breaks: FloatArray, coefficients: FloatArray) -> None:
        self.breaks = np.asarray(breaks, dtype=np.float64)
        # (m, 8): c3x, c2x, c1x, c0x, c3y, c2y, c1y, c0y per segment
        self.table = np.ascontiguousarray(
            np.concatenate((coefficients[..., 0].T, coefficients[..., 1].T), axis=1)
        )
        self._breaks = self.breaks.tolist()
        self._rows = [tuple(row) for row in self.table.tolist()]
        self._last = len(self._rows) - 1

    def __call__(self, t: Any, ops: Ops) -> tuple[Any, ...]:
        """Return ``(x, y, x', y', x'', y'')`` at `t`."""
        if ops is SCALAR:
            return self.at(t)
        index = np.searchsorted(self.breaks, t, side="right") - 1
        index = np.clip(index, 0, self._last)
        return _horner(t - self.breaks[index], *np.moveaxis(self.table[index], -1, 0))

    def at(self, t: float) -> tuple[float, ...]:
        """Return ``(x, y, x', y', x'', y'')`` at one float `t` (the float path).

        :func:`_horner` written out on the segment's floats, its operations in
        its order (the array path's floats, bit for bit): a control loop's hot
        path, here and in :class:`~tsfmpc.paths.PathReference`.
        """
        i, last = _bisect_right(self._breaks, t) - 1, self._last
        i = 0 if i < 0 else (i if i < last else last)  # (min, max: two calls)
        w = t - self._breaks[i]
        c3, c2, c1, c0, e3, e2, e1, e0 = self._rows[i]
        return (
            ((c3 * w + c2) * w + c1) * w + c0,
            ((e3 * w + e2) * w + e1) * w + e0,
            (3.0 * c3 * w + 2.0 * c2) * w + c1,
            (3.0 * e3 * w + 2.0 * e2) * w + e1,
            6.0 * c3 * w + 2.0 * c2,
            6.0 * e3 * w + 2.0 * e2,
        )


_bisect_right = bisect.bisect_right  # one lookup in the float path, not two


def _horner(
    tau: Any,
    c3x: Any,
    c2x: Any,
    c1x: Any,
    c0x: Any,
    c3y: Any,
    c2y: Any,
    c1y: Any,
    c0y: Any,
) -> tuple[Any, ...]:
    """Return a planar cubic and its two derivatives at `tau` (floats or arrays)."""
    return (
        ((c3x * tau + c2x) * tau + c1x) * tau + c0x,
        ((c3y * tau + c2y) * tau + c1y) * tau + c0y,
        (3.0 * c3x * tau + 2.0 * c2x) * tau + c1x,
        (3.0 * c3y * tau + 2.0 * c2y) * tau + c1y,
        6.0 * c3x * tau + 2.0 * c2x,
        6.0 * c3y * tau + 2.0 * c2y,
    )


@dataclass(frozen=True)
class SpinReference:
    """A reference turning on the spot: ``v_r = 0``, ``omega_r`` constant.

    Its heading is given, not derived from a velocity, so the speed may vanish
    (the curves of :class:`ReferenceTrajectory` refuse that). Build it with
    :func:`spin`.
    """

    center: tuple[float, float]
    heading: float
    rate: float
    name: str = "spin"

    def __call__(self, t: npt.ArrayLike, /) -> ReferenceSample:
        """Evaluate the reference at time(s) `t`."""
        one_t = one_time(t)
        if one_t is not None:
            heading = self.heading + self.rate * one_t
            if math.isfinite(heading):  # one time: the array path's fields
                q = np.array((self.center[0], self.center[1], heading))
                rate, t_ = np.array(self.rate), np.array(one_t)
                return ReferenceSample.trusted(t_, q, np.zeros(()), rate)
        t = as_finite_array(t, "t")
        x = np.full(t.shape, self.center[0])
        y = np.full(t.shape, self.center[1])
        with np.errstate(all="ignore"):  # overflow is caught by _check_sample
            q = np.stack([x, y, self.heading + self.rate * t], -1)
        v, omega = np.zeros(t.shape), np.full(t.shape, self.rate)
        _check_sample(self.name, t, q, v, omega)
        return ReferenceSample.trusted(t, q, v, omega)

    def evaluate_one(self, t: float, /) -> ReferencePoint:
        """Return the reference at one time `t` (s) as floats."""
        heading = self.heading + self.rate * float(t)
        if not math.isfinite(heading):
            return point_of(self(t))  # raises the array path's message
        return ReferencePoint(self.center[0], self.center[1], heading, 0.0, self.rate)


def spin(
    *, center: tuple[float, float] = (0.0, 0.0), heading: float = 0.0, rate: float = 0.5
) -> SpinReference:
    """Return a reference that turns on the spot at `rate` rad/s.

    Parameters
    ----------
    center : tuple of float, optional
        The fixed position in m.
    heading : float, optional
        The heading at ``t = 0`` in rad.
    rate : float, optional
        ``omega_r`` in rad/s, non-zero (a stationary reference is a documented
        non-goal: no smooth static feedback stabilizes a unicycle to a pose).

    Returns
    -------
    SpinReference
        The reference.
    """
    x, y = (check_finite_float(v, "center") for v in center)
    w = check_finite_float(rate, "rate")
    if w == 0.0:
        raise ValueError(
            "`rate` must be non-zero: a stationary reference is a non-goal"
        )
    return SpinReference((x, y), check_finite_float(heading, "heading"), w)


_BUILDERS: dict[str, Callable[..., ReferenceTrajectory]] = {
    "figure_eight": figure_eight,
    "limacon": limacon,
    "circle": circle,
    "line": line,
}


def _from_kernel(
    kernel: CurveKernel,
    name: str,
    params: dict[str, Any],
    t_max: float | None = None,
) -> ReferenceTrajectory:
    """Return the reference of a curve kernel (its functions derived from it)."""

    def part(first: int) -> CurveFunction:
        def f(t: FloatArray) -> FloatArray:
            c = kernel(t, ARRAY)
            return np.stack(np.broadcast_arrays(c[first], c[first + 1]), -1)

        return f

    return ReferenceTrajectory(
        part(0), part(2), part(4), name, params, t_max, kernel=kernel
    )


def one_time(t: Any) -> float | None:
    """Return `t` as a float if it is one Python number, else None.

    A reference's float path takes such a time; anything else (an array, a
    bool, an int beyond float range) goes to its array path, which checks it.
    """
    if isinstance(t, float) or (
        isinstance(t, int) and not isinstance(t, bool) and abs(t) < 2**1023
    ):
        return float(t)
    return None


def curve_sample(
    t: float,
    x: float,
    y: float,
    dx: float,
    dy: float,
    ddx: float,
    ddy: float,
    du_ds: float = 1.0,
    v: float = 1.0,
) -> ReferenceSample | None:
    """Return the sample at a point of a curve on floats, or None (array path).

    ``(x, y)`` and its derivatives in the curve's parameter; with a
    parameter that is not time, its rate is ``du_ds * v``. The array path's
    operations in its order (numpy's own ``arctan2``, which differs from
    ``math.atan2`` in the last bit; C's ``hypot`` and ``pow``, which numpy
    calls; a factor 1.0 is exact), so the fields are the array path's bit for
    bit; None where a check fails, so that the array path raises its message.
    """
    speed = abs(complex(dx, dy))
    if not MIN_SPEED <= speed <= 1e150:  # beyond, speed**2 would overflow
        return None
    theta = float(_arctan2(dy, dx))
    omega = (dx * ddy - dy * ddx) / speed**2 * du_ds * v
    if not math.isfinite(x + y + omega):
        return None
    return _trusted(
        _array(t), _array((x, y, theta)), _f64(speed * du_ds * v), _f64(omega)
    )


# curve_sample's calls as module globals: one lookup each, not two
_arctan2, _array, _f64, _trusted = (
    np.arctan2,
    np.array,
    np.float64,
    ReferenceSample.trusted,
)


def point_of(sample: ReferenceSample) -> ReferencePoint:
    """Return the floats of a sample at one time."""
    x, y, theta = np.asarray(sample.q, dtype=np.float64).tolist()
    return ReferencePoint(x, y, theta, float(sample.v), float(sample.omega))


def _check_sample(name: str, t: Any, q: Any, v: Any, omega: Any) -> None:
    """Raise when a reference's numbers overflowed (huge parameters or times)."""
    finite = np.isfinite(q).all(axis=-1) & np.isfinite(v) & np.isfinite(omega)
    if not finite.all():
        where = float(np.broadcast_to(t, finite.shape).flat[int(np.argmin(finite))])
        raise ValueError(
            f"reference {name!r} is not finite at t = {where}: its parameters or "
            "the time overflow floating point (use a physical scale)"
        )


def _rebuild(name: str, params: dict[str, Any]) -> ReferenceTrajectory:
    return _BUILDERS[name](**params)
