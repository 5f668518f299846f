"""The Taylor-series design on a look-ahead point: it also converges on straight lines.

The paper's outputs ``(e_x - s e_y, e_theta)`` leave ``e_y`` uncontrolled where
``omega_r = 0``. Choosing instead the point ``P = p + b (cos theta, sin theta)``
a distance ``b`` ahead of the axle, and its reference ``P_r = p_r + b (cos
theta_r, sin theta_r)``, the output ``y = P_r - P`` (world frame) has

    y' = P_r' - R(theta) (v, b omega)

so the input enters through an invertible matrix for any ``b != 0``. The same
Taylor-series design as the paper's (first-order prediction ``y(t + h) = y + h
y'``, minimized over a held input) gives ``y + h y' = 0``, that is, in the
robot frame (``z = R(theta)^T y``, ``f = R(theta)^T P_r'``)::

    v = f_1 + z_1 / h,        b omega = f_2 + z_2 / h,
    P_r' = v_r (cos theta_r, sin theta_r) + b omega_r (-sin theta_r, cos theta_r)

and ``P`` converges to ``P_r`` as ``exp(-t / h)`` on every reference: straight
lines, curves, turns on the spot. ``v`` is the projection of the point's
desired velocity on the heading: the law backs up only when that velocity
points behind the robot (the error, or the reference's own motion, is behind).

The heading is not an output: it follows, at the rate ``v_r / b``. Two
consequences, both handled here:

* **Direction of travel.** For ``v_r b < 0`` the heading dynamics is unstable,
  so ``b`` takes the sign of ``v_r`` (a point behind the axle when the
  reference is driven backwards): ``b = sgn(v_r) |b|`` (``+`` at ``v_r = 0``).
* **Held input.** Held over a period ``Ts``, the linearized one-sample map on a
  straight line has the point's along-track mode ``1 - a`` (``a = Ts / h``) and
  a lateral-heading block with characteristic polynomial
  ``lambda^2 + (a + c + ac/2 - 2) lambda + 1 - a - c + ac/2`` (law at the
  sample's start) or ``lambda^2 + (a + c + ac - 2) lambda + 1 - a - c``
  (mid-sample, one pass), ``c = Ts v_r / b``. Jury's test gives the bounds of
  :func:`max_heading_ratio`: ``c < 2 - a`` and ``c < (4 - 2a) / (2 + a)``
  (checked with sympy in ``docs/derivation.py``). A fixed ``b`` therefore fails
  at speed (maneuver 1 at 6.7 m/s, 20 Hz, ``b = 0.2``: ``c = 1.7``). With a
  period the distance is scheduled on the reference speed,
  ``|b| = max(b_0, |v_r| tau)`` with ``tau = Ts / (1 - a_max / 2)``
  (:func:`lookahead_time`), which keeps ``c <= 1 - a_max/2``, inside both
  bounds for every ``a_max < 2``.

An extension (``docs/controllers.md``; the compensator on these outputs in
``docs/fuzzy.md``); not the paper's law.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from .._ops import ARRAY, Ops
from .._typing import FloatArray
from .._validation import as_components, check_finite_float, check_positive
from ..models import POSE
from ..protocols import ReferenceSample
from .base import Input, KernelController, Pose
from .stability import frozen_time_stable_period

__all__ = [
    "KeptSchedule",
    "LookaheadTaylorMPC",
    "check_lookahead",
    "lookahead_distance",
    "lookahead_input",
    "lookahead_terms",
    "lookahead_time",
    "max_heading_ratio",
]


def max_heading_ratio(a: float, *, midsample: bool) -> float:
    """Return the largest stable ``c = Ts v_r / b`` of the held look-ahead law.

    The lateral-heading block of the one-sample map on a straight line,
    linearized at zero error (see the module's description), is stable iff
    ``a = Ts / h < 2`` and ``c < 2 - a`` (law at the sample's start) or
    ``c < (4 - 2a) / (2 + a)`` (mid-sample, one pass).

    Parameters
    ----------
    a : float
        ``Ts / h`` (with a compensator: ``Ts (1/h + K)``), in [0, 2).
    midsample : bool
        Whether the law is evaluated at mid-sample (``period=`` given).

    Returns
    -------
    float
        The bound on ``Ts v_r / b``.

    Examples
    --------
    >>> max_heading_ratio(0.25, midsample=False)
    1.75
    >>> round(max_heading_ratio(0.25, midsample=True), 4)
    1.5556
    """
    a = check_finite_float(a, "a")
    if not 0.0 <= a < 2.0:
        raise ValueError(f"`a` must be in [0, 2), got {a}")
    return (4.0 - 2.0 * a) / (2.0 + a) if midsample else 2.0 - a


def lookahead_time(period: float, rate: float) -> float:
    """Return the schedule ``tau`` of ``|b| = max(b_0, |v_r| tau)`` for a period.

    ``tau = Ts / (1 - Ts rate / 2)``: the heading's sampled rate ``c = Ts v_r /
    b`` is then at most ``1 - a / 2`` with ``a = Ts rate``, which is inside
    both bounds of :func:`max_heading_ratio` for every ``a < 2``.

    Parameters
    ----------
    period : float
        The control period ``Ts`` in s.
    rate : float
        The fastest decay rate of the point's error in 1/s: ``1/h``, plus the
        compensator's largest sector slope if there is one.

    Returns
    -------
    float
        ``tau`` in s.

    Raises
    ------
    ValueError
        If ``Ts rate >= 2``: the point's error itself then grows each sample.
    """
    ts, rate = check_positive(period, "period"), check_positive(rate, "rate")
    a = ts * rate
    if a >= 2.0:
        raise ValueError(
            f"`period` must be below 2 / rate = {2.0 / rate:.6g} s for the "
            f"look-ahead design (its point error scales by 1 - Ts rate = "
            f"{1.0 - a:.3g} per sample), got {ts}"
        )
    return ts / (1.0 - 0.5 * a)


def check_lookahead(lookahead: Any, tau: Any, name: str = "lookahead") -> float:
    """Validate a look-ahead distance (non-zero, finite) and return it."""
    b = check_finite_float(lookahead, name)
    if b == 0.0:
        raise ValueError(f"`{name}` must be non-zero (the axle itself is singular)")
    if tau is not None:
        t = check_finite_float(tau, "lookahead_time")
        if t < 0.0:
            raise ValueError(f"`lookahead_time` must be >= 0, got {t}")
    return b


def lookahead_distance(b0: float, tau: float, v_r: Any, ops: Ops) -> Any:
    """``b = sgn(v_r) max(|b0|, |v_r| tau)`` with the sign of `b0` kept.

    A positive `b0` is a point ahead in the direction of travel (``sgn(0) =
    +1``); floats or arrays.
    """
    sign = ops.sign(v_r, 0.0, 1.0)
    if tau == 0.0:
        return sign * b0
    m = abs(v_r) * tau - abs(b0)
    return sign * (b0 + (0.5 if b0 > 0.0 else -0.5) * (m + abs(m)))


def lookahead_terms(
    q: Pose, q_r: Pose, v_r: Any, w_r: Any, b: Any, ops: Ops
) -> tuple[Any, Any, Any, Any]:
    """Return ``(z1, z2, f1, f2)``: the point's error and feed-forward, robot frame.

    ``z = R(theta)^T (P_r - P)`` in m and ``f = R(theta)^T P_r'`` in m/s.
    """
    (x, y, th), (x_r, y_r, th_r) = q, q_r
    c, s = ops.cos(th), ops.sin(th)
    c_r, s_r = ops.cos(th_r), ops.sin(th_r)
    ex = x_r + b * c_r - (x + b * c)
    ey = y_r + b * s_r - (y + b * s)
    fx = v_r * c_r - b * w_r * s_r
    fy = v_r * s_r + b * w_r * c_r
    return c * ex + s * ey, c * ey - s * ex, c * fx + s * fy, c * fy - s * fx


def lookahead_input(
    z1: Any, z2: Any, f1: Any, f2: Any, b: Any, h: float, psi1: Any, psi2: Any
) -> Input:
    """``v = f1 + z1/h + psi1``, ``omega = (f2 + z2/h + psi2) / b``.

    So that ``z_i' = -z_i / h - psi_i`` up to the frame's rotation (which
    leaves ``|z|`` unchanged).
    """
    return f1 + z1 / h + psi1, (f2 + z2 / h + psi2) / b


@dataclass(frozen=True, repr=False)
class LookaheadTaylorMPC(KernelController):
    """Taylor-series law on a point ahead of the axle, ``u = ctrl(t, q, ref)``.

    Parameters
    ----------
    h : float
        Prediction time in s: the point's error decays as ``exp(-t / h)``.
    lookahead : float, optional
        ``b_0`` in m, non-zero: how far ahead of the axle, in the direction of
        travel, the controlled point is at least (negative: behind it, whose
        heading dynamics is unstable; for tests). The point is behind the axle
        where ``v_r < 0``: a reversing path needs no other setting.
    lookahead_time : float or None, optional
        ``tau`` in s of the schedule ``|b| = max(|b_0|, |v_r| tau)``. None
        (default): 0 without a period, and with one the value of
        :func:`lookahead_time` that keeps the held heading loop stable at
        every speed; 0 holds ``|b| = |b_0|``.
    period : float or None, keyword-only
        None: evaluated at the sample's start; a control period in s: at
        mid-sample (see :class:`~tsfmpc.controllers.base.KernelController`).
    passes : int, keyword-only
        Passes of the mid-sample prediction (with a period).

    Attributes
    ----------
    applied_lookahead_time : float
        The ``tau`` in use.

    Notes
    -----
    :meth:`largest_stable_period` is the frozen-time linearization of this
    controller's held loop at other periods, with its schedule kept.

    Examples
    --------
    >>> from tsfmpc import line
    >>> ref = line(speed=1.0)(0.0)
    >>> LookaheadTaylorMPC(h=0.5)(0.0, ref.q, ref).round(12)  # feed-forward
    array([1., 0.])
    >>> round(LookaheadTaylorMPC(h=0.1, period=0.05).applied_lookahead_time, 4)
    0.0667
    """

    h: float
    lookahead: float = 0.2
    lookahead_time: float | None = None
    applied_lookahead_time: float = field(init=False, repr=False, compare=False)

    controls_lateral_on_straights: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        h = check_positive(self.h, "h")
        object.__setattr__(self, "h", h)
        b = check_lookahead(self.lookahead, self.lookahead_time)
        object.__setattr__(self, "lookahead", b)
        tau = self.lookahead_time
        if tau is None:
            tau = 0.0 if self.period is None else lookahead_time(self.period, 1.0 / h)
        object.__setattr__(self, "applied_lookahead_time", float(tau))

    def largest_stable_period(self, reference: ReferenceSample) -> float:
        """Return the largest stable control period (s) on `reference` (frozen time).

        :func:`~tsfmpc.controllers.stability.frozen_time_stable_period` of
        this controller at each trial period, its schedule ``tau`` kept.
        """
        return frozen_time_stable_period(KeptSchedule(self), reference)

    def distance(self, v_ref: npt.ArrayLike) -> FloatArray:
        """Return the look-ahead distance ``b`` (m) at reference speed(s) `v_ref`."""
        v = np.asarray(v_ref, dtype=float)
        return np.asarray(
            lookahead_distance(self.lookahead, self.applied_lookahead_time, v, ARRAY),
            dtype=float,
        )

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return ``y + h y' = 0`` on the look-ahead point at `q`."""
        b = lookahead_distance(self.lookahead, self.applied_lookahead_time, v_r, ops)
        z1, z2, f1, f2 = lookahead_terms(q, q_r, v_r, w_r, b, ops)
        return lookahead_input(z1, z2, f1, f2, b, self.h, 0.0, 0.0)

    def outputs(self, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the controlled output ``y = P_r - P`` (world frame, m)."""
        q = as_components(q, "q", 3, POSE)
        b = self.distance(ref.v)
        th, th_r = q[..., 2], ref.q[..., 2]
        return np.stack(
            [
                ref.q[..., 0] + b * np.cos(th_r) - q[..., 0] - b * np.cos(th),
                ref.q[..., 1] + b * np.sin(th_r) - q[..., 1] - b * np.sin(th),
            ],
            -1,
        )


@dataclass(frozen=True)
class KeptSchedule:
    """``build(Ts)`` of a look-ahead controller at other periods, ``tau`` kept.

    For :func:`~tsfmpc.controllers.stability.frozen_time_stable_period`
    (hashable, so the bound is cached): the controller as designed, held
    over another period. Without a period, the controller itself.

    Parameters
    ----------
    controller : LookaheadTaylorMPC or TSFMPC
        A controller with ``period``, ``lookahead_time`` and
        ``applied_lookahead_time``.
    """

    controller: Any

    def __call__(self, period: float) -> Any:
        """Return the controller at `period` with its schedule."""
        c = self.controller
        if c.period is None:
            return c
        return replace(c, period=period, lookahead_time=c.applied_lookahead_time)
