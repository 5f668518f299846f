"""Feasible paths: waypoints driven by a speed profile within a robot's limits.

:func:`~tsfmpc.from_waypoints` times a spline by a constant nominal speed and
bounds nothing: through a U-turn it can ask for a turn rate no robot has.
:func:`feasible_path` separates the path from its timing, as a planner does:

1. the geometry: a cubic spline through the waypoints in the chord-length
   parameter ``u``, sampled on a fine grid; its arc length ``s(u)`` by
   Gauss-Legendre quadrature, an upper bound of its curvature ``kappa`` on
   every grid interval that no narrow peak escapes (``_curvature_bound``);
2. the speed bound at each grid node, from the largest curvature of the
   intervals beside it (:meth:`~tsfmpc.ActuatorLimits.speed_bound`: ``v_max``,
   ``omega_max / |kappa|``, the wheel speeds), less a headroom for feedback,
   divided by the largest ratio of the reference's speed to the profile's
   on the interval (the map ``s -> u`` below is interpolated);
3. a forward pass (``v_{j+1}^2 <= v_j^2 + 2 a ds``) from the start speed and a
   backward pass to the end speed for the acceleration bound ``a``;
4. the time law: constant acceleration over each interval.

The reference it returns is exactly consistent with the unicycle: its pose's
time derivative is ``(v_r cos theta_r, v_r sin theta_r, omega_r)`` (the map
``s -> u`` is a cubic Hermite interpolant whose derivative is used throughout),
and its heading comes from the path's tangent, so ``v_r`` may be zero at the
ends (a robot that starts and stops at rest).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from ._ops import ARRAY, SCALAR
from ._typing import FloatArray
from ._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
)
from ._workload import past_end
from .protocols import ReferencePoint, ReferenceSample, new_point
from .references import PiecewiseCubic, curve_sample, one_time
from .simulation.limits import ActuatorLimits

__all__ = ["PathReference", "feasible_path"]

#: Gauss-Legendre nodes and weights on [0, 1] (5 points: exact for degree 9).
_GAUSS_X, _GAUSS_W = (0.5 + 0.5 * a for a in np.polynomial.legendre.leggauss(5))
_GAUSS_W = _GAUSS_W - 0.5  # the weights on [0, 1] are half those on [-1, 1]

#: A path tangent slower than this (per unit chord length) is a cusp.
_CUSP = 1e-3

#: The most grid intervals :func:`feasible_path` builds (each costs about
#: 1.5 kB: the quadrature samples and the float path's row).
_MAX_INTERVALS = 200_000

#: Points per grid interval at which the Hermite map's speed ratio is taken.
_RHO_POINTS = np.linspace(0.0, 1.0, 17)


@dataclass(frozen=True, eq=False)
class PathReference:
    """A path in the plane driven by a speed profile (see :func:`feasible_path`).

    Parameters
    ----------
    geometry : PiecewiseCubic
        The path ``(x, y)`` as a cubic spline in its chord-length parameter.
    grid_u : ndarray, shape (m + 1,)
        The grid in that parameter.
    grid_s, grid_t, grid_v : ndarray, shape (m + 1,)
        The profile on the grid: arc length (m), time (s), speed (m/s),
        with constant acceleration between the nodes.
    name : str
        Label for plots and metadata.
    params : dict
        What defined it (metadata).

    Attributes
    ----------
    t_max : float
        The time at which the profile reaches the path's end, s.
    length : float
        The path's arc length, m.
    """

    geometry: PiecewiseCubic = field(repr=False)
    grid_u: FloatArray = field(repr=False)
    grid_s: FloatArray = field(repr=False)
    grid_t: FloatArray = field(repr=False)
    grid_v: FloatArray = field(repr=False)
    name: str = "path"
    params: dict[str, Any] = field(default_factory=dict)
    t_max: float = field(init=False)
    length: float = field(init=False)
    _accel: FloatArray = field(init=False, repr=False)
    _du_ds: FloatArray = field(init=False, repr=False)
    _ds: FloatArray = field(init=False, repr=False)
    _map_table: FloatArray = field(init=False, repr=False)
    _rows: list[tuple[float, ...]] = field(init=False, repr=False)
    _times: list[float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        v, ds = self.grid_v, np.diff(self.grid_s)
        _, _, dx, dy, _, _ = self.geometry(self.grid_u, ARRAY)
        du_ds = 1.0 / np.hypot(dx, dy)
        derived = {
            "t_max": float(self.grid_t[-1]),
            "length": float(self.grid_s[-1]),
            "_accel": (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * ds),
            "_du_ds": du_ds,
            "_ds": ds,
            "_map_table": _hermite_table(
                ds, self.grid_u[:-1], du_ds[:-1], self.grid_u[1:], du_ds[1:]
            ),
        }
        for key, value in derived.items():
            object.__setattr__(self, key, value)
        # One row of Python floats per grid interval for the float path (a
        # list index is ~10x cheaper than numpy's): the profile and the
        # Hermite map's cubic.
        columns = (
            self.grid_t[:-1],
            self.grid_v[:-1],
            self._accel,
            0.5 * self._accel,
            ds,
            *self._map_table.T,
        )
        rows = np.stack(columns, axis=1).tolist()
        object.__setattr__(self, "_rows", [tuple(row) for row in rows])
        object.__setattr__(self, "_times", self.grid_t[:-1].tolist())

    def __getstate__(self) -> dict[str, Any]:
        """Return the fields given at construction only (the rest is derived)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.init}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore the given fields and derive the rest (older pickles too)."""
        for f in fields(self):
            if f.init:
                object.__setattr__(self, f.name, state[f.name])
        self.__post_init__()

    def __call__(self, t: npt.ArrayLike, /) -> ReferenceSample:
        """Evaluate the reference at time(s) `t` in ``[0, t_max]`` (s).

        Before 0 the reference waits at its start with the start speed's
        profile held at zero time (its pose at ``t = 0``).

        Raises
        ------
        ValueError
            If `t` is non-finite or beyond `t_max`.
        """
        one_t = t if type(t) is float else one_time(t)  # (a float: the usual call)
        if one_t is not None:
            one = self._sample_one(one_t)
            if one is not None:
                return one
        t = as_finite_array(t, "t")
        self._check_end(float(t.max()) if t.size else 0.0)
        tc = np.clip(t, 0.0, self.t_max)  # (round-off past the end is the end)
        j = np.clip(
            np.searchsorted(self.grid_t, tc, side="right") - 1, 0, len(self._accel) - 1
        )
        tau = tc - self.grid_t[j]
        a = self._accel[j]
        v = np.maximum(self.grid_v[j] + a * tau, 0.0)
        ds = self._ds[j]
        sigma = (self.grid_v[j] + 0.5 * a * tau) * tau / ds  # (s - s_j) / ds
        u, du_ds = _hermite(sigma, ds, *np.moveaxis(self._map_table[j], -1, 0))
        x, y, dx, dy, ddx, ddy = self.geometry(u, ARRAY)
        speed_u = np.hypot(dx, dy)
        q = np.stack((x, y, np.arctan2(dy, dx)), -1)
        omega = (dx * ddy - dy * ddx) / speed_u**2 * du_ds * v
        return ReferenceSample.trusted(t, q, speed_u * du_ds * v, omega)

    def _sample_one(self, t: float) -> ReferenceSample | None:
        """Return the sample at one time `t` on floats, or None (array path).

        :meth:`_floats` and :func:`~tsfmpc.references.curve_sample`: the
        fields are the array path's bit for bit.
        """
        t_max, tc = self.t_max, t
        if not 0.0 <= t <= t_max:
            if not math.isfinite(t) or past_end(t, t_max):
                return None  # the array path raises its message
            tc = 0.0 if t < 0.0 else t_max  # (waiting at the start; round-off)
        x, y, dx, dy, ddx, ddy, du_ds, v = self._floats(tc)
        return curve_sample(t, x, y, dx, dy, ddx, ddy, du_ds, v)

    def evaluate_one(self, t: float, /) -> ReferencePoint:
        """Return the reference at one time `t` (s) as floats."""
        t = float(t)
        if not (0.0 <= t <= self.t_max):
            if not math.isfinite(t):
                as_finite_array(t, "t")
            self._check_end(t)
            t = 0.0 if t < 0.0 else self.t_max  # (round-off past the end)
        x, y, dx, dy, ddx, ddy, du_ds, v = self._floats(t)
        speed_u2 = dx * dx + dy * dy
        rate = du_ds * v
        omega = (dx * ddy - dy * ddx) / speed_u2 * rate
        return new_point((x, y, math.atan2(dy, dx), math.sqrt(speed_u2) * rate, omega))

    def _floats(self, t: float) -> tuple[float, ...]:
        """Run the array path's operations in its order on floats, `t` in [0, t_max].

        Returns ``(x, y, x', y', x'', y'')`` in the path's parameter, ``du/ds``
        and the speed: :func:`_hermite` written out (this is a control loop's
        hot path), then the geometry's own float path.
        """
        j = _bisect_right(self._times, t) - 1
        t_j, v_j, a, half_a, ds, c3, c2, c1, c0, d2, d1 = self._rows[j if j > 0 else 0]
        tau = t - t_j
        v = v_j + a * tau
        v = v if v > 0.0 else 0.0  # max(v, 0.0) (0.0 for -0.0: np.maximum's)
        sigma = (v_j + half_a * tau) * tau / ds
        u = ((c3 * sigma + c2) * sigma + c1) * sigma + c0
        du_ds = ((d2 * sigma + d1) * sigma + c1) / ds
        return (*self.geometry.at(u), du_ds, v)

    def _check_end(self, latest: float) -> None:
        if past_end(latest, self.t_max):
            raise ValueError(
                f"`t` must be <= t_max = {self.t_max} for reference "
                f"{self.name!r}, got {latest}"
            )


_bisect_right = bisect.bisect_right  # one lookup in the float path, not two


def _hermite_table(
    ds: FloatArray, u0: FloatArray, m0: FloatArray, u1: FloatArray, m1: FloatArray
) -> FloatArray:
    """Return the cubic Hermite map ``u(s)`` of each interval in ``sigma``.

    ``sigma = (s - s_j) / ds`` in ``[0, 1]``; the ends ``u0, u1`` and slopes
    ``m0, m1 = du/ds``. Columns ``c3, c2, c1, c0`` (``u``, highest power
    first) and ``3 c3, 2 c2`` (its derivative's), for :func:`_hermite`.
    """
    c3 = 2.0 * (u0 - u1) + ds * (m0 + m1)
    c2 = 3.0 * (u1 - u0) - ds * (2.0 * m0 + m1)
    return np.stack((c3, c2, ds * m0, u0, 3.0 * c3, 2.0 * c2), axis=-1)


def _hermite(
    sigma: Any, ds: Any, c3: Any, c2: Any, c1: Any, c0: Any, d2: Any, d1: Any
) -> tuple[Any, Any]:
    """Return the map ``u`` and ``du/ds`` at `sigma` (see :func:`_hermite_table`)."""
    u = ((c3 * sigma + c2) * sigma + c1) * sigma + c0
    return u, ((d2 * sigma + d1) * sigma + c1) / ds


def feasible_path(
    points: npt.ArrayLike,
    limits: ActuatorLimits,
    *,
    accel_max: float | None = None,
    headroom: float = 0.1,
    v_start: float = 0.0,
    v_end: float = 0.0,
    spacing: float = 0.02,
) -> PathReference:
    """Return a reference along waypoints that a robot with `limits` can drive.

    The path is a natural cubic spline through the waypoints; the speed is
    the fastest profile that keeps ``|v|``, ``|omega|`` and both wheel speeds
    within ``(1 - headroom)`` of `limits` (the rest is left to feedback) and
    ``|dv/dt| <= accel_max``, starting at `v_start` and ending at `v_end`.
    See the module's description for the method.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        At least 2 waypoints ``(x, y)`` in m; consecutive points distinct.
    limits : ActuatorLimits
        The robot's bounds; `v_max` or `wheel_speed_max` must be set.
    accel_max : float, optional
        Bound on ``|dv/dt|`` in m/s^2. Default: ``limits.accel_max[0]``; one
        of the two is required.
    headroom : float, optional
        Fraction of each bound kept free for the controller, in [0, 1).
    v_start, v_end : float, optional
        Speed at the first and the last waypoint in m/s (0: start and stop at
        rest).
    spacing : float, optional
        Grid spacing along the path in m (at least 8 intervals per waypoint
        segment, at most 200,000 intervals in all).

    Returns
    -------
    PathReference
        The reference, from ``t = 0`` to ``t_max``.

    Raises
    ------
    ValueError
        If an argument is out of its domain, the limits do not bound the
        speed, the grid would exceed 200,000 intervals (checked before any
        is built), or the path reverses on itself (a cusp: the robot would
        have to stop and turn on the spot there; split the path at that
        point).

    Examples
    --------
    >>> from tsfmpc import TURTLEBOT3_BURGER
    >>> ref = feasible_path([[0, 0], [1, 0], [1, 1]], TURTLEBOT3_BURGER, accel_max=0.5)
    >>> round(ref.length, 3), ref.evaluate_one(0.0).v, round(ref.t_max, 2)
    (2.061, 0.0, 11.68)
    """
    pts = as_components(points, "points", 2, ("x", "y"))
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise ValueError(
            f"`points` must have shape (n, 2) with n >= 2, got {pts.shape}"
        )
    if not isinstance(limits, ActuatorLimits):
        raise TypeError(f"`limits` must be an ActuatorLimits, got {limits!r}")
    if limits.v_max is None and limits.wheel_speed_max is None:
        raise ValueError(
            "`limits` must bound the speed (v_max or wheel_speed_max): on a "
            "straight segment nothing else does"
        )
    if accel_max is None:
        if limits.accel_max is None:
            raise ValueError(
                "`accel_max` is required when `limits.accel_max` is None "
                "(the profile needs an acceleration bound)"
            )
        accel_max = limits.accel_max[0]
    accel = check_positive(accel_max, "accel_max")
    margin = check_finite_float(headroom, "headroom")
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"`headroom` must be in [0, 1), got {margin}")
    step = check_positive(spacing, "spacing")
    chords = np.hypot(*np.diff(pts, axis=0).T)
    if float(chords.min()) <= 0.0:
        k = int(np.argmin(chords))
        raise ValueError(
            f"`points` must not repeat consecutive waypoints: {pts[k].tolist()} "
            f"at index {k} and {k + 1}"
        )
    knots = np.concatenate(([0.0], np.cumsum(chords)))
    counts = np.maximum(8.0, np.ceil(chords / step))
    if not float(counts.sum()) <= _MAX_INTERVALS:
        room = _MAX_INTERVALS - 8 * len(chords)
        hint = (
            f"a `spacing` >= {float(knots[-1]) / room:.3g} m"
            if room > 0
            else f"at most {_MAX_INTERVALS // 8 + 1} waypoints"
        )
        raise ValueError(
            f"`spacing` = {step:g} m makes {float(counts.sum()):.3g} grid intervals "
            f"along these {len(pts)} waypoints (at most {_MAX_INTERVALS:,}, about "
            f"{_MAX_INTERVALS * 1.5e-3:.0f} MB): use {hint}"
        )
    spline = CubicSpline(knots, pts, bc_type="natural", axis=0)
    geometry = PiecewiseCubic(spline.x, spline.c)
    u = np.concatenate(
        [
            np.linspace(a, b, int(n), endpoint=False)
            for a, b, n in zip(knots[:-1], knots[1:], counts, strict=True)
        ]
        + [knots[-1:]]
    )
    du = np.diff(u)
    inner = u[:-1, None] + du[:, None] * _GAUSS_X  # (m, 5) quadrature points
    samples = np.concatenate((u[:-1, None], inner, u[1:, None]), axis=1)
    _, _, dx, dy, _, _ = geometry(samples, ARRAY)
    speed_u = np.hypot(dx, dy)
    ds = (speed_u[:, 1:-1] * _GAUSS_W).sum(axis=1) * du
    kappa = _curvature_bound(geometry, samples, speed_u)
    # the map s -> u is a cubic Hermite interpolant: the reference's speed is
    # the profile's times rho = |r'(u(s))| du/ds, 1 at the grid nodes
    rho = _speed_ratio(geometry, u, ds, speed_u[:, 0], speed_u[:, -1])
    bound_interval = limits.speed_bound(kappa) * (1.0 - margin) / np.maximum(rho, 1.0)
    bound = np.minimum(
        np.concatenate((bound_interval[:1], bound_interval)),
        np.concatenate((bound_interval, bound_interval[-1:])),
    )
    v0 = _nonnegative(v_start, "v_start")
    v1 = _nonnegative(v_end, "v_end")
    for name, value, cap in (("v_start", v0, bound[0]), ("v_end", v1, bound[-1])):
        if value > cap:
            raise ValueError(
                f"`{name}` must be at most {cap:.6g} m/s there (the limits with "
                f"headroom on the path's curvature), got {value}"
            )
    v = _accelerate(bound, ds, accel, v0, v1)
    if float((v[:-1] + v[1:]).min()) <= 0.0:
        raise ValueError("the profile stops inside the path (its speed bound is 0)")
    dt = 2.0 * ds / (v[:-1] + v[1:])
    return PathReference(
        geometry,
        u,
        np.concatenate(([0.0], np.cumsum(ds))),
        np.concatenate(([0.0], np.cumsum(dt))),
        v,
        params={
            "points": pts.tolist(),
            "limits": asdict(limits),
            "accel_max": accel,
            "headroom": margin,
            "v_start": v0,
            "v_end": v1,
            "spacing": step,
        },
    )


def _curvature_bound(
    geometry: PiecewiseCubic, samples: FloatArray, speed: FloatArray
) -> FloatArray:
    """Return an upper bound of ``|kappa|`` on each grid interval.

    On an interval the spline's cross product ``x'y'' - y'x''`` is a
    quadratic (its maximum magnitude is exact: the ends and the vertex) and
    ``|r''|`` is largest at an end (it is linear); the tangent's length
    between two samples ``a < b`` is at least ``(|r'(a)| + |r'(b)| -
    max|r''| (b - a)) / 2``. Where that lower bound is weak, the exact
    minimum of ``|r'|`` (the roots of the cubic ``r' . r''``) replaces it.
    So no peak of the curvature between samples is missed, however narrow.

    Raises
    ------
    ValueError
        Where the tangent vanishes (a cusp).
    """
    w0, w1 = samples[:, 0], samples[:, -1]
    segment = np.clip(
        np.searchsorted(geometry.breaks, w0, side="right") - 1,
        0,
        len(geometry.table) - 1,
    )
    start = geometry.breaks[segment]
    a, b, c, _, d, e, f, _ = geometry.table[segment].T
    # cross(w) = A w^2 + B w + C in the segment's local parameter w
    big_a, big_b, big_c = (
        6.0 * (b * d - a * e),
        6.0 * (c * d - a * f),
        2.0 * (c * e - b * f),
    )
    lo, hi = w0 - start, w1 - start
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.clip(np.where(big_a != 0.0, -big_b / (2.0 * big_a), lo), lo, hi)
    cross = np.max(
        [np.abs((big_a * x + big_b) * x + big_c) for x in (lo, hi, vertex)], axis=0
    )
    second = np.maximum(
        np.hypot(6.0 * a * lo + 2.0 * b, 6.0 * d * lo + 2.0 * e),
        np.hypot(6.0 * a * hi + 2.0 * b, 6.0 * d * hi + 2.0 * e),
    )
    gaps = np.diff(samples, axis=1)
    lower = 0.5 * (speed[:, :-1] + speed[:, 1:] - second[:, None] * gaps).min(axis=1)
    for j in np.flatnonzero(lower < 0.5 * speed.min(axis=1)):
        # the exact minimum of |r'| on this interval: where r' . r'' = 0
        px, py = (
            np.array([3 * a[j], 2 * b[j], c[j]]),
            np.array([3 * d[j], 2 * e[j], f[j]]),
        )
        slope = np.polyadd(
            np.polymul(px, np.polyder(px)), np.polymul(py, np.polyder(py))
        )
        roots: Any = np.roots(np.trim_zeros(slope, "f")) if np.any(slope) else []
        inside = [
            float(r.real)
            for r in roots
            if abs(r.imag) < 1e-12 and lo[j] <= r.real <= hi[j]
        ]
        at = np.array([lo[j], hi[j], *inside])
        lower[j] = float(np.hypot(np.polyval(px, at), np.polyval(py, at)).min())
    if float(lower.min()) < _CUSP:
        k = int(np.argmin(lower))
        x, y = (float(v) for v in geometry(float(0.5 * (w0[k] + w1[k])), SCALAR)[:2])
        raise ValueError(
            f"the path through `points` reverses on itself near ({x:.3g}, {y:.3g}) "
            "(a cusp): a robot would stop and turn on the spot there; split the "
            "path at that waypoint"
        )
    kappa: FloatArray = cross / lower**3
    return kappa


def _speed_ratio(
    geometry: PiecewiseCubic,
    u: FloatArray,
    ds: FloatArray,
    speed_start: FloatArray,
    speed_end: FloatArray,
) -> FloatArray:
    """Return the largest ``|r'(u(s))| du/ds`` on each interval (17 points).

    In chunks, so that the samples never take more memory than the grid.
    """
    rho = np.empty(len(ds))
    chunk = 10_000
    for first in range(0, len(ds), chunk):
        j = slice(first, first + chunk)
        sigma = _RHO_POINTS[None, :]
        table = _hermite_table(
            ds[j], u[:-1][j], 1.0 / speed_start[j], u[1:][j], 1.0 / speed_end[j]
        )
        uu, du_ds = _hermite(sigma, ds[j, None], *np.moveaxis(table[:, None], -1, 0))
        _, _, dx, dy, _, _ = geometry(uu, ARRAY)
        rho[j] = (np.hypot(dx, dy) * du_ds).max(axis=1)
    return rho


def _accelerate(
    bound: FloatArray, ds: FloatArray, accel: float, v0: float, v1: float
) -> FloatArray:
    """Return the fastest speeds under `bound` with ``|dv/dt| <= accel``."""
    v: FloatArray = bound.copy()
    v[0], v[-1] = v0, v1
    for j in range(len(ds)):  # forward: how fast it can have accelerated
        v[j + 1] = min(v[j + 1], math.sqrt(v[j] * v[j] + 2.0 * accel * ds[j]))
    for j in range(len(ds) - 1, -1, -1):  # backward: how fast it can still stop
        v[j] = min(v[j], math.sqrt(v[j + 1] * v[j + 1] + 2.0 * accel * ds[j]))
    return v


def _nonnegative(value: Any, name: str) -> float:
    number = check_finite_float(value, name)
    if number < 0.0:
        raise ValueError(f"`{name}` must be >= 0, got {number}")
    return number
