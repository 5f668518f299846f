"""The closed-form Taylor-series predictive law, Eqs. (7)-(19).

With outputs ``y1 = e_x - s e_y`` and ``y2 = e_theta`` (``s = sgn(omega_ref)``),
the first-order Taylor prediction ``y(t + h) = y(t) + h y'(t)`` with the input
held over the horizon, and the cost ``J = |y(t + h)|^2 / 2``, the minimizer is
the unique input with ``y + h y' = 0`` (the input-to-``y'`` map is unimodular)::

    omega = omega_ref + e_theta / h
    v     = (1/h) [ (e_x - s e_y) + (e_y + s e_x)(e_theta + h omega_ref)
                    + h v_ref (cos e_theta - s sin e_theta) ]

which is Eq. (18)-(19) of Yang et al. (2022); the coefficients of their
Eq. (17) are misprinted (``x1 + x2 sgn`` for ``x2 + x1 sgn``), see
``docs/theory.md``. Under this law the outputs obey ``y' + y / h = 0`` exactly.

A compensation ``phi = (phi1, phi2)`` enters in output space, through the same
decoupling, so that ``y_i' = -y_i / h - phi_i`` (used by the fuzzy compensator).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from .._kernels import (
    MIN_H,
    check_law_options,
    check_smoothing,
    error_and_heading,
    split,
    taylor_input,
    taylor_one,
)
from .._ops import ARRAY, SCALAR, Ops
from .._typing import FloatArray
from .._validation import FLOAT64, as_components, as_finite_array
from ..models import ERROR
from ..protocols import Capabilities, ReferenceSample
from .base import Input, KernelController, Point, Pose, overflow_message
from .stability import max_stable_ratio

__all__ = [
    "SampledTaylorMPC",
    "TaylorMPC",
    "max_stable_period",
    "tsmpc_input",
    "tsmpc_outputs",
]

_empty = np.empty  # one lookup in the one-state path, not two


def tsmpc_input(
    e: npt.ArrayLike,
    v_ref: npt.ArrayLike,
    omega_ref: npt.ArrayLike,
    *,
    h: float,
    sign_at_zero: float = 0.0,
    omega_deadband: float = 0.0,
    sign_smoothing: float = 0.0,
) -> FloatArray:
    """Return the Taylor-series MPC input for a tracking error, Eqs. (18)-(19).

    Implements Eq. (18)-(19) of Yang et al. (2022) without fuzzy compensation
    (``u1f = u2f = 0``); the coefficients of Eq. (17) are corrected, see
    ``docs/theory.md``. Vectorized: ``e``, ``v_ref`` and ``omega_ref`` broadcast.

    Parameters
    ----------
    e : array_like, shape (..., 3)
        Tracking error ``(e_x, e_y, e_theta)`` in m, m, rad (robot frame).
    v_ref : array_like, shape (...)
        Reference speed in m/s.
    omega_ref : array_like, shape (...)
        Reference turn rate in rad/s.
    h : float
        Prediction time in s, at least 1e-6 (a microsecond). The outputs
        decay as ``exp(-t / h)``.
    sign_at_zero : float, optional
        The value used for ``sgn(omega_ref)`` where ``|omega_ref| <=
        omega_deadband``; in [-1, 1]. The default 0 is numpy's ``sign(0)`` and
        makes the output ``y1 = e_x``: on straight segments the lateral error is
        then not controlled (a limitation of the paper's law).
    omega_deadband : float, optional
        Turn rates with ``|omega_ref| <= omega_deadband`` (rad/s) count as zero.
        A small deadband (e.g. 1e-9) stops ``sgn`` chattering when
        ``omega_ref`` is zero only up to round-off.
    sign_smoothing : float, optional
        With ``eps > 0``, ``s = tanh(omega_ref / eps)`` instead of ``sgn``: no
        jump of ``v`` where ``omega_ref`` changes sign (an extension, not the
        paper's; ``y' = -y/h`` then holds up to the term ``-s' e_y``).

    Returns
    -------
    ndarray, shape (..., 2)
        Input ``u = (v, omega)`` in m/s, rad/s.

    Raises
    ------
    ValueError
        If an array is non-finite or of the wrong shape, ``h <= 0``,
        `sign_at_zero` is outside [-1, 1] or `omega_deadband` is negative.

    Notes
    -----
    ``v`` jumps by ``-(s_new - s_old) e_y / h`` when ``sgn(omega_ref)``
    switches (figure-eight): ``2 |e_y| / h`` for a full flip.

    Examples
    --------
    At zero error the law returns the feed-forward ``(v_ref, omega_ref)``:

    >>> tsmpc_input([0.0, 0.0, 0.0], 1.5, 0.3, h=0.1)
    array([1.5, 0.3])
    """
    if (  # one well-formed state on floats: the checks below, done inline
        type(e) is np.ndarray
        and e.shape == (3,)
        and e.dtype is FLOAT64
        and type(v_ref) is float
        and type(omega_ref) is float
        and type(h) is float
        and type(sign_at_zero) is float
        and type(omega_deadband) is float
        and type(sign_smoothing) is float
        and MIN_H <= h < math.inf
        and -1.0 <= sign_at_zero <= 1.0
        and 0.0 <= omega_deadband < math.inf
        and 0.0 <= sign_smoothing < math.inf
    ):
        ex, ey, eth = e.tolist()
        if math.isfinite(ex + ey + eth + v_ref + omega_ref):  # all of them finite
            s = SCALAR.sign(omega_ref, omega_deadband, sign_at_zero, sign_smoothing)
            v, w = taylor_input(ex, ey, eth, v_ref, omega_ref, s, h, SCALAR)
            if math.isfinite(v) and math.isfinite(w):
                u = _empty(2)  # (filled: ~0.6x the time of np.array((v, w)))
                u[0], u[1] = v, w
                return u
    e = as_components(e, "e", 3, ERROR)
    v_ref = as_finite_array(v_ref, "v_ref")
    omega_ref = as_finite_array(omega_ref, "omega_ref")
    h, s0, db = check_law_options(h, sign_at_zero, omega_deadband)
    eps = check_smoothing(sign_smoothing)
    if e.ndim == 1 and v_ref.ndim == 0 and omega_ref.ndim == 0:
        # One state: floats through math, ~10x faster than numpy on 0-d arrays.
        ex, ey, eth = e.tolist()
        w_ref = float(omega_ref)
        s = SCALAR.sign(w_ref, db, s0, eps)
        v, w = taylor_input(ex, ey, eth, float(v_ref), w_ref, s, h, SCALAR)
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(_overflow(h))
        return np.array((v, w))
    s = ARRAY.sign(omega_ref, db, s0, eps)
    with np.errstate(over="ignore", invalid="ignore"):
        u = np.stack(
            np.broadcast_arrays(
                *taylor_input(*split(e), v_ref, omega_ref, s, h, ARRAY)
            ),
            -1,
        )
    if not np.isfinite(u).all():
        raise ValueError(_overflow(h))
    return u


def _overflow(h: float) -> str:
    return (
        f"the input overflows for these arguments (h={h!r}, e, v_ref, omega_ref "
        "up to ~1e308 / h): use errors and speeds of a physical scale"
    )


def tsmpc_outputs(
    e: npt.ArrayLike,
    omega_ref: npt.ArrayLike,
    *,
    sign_at_zero: float = 0.0,
    omega_deadband: float = 0.0,
) -> FloatArray:
    """Return the controlled outputs ``y = (e_x - s e_y, e_theta)``, Eq. (7).

    Parameters
    ----------
    e : array_like, shape (..., 3)
        Tracking error ``(e_x, e_y, e_theta)`` in m, m, rad.
    omega_ref : array_like, shape (...)
        Reference turn rate in rad/s; ``s = sgn(omega_ref)``.
    sign_at_zero : float, optional
        ``sgn`` value at zero turn rate, as in :func:`tsmpc_input`.
    omega_deadband : float, optional
        Turn rates up to this magnitude count as zero, as in :func:`tsmpc_input`.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(y1, y2)`` in m and rad.
    """
    e = as_components(e, "e", 3, ERROR)
    omega_ref = as_finite_array(omega_ref, "omega_ref")
    _, s0, db = check_law_options(1.0, sign_at_zero, omega_deadband)
    s = ARRAY.sign(omega_ref, db, s0)
    ex, ey, eth = split(e)
    return np.stack(np.broadcast_arrays(ex - s * ey, eth), -1)


@dataclass(frozen=True, repr=False)
class TaylorMPC(KernelController):
    """The paper's Taylor-series MPC as a controller, ``u = ctrl(t, q, ref)``.

    A thin, stateless callable over :func:`tsmpc_input`: it forms the tracking
    error from the measured pose and the reference sample (Eq. 3, wrapped) and
    applies Eqs. (18)-(19).

    Parameters
    ----------
    h : float
        Prediction time in s, positive.
    sign_at_zero : float, optional
        ``sgn(0)``, see :func:`tsmpc_input`.
    omega_deadband : float, optional
        Deadband on ``omega_ref`` for ``sgn``, see :func:`tsmpc_input`.
    sign_smoothing : float, optional
        ``s = tanh(omega_ref / eps)`` with ``eps > 0``, see :func:`tsmpc_input`.
    period : float or None, keyword-only
        None: the paper's law, evaluated at the sample's start. A control
        period ``Ts`` in s: the law evaluated at mid-sample
        (:mod:`tsfmpc.controllers.midsample`), whose error is second order in
        ``Ts`` instead of first; the controller then runs at that period only.
    passes : int, keyword-only
        Passes of the mid-sample prediction (with a period).

    Notes
    -----
    Like the paper's law it leaves ``e_y`` uncontrolled where ``omega_ref =
    0`` (``simulate`` warns); :class:`~tsfmpc.LookaheadTaylorMPC` does not.
    The sign options exist on the Taylor-series laws only (this and
    :class:`~tsfmpc.TSFMPC`): the other controllers' laws have no
    ``sgn(omega_ref)``.
    Held over a sample it is stable below the period of
    :meth:`largest_stable_period`.

    Examples
    --------
    >>> from tsfmpc import figure_eight
    >>> ctrl = TaylorMPC(h=0.1)
    >>> ref = figure_eight()(0.0)
    >>> ctrl(0.0, ref.q, ref).round(6)   # on the reference: feed-forward
    array([6.708204, 0.      ])
    >>> TaylorMPC(h=0.1, period=0.05).reference_lead  # reference at mid-sample
    0.025
    """

    h: float
    sign_at_zero: float = 0.0
    omega_deadband: float = 0.0
    sign_smoothing: float = 0.0

    #: The paper's law leaves ``e_y`` uncontrolled where ``omega_ref = 0``.
    controls_lateral_on_straights: ClassVar[bool] = False

    #: The written-out law's trailing arguments, each instance's own (set by
    #: _derive, at construction and on loading; a class-level default, not a field).
    _written_out: ClassVar[tuple[float, float, float, float] | None] = None

    def __post_init__(self) -> None:
        super().__post_init__()
        h, s0, db = check_law_options(self.h, self.sign_at_zero, self.omega_deadband)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "sign_at_zero", s0)
        object.__setattr__(self, "omega_deadband", db)
        object.__setattr__(self, "sign_smoothing", check_smoothing(self.sign_smoothing))
        self._derive()

    def _derive(self) -> None:
        # The written-out law's trailing arguments, or None where another law
        # runs (a period's mid-sample prediction, a subclass's own kernel);
        # decided once, not on every call.
        written_out = self.period is None and type(self).kernel is TaylorMPC.kernel
        params = (self.h, self.omega_deadband, self.sign_at_zero, self.sign_smoothing)
        object.__setattr__(self, "_written_out", params if written_out else None)

    def __getstate__(self) -> dict[str, Any]:
        """Return the fields only (a pickle as before the derived state was kept)."""
        return {k: v for k, v in self.__dict__.items() if k != "_written_out"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore the fields and derive the rest (older pickles too)."""
        self.__dict__.update(state)
        self._derive()

    def capabilities(self) -> Capabilities:
        """Return the period, lead, lateral behaviour and ``omega`` deadband."""
        return Capabilities(
            period=self.period,
            reference_lead=self.reference_lead,
            controls_lateral_on_straights=False,
            omega_deadband=self.omega_deadband,
        )

    def largest_stable_period(self, reference: ReferenceSample) -> float:
        """Return the largest stable control period (s) on `reference`.

        From the linearized sampled loop at the reference's largest
        ``|omega_r|`` (:func:`~tsfmpc.controllers.stability.max_stable_ratio`,
        for this variant): ``2h`` on straight lines, ``0.93 h`` at
        ``|omega_r| h = 1`` for the law at the sample's start.
        """
        omega_max = float(np.max(np.abs(reference.omega)))
        passes = 0 if self.period is None else self.passes
        return self.h * max_stable_ratio(omega_max * self.h, passes=passes)

    def sign(self, omega_ref: Any, ops: Ops = ARRAY) -> Any:
        """``s = sgn(omega_ref)`` with this law's deadband, zero value, smoothing."""
        return ops.sign(
            omega_ref, self.omega_deadband, self.sign_at_zero, self.sign_smoothing
        )

    def _one(self, q: Pose, ref: Point) -> tuple[float, float]:
        params = self._written_out
        if params is None:
            return super()._one(q, ref)  # another law than written out
        # unpacked, then passed by position: ~15 % cheaper than three stars
        try:
            x, y, th = q
            x_r, y_r, th_r, v_r, w_r = ref
        except ValueError:  # (a ValueError is this method's overflow)
            raise TypeError(
                f"a pose is 3 floats and a reference point 5, got {q!r} and {ref!r}"
            ) from None
        h, deadband, at_zero, smoothing = params
        try:
            v, w = taylor_one(
                x, y, th, x_r, y_r, th_r, v_r, w_r, h, deadband, at_zero, smoothing
            )
        except (OverflowError, ValueError):  # math's domain/range errors
            v = w = math.nan
        if not math.isfinite(v + w):
            raise ValueError(overflow_message(self))
        return v, w

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return Eqs. (18)-(19) at pose `q`, on components."""
        ex, ey, eth, heading = error_and_heading(*q, *q_r, ops)
        s = ops.sign(w_r, self.omega_deadband, self.sign_at_zero, self.sign_smoothing)
        return taylor_input(ex, ey, eth, v_r, w_r, s, self.h, ops, 0.0, 0.0, heading)


def SampledTaylorMPC(  # CamelCase: the name of the class it replaces
    h: float,
    period: float,
    passes: int = 1,
    sign_at_zero: float = 0.0,
    omega_deadband: float = 0.0,
) -> TaylorMPC:
    """Return ``TaylorMPC(h, ..., period=period, passes=passes)`` (an alias).

    The mid-sample Taylor-series law, kept under its former name.

    Parameters
    ----------
    h : float
        Prediction time in s.
    period : float
        The control period ``Ts`` in s over which the input is held.
    passes : int, optional
        Fixed-point passes of the mid-sample prediction.
    sign_at_zero : float, optional
        ``sgn(0)``, see :func:`tsmpc_input`.
    omega_deadband : float, optional
        Deadband on ``omega_ref``, see :func:`tsmpc_input`.

    Returns
    -------
    TaylorMPC
        The controller.

    Examples
    --------
    >>> SampledTaylorMPC(h=0.1, period=0.02).reference_lead
    0.01
    """
    return TaylorMPC(h, sign_at_zero, omega_deadband, period=period, passes=passes)


def max_stable_period(
    omega_h: float,
    variant: str = "plain",
    *,
    k_v: float = 1.0,
    k_omega: float = 1.0,
) -> float:
    """Return ``Ts / h`` as :func:`max_stable_ratio` does (deprecated).

    It returns ``Ts / h`` (not a period); ``variant='midpoint'`` is
    ``passes=1``.

    Parameters
    ----------
    omega_h : float
        ``|omega_r| h``, >= 0.
    variant : {'plain', 'midpoint'}, optional
        The law at the sample's start, or at mid-sample with one pass.
    k_v, k_omega : float, optional
        Actuator gains of the plant.

    Returns
    -------
    float
        The bound on ``Ts / h``.
    """
    warnings.warn(
        "max_stable_period is deprecated (it returns Ts/h, not a period): use "
        "max_stable_ratio(omega_h, passes=0 or 1)",
        DeprecationWarning,
        stacklevel=2,
    )
    if variant not in ("plain", "midpoint"):
        raise ValueError(f"`variant` must be 'plain' or 'midpoint', got {variant!r}")
    passes = 0 if variant == "plain" else 1
    return max_stable_ratio(omega_h, passes=passes, k_v=k_v, k_omega=k_omega)
