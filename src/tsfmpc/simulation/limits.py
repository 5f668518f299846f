"""Actuator limits: speed and turn-rate bounds, wheel-speed bounds, rate limits.

The paper's law is linear in ``1/h`` and in the errors and bounds nothing: a
1 m offset at ``h = 0.1`` s asks for about 10 m/s. A real robot saturates.
:class:`ActuatorLimits` is what :func:`~tsfmpc.simulate` applies to
every command before the plant (``limits=``), and what a robot's loop applies
before sending it. While a limit is active the law's exponential convergence
argument no longer holds; convergence is then measured, not promised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np

from .._typing import FloatArray
from .._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
)

__all__ = ["TURTLEBOT3_BURGER", "ActuatorLimits"]


def _optional_positive(value: Any, name: str) -> float | None:
    return None if value is None else check_positive(value, name)


@dataclass(frozen=True)
class ActuatorLimits:
    """Bounds on the commanded ``(v, omega)``, applied in this order.

    Parameters
    ----------
    v_max : float, optional
        ``|v| <= v_max`` in m/s.
    omega_max : float, optional
        ``|omega| <= omega_max`` in rad/s.
    wheel_speed_max : float, optional
        ``|wheel speed| <= wheel_speed_max`` in rad/s for each wheel of a
        differential drive with `wheel_radius` and `track` (both required):
        ``w_R, w_L = (v +- omega track / 2) / wheel_radius``.
    wheel_radius, track : float, optional
        The wheel model, m.
    mode : {'scale', 'clip'}, optional
        'scale' multiplies ``(v, omega)`` by one factor so that every bound
        holds: the path's curvature ``omega / v`` is kept (Nav2's
        ``scale_velocities``). 'clip' clips each axis and then each wheel on
        its own: the fastest recovery of the bounded quantity, a different
        curvature.
    accel_max : tuple of float, optional
        ``(dv/dt, domega/dt)`` bounds in m/s^2 and rad/s^2: each command moves at
        most this far per second from the previous one (applied last).

    Examples
    --------
    >>> limits = ActuatorLimits(v_max=0.2, omega_max=2.0)
    >>> limits.apply(np.array([1.0, 1.0]))[0]  # scaled: curvature kept
    array([0.2, 0.2])
    >>> ActuatorLimits(v_max=0.2, omega_max=2.0, mode="clip").apply(
    ...     np.array([1.0, 1.0]))[0]
    array([0.2, 1. ])
    """

    v_max: float | None = None
    omega_max: float | None = None
    wheel_speed_max: float | None = None
    wheel_radius: float | None = None
    track: float | None = None
    mode: str = "scale"
    accel_max: tuple[float, float] | None = None

    #: Radius, half track and wheel-speed bound, each instance's own (set by
    #: _derive, at construction and on loading; a class-level default, not a field).
    _wheel_model: ClassVar[tuple[float, float, float] | None] = None

    def __post_init__(self) -> None:
        for name in ("v_max", "omega_max", "wheel_speed_max", "wheel_radius", "track"):
            object.__setattr__(
                self, name, _optional_positive(getattr(self, name), name)
            )
        if self.mode not in ("scale", "clip"):
            raise ValueError(f"`mode` must be 'scale' or 'clip', got {self.mode!r}")
        if self.wheel_speed_max is not None and (
            self.wheel_radius is None or self.track is None
        ):
            raise ValueError(
                "`wheel_speed_max` needs `wheel_radius` and `track` (the wheel model)"
            )
        if self.accel_max is not None:
            accel = tuple(check_positive(a, "accel_max") for a in self.accel_max)
            if len(accel) != 2:
                raise ValueError(
                    f"`accel_max` must be (dv/dt, domega/dt), got {self.accel_max!r}"
                )
            object.__setattr__(self, "accel_max", accel)
        self._derive()

    def _derive(self) -> None:
        wheels = None
        if self.wheel_speed_max is not None:  # radius and track checked with it
            wheels = (self.wheel_radius, 0.5 * self.track, self.wheel_speed_max)  # type: ignore[operator]
        object.__setattr__(self, "_wheel_model", wheels)

    def __getstate__(self) -> dict[str, Any]:
        """Return the fields only (a pickle as before the derived state was kept)."""
        return {k: v for k, v in self.__dict__.items() if k != "_wheel_model"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore the fields and derive the rest (older pickles too)."""
        self.__dict__.update(state)
        self._derive()

    def apply(
        self,
        u: FloatArray,
        previous: FloatArray | None = None,
        period: float | None = None,
    ) -> tuple[FloatArray, Any]:
        """Return the limited command and where a limit acted.

        Parameters
        ----------
        u : ndarray, shape (..., 2)
            Commanded ``(v, omega)``.
        previous : ndarray, shape (..., 2), optional
            The command applied over the previous sample (for `accel_max`).
        period : float, optional
            The sample period in s (for `accel_max`).

        Returns
        -------
        limited : ndarray, shape (..., 2)
            The command after the limits.
        saturated : bool or ndarray of bool, shape (...)
            True where any limit changed the command.

        Raises
        ------
        ValueError
            If `u` or `previous` is not finite or not of shape (..., 2).
        """
        u = as_components(u, "u", 2, ("v", "omega"))
        if previous is not None:
            previous = as_components(previous, "previous", 2, ("v", "omega"))
        if period is not None and not 0.0 <= period < np.inf:
            raise ValueError(f"`period` must be >= 0 and finite, got {period}")
        v, w = u[..., 0], u[..., 1]
        if self.mode == "scale":
            factor = np.ones_like(v)
            for value, bound in ((v, self.v_max), (w, self.omega_max)):
                if bound is not None:
                    factor = np.minimum(
                        factor, bound / np.maximum(np.abs(value), bound)
                    )
            if self.wheel_speed_max is not None:
                factor = np.minimum(factor, self._wheel_factor(v, w))
            v, w = v * factor, w * factor
        else:
            if self.v_max is not None:
                v = np.clip(v, -self.v_max, self.v_max)
            if self.omega_max is not None:
                w = np.clip(w, -self.omega_max, self.omega_max)
            if self.wheel_speed_max is not None:
                with np.errstate(over="ignore"):  # an overflowing wheel is beyond
                    v, w = self._clip_wheels(v, w)
        if self.accel_max is not None and previous is not None and period is not None:
            dv, dw = self.accel_max[0] * period, self.accel_max[1] * period
            v = previous[..., 0] + np.clip(v - previous[..., 0], -dv, dv)
            w = previous[..., 1] + np.clip(w - previous[..., 1], -dw, dw)
        limited = np.stack(np.broadcast_arrays(v, w), -1)
        saturated = np.any(limited != u, axis=-1)
        return limited, saturated

    def apply_one(
        self,
        v: float,
        omega: float,
        previous: tuple[float, float] | None = None,
        period: float | None = None,
    ) -> tuple[float, float, bool]:
        """Limit one command on floats: :meth:`apply` for a robot's loop.

        The same bounds in the same order (equal to :meth:`apply` to
        round-off, tested), in about a microsecond.

        Parameters
        ----------
        v, omega : float
            Commanded speed (m/s) and turn rate (rad/s).
        previous : tuple of float, optional
            The command applied before (for `accel_max`).
        period : float, optional
            The time since then in s (for `accel_max`).

        Returns
        -------
        v, omega : float
            The limited command.
        saturated : bool
            True when any limit changed it.

        Raises
        ------
        ValueError
            If a number given is not finite (or `period` is negative).
        """
        if not (type(v) is float and type(omega) is float and v - v == omega - omega):
            # not two finite floats (x - x is 0.0 only for finite x): checked
            v, omega = check_finite_float(v, "v"), check_finite_float(omega, "omega")
        if period is not None and not 0.0 <= period < math.inf:
            raise ValueError(f"`period` must be >= 0 and finite, got {period}")
        if previous is not None and not math.isfinite(previous[0] + previous[1]):
            raise ValueError(f"`previous` must be finite, got {previous}")
        v0, w0 = v, omega
        if self.mode == "scale":
            factor = 1.0
            if self.v_max is not None and abs(v) > self.v_max:
                factor = self.v_max / abs(v)
            if self.omega_max is not None and abs(omega) > self.omega_max:
                factor = min(factor, self.omega_max / abs(omega))
            wheels = self._wheel_model
            if wheels is not None:
                r, half, cap = wheels
                m = max(abs(v), abs(omega))  # as _wheel_factor, on floats
                g = (abs(v) / m + half * (abs(omega) / m)) / r if m > 0.0 else 0.0
                if g * m > cap:
                    factor = min(factor, cap / g / m)
            v, omega = v * factor, omega * factor
        else:
            if self.v_max is not None:
                v = min(max(v, -self.v_max), self.v_max)
            if self.omega_max is not None:
                omega = min(max(omega, -self.omega_max), self.omega_max)
            if self.wheel_speed_max is not None:
                v, omega = (float(a) for a in self._clip_wheels(v, omega))
        if self.accel_max is not None and previous is not None and period is not None:
            dv, dw = self.accel_max[0] * period, self.accel_max[1] * period
            v = previous[0] + min(max(v - previous[0], -dv), dv)
            omega = previous[1] + min(max(omega - previous[1], -dw), dw)
        return v, omega, (v != v0 or omega != w0)

    def speed_bound(self, curvature: Any) -> FloatArray:
        """Return the largest speed (m/s) these limits allow on a path's curvature.

        Driving at speed ``v`` along a path of curvature ``kappa`` (1/m) turns
        at ``omega = kappa v``, so each bound caps ``v``: ``v_max``,
        ``omega_max / |kappa|`` and ``wheel_speed_max * wheel_radius /
        (1 + |kappa| track / 2)``. Unbounded (``inf``) where no limit applies.

        Parameters
        ----------
        curvature : array_like
            Path curvature in 1/m.

        Returns
        -------
        ndarray
            The speed bound, same shape as `curvature`.

        Raises
        ------
        TypeError, ValueError
            If `curvature` is not numbers or not finite.

        Examples
        --------
        >>> from tsfmpc import TURTLEBOT3_BURGER
        >>> TURTLEBOT3_BURGER.speed_bound([0.0, 10.0]).round(4)
        array([0.22  , 0.1222])
        """
        kappa = np.abs(as_finite_array(curvature, "curvature"))
        bound = np.full(kappa.shape, np.inf)
        if self.v_max is not None:
            bound = np.minimum(bound, self.v_max)
        with np.errstate(divide="ignore", over="ignore"):  # inf: no bound there
            if self.omega_max is not None:
                bound = np.minimum(bound, self.omega_max / kappa)
        if self.wheel_speed_max is not None:
            r, half, cap = self._wheels()
            bound = np.minimum(bound, cap * r / (1.0 + half * kappa))
        return bound

    def _wheels(self) -> tuple[float, float, float]:
        """Radius, half track and speed bound (validated together at init)."""
        return cast(tuple[float, float, float], self._wheel_model)

    def _wheel_factor(self, v: Any, w: Any) -> Any:
        """Return ``min(1, cap / fastest wheel)``, without overflow for any `v, w`.

        The fastest wheel is ``m g`` with ``m = max(|v|, |w|)`` and ``g`` its
        speed per unit ``m`` (at most ``(1 + track / 2) / r``), so the factor
        ``cap / g / m`` is finite wherever the command is.
        """
        r, half, cap = self._wheels()
        m = np.maximum(np.abs(v), np.abs(w))
        safe = np.where(m > 0.0, m, 1.0)
        g = (np.abs(v) / safe + half * (np.abs(w) / safe)) / r
        with np.errstate(divide="ignore", over="ignore"):  # g * m = inf: beyond
            return np.where(g * safe > cap, cap / np.maximum(g, 1e-300) / safe, 1.0)

    def _clip_wheels(self, v: Any, w: Any) -> tuple[Any, Any]:
        r, half, cap = self._wheels()
        right, left = (v + half * w) / r, (v - half * w) / r
        over = (np.abs(right) > cap) | (np.abs(left) > cap)
        right, left = np.clip(right, -cap, cap), np.clip(left, -cap, cap)
        # back through the wheel model only where a wheel was clipped: the
        # round trip is not exact, and an untouched command must stay untouched
        v_new = 0.5 * r * (right + left)
        w_new = r * (right - left) / (2.0 * half)
        return np.where(over, v_new, v), np.where(over, w_new, w)


#: The ROBOTIS TurtleBot3 Burger's public specification: 0.22 m/s, 2.84 rad/s,
#: wheels of 33 mm radius at 160 mm (e-manual, "Specifications").
TURTLEBOT3_BURGER = ActuatorLimits(
    v_max=0.22,
    omega_max=2.84,
    wheel_speed_max=0.22 / 0.033,
    wheel_radius=0.033,
    track=0.160,
)
