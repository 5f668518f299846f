"""The simulated robot: its actuation mismatch and the held-input RK4 step."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._ops import Ops
from .._typing import FloatArray
from .._validation import (
    as_finite_array,
    check_finite_float,
    check_positive,
    finite_output,
)

__all__ = ["Dynamics", "PlantMismatch", "rk4_step", "unicycle_rk4"]

Dynamics = Callable[[float, FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True)
class PlantMismatch:
    """How the simulated robot's actuation differs from the controller's model.

    The plant applies ``v_act = k_v v + v_per_omega omega`` and ``omega_act =
    k_omega omega + omega_per_v v`` for a commanded ``(v, omega)``: a linear map,
    which is exactly what wrong wheel radii and track width give (see
    :meth:`from_wheels`). With equal wheels of radius ``r`` (nominal ``r_hat``)
    and track ``l`` (nominal ``l_hat``): ``k_v = r / r_hat``, ``k_omega = (r /
    r_hat)(l_hat / l)`` and no cross terms.

    Each gain may also be an array of shape ``(N,)``: one plant per robot of a
    batch, so that a sweep over mismatch is one batched simulation.

    Parameters
    ----------
    k_v : float or ndarray, optional
        Speed gain, positive or negative (a negative gain is a wiring fault; the
        run then diverges and says so).
    k_omega : float, optional
        Turn-rate gain.
    omega_per_v : float, optional
        Turn rate per unit speed (rad/m): a yaw bias from unequal wheel radii.
    v_per_omega : float, optional
        Speed per unit turn rate (m/rad), likewise.
    """

    k_v: float | FloatArray = 1.0
    k_omega: float | FloatArray = 1.0
    omega_per_v: float | FloatArray = 0.0
    v_per_omega: float | FloatArray = 0.0

    def __post_init__(self) -> None:
        for name in ("k_v", "k_omega", "omega_per_v", "v_per_omega"):
            value = getattr(self, name)
            if np.ndim(value) == 0:
                object.__setattr__(self, name, check_finite_float(value, name))
            else:  # one value per robot of a batch (shape (N,))
                arr = as_finite_array(value, name)
                if arr.ndim != 1:
                    raise ValueError(
                        f"`{name}` must be a float or a 1-d array (one per robot), "
                        f"got shape {arr.shape}"
                    )
                object.__setattr__(self, name, arr)

    @classmethod
    def from_wheels(
        cls,
        radius_left: float,
        radius_right: float,
        track: float,
        *,
        nominal_radius: float,
        nominal_track: float,
    ) -> PlantMismatch:
        """Return the mismatch of a differential drive with these true wheels.

        The controller turns ``(v, omega)`` into wheel speeds with the nominal
        radius and track; the robot's wheels of radii ``radius_left`` and
        ``radius_right`` at distance ``track`` then give (``docs/robustness.md``)::

            v_act = (r_R + r_L) / (2 r_hat) v + (r_R - r_L) l_hat / (4 r_hat) w
            w_act = (r_R - r_L) / (r_hat l) v + (r_R + r_L) l_hat / (2 r_hat l) w

        Parameters
        ----------
        radius_left, radius_right : float
            True wheel radii in m, positive.
        track : float
            True distance between the wheels in m, positive.
        nominal_radius : float
            The radius the controller assumes, m.
        nominal_track : float
            The track the controller assumes, m.

        Returns
        -------
        PlantMismatch
            The equivalent linear actuation map.
        """
        r_l = check_positive(radius_left, "radius_left")
        r_r = check_positive(radius_right, "radius_right")
        l_true = check_positive(track, "track")
        r_hat = check_positive(nominal_radius, "nominal_radius")
        l_hat = check_positive(nominal_track, "nominal_track")
        return cls(
            k_v=(r_r + r_l) / (2.0 * r_hat),
            k_omega=(r_r + r_l) * l_hat / (2.0 * r_hat * l_true),
            omega_per_v=(r_r - r_l) / (r_hat * l_true),
            v_per_omega=(r_r - r_l) * l_hat / (4.0 * r_hat),
        )


@finite_output
def rk4_step(
    f: Dynamics, t: float, q: FloatArray, u: FloatArray, dt: float
) -> FloatArray:
    """Advance ``q' = f(t, q, u)`` by one classical Runge-Kutta step, `u` held.

    Parameters
    ----------
    f : callable
        ``f(t, q, u) -> q'`` with the shapes of `q`.
    t : float
        Time at the start of the step in s.
    q : ndarray, shape (..., n)
        State at `t`.
    u : ndarray, shape (..., m)
        Input, constant over the step (zero-order hold).
    dt : float
        Step in s.

    Returns
    -------
    ndarray, shape (..., n)
        State at ``t + dt``; the local error is ``O(dt^5)``.

    Raises
    ------
    ValueError
        If `dt` is not finite, or the step overflows floating point.

    Examples
    --------
    >>> from tsfmpc import unicycle
    >>> rk4_step(unicycle, 0.0, np.zeros(3), np.array([1.0, 0.0]), 0.5)
    array([0.5, 0. , 0. ])
    """
    if not callable(f):
        raise TypeError(f"`f` must be callable as f(t, q, u), got {f!r}")
    dt = check_finite_float(dt, "dt")
    k1 = f(t, q, u)
    k2 = f(t + 0.5 * dt, q + 0.5 * dt * k1, u)
    k3 = f(t + 0.5 * dt, q + 0.5 * dt * k2, u)
    k4 = f(t + dt, q + dt * k3, u)
    return np.asarray(q + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def unicycle_rk4(
    x: Any,
    y: Any,
    th: Any,
    cos_th: Any,
    sin_th: Any,
    v: Any,
    w: Any,
    dt: float,
    ops: Ops,
) -> tuple[Any, Any, Any, Any, Any]:
    """One RK4 step of the unicycle with held ``(v, w)``, in closed form.

    The heading rate is constant, so the stages are at ``th``, ``th + w dt/2``
    (twice) and ``th + w dt``, and RK4 gives
    ``x + dt v (cos th0 + 4 cos th_mid + cos th1) / 6`` (same for y with sin).
    ``cos_th, sin_th`` are those of `th`; the ones of the new heading are
    returned so that the next step reuses them (4 trigonometric calls a step).
    """
    th_mid, th_end = th + 0.5 * dt * w, th + dt * w
    cos_end, sin_end = ops.cos(th_end), ops.sin(th_end)
    g = dt * v / 6.0
    x = x + g * (cos_th + 4.0 * ops.cos(th_mid) + cos_end)
    y = y + g * (sin_th + 4.0 * ops.sin(th_mid) + sin_end)
    return x, y, th_end, cos_end, sin_end
