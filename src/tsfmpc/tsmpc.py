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

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from ._ops import ARRAY, SCALAR, Ops
from ._typing import FloatArray
from ._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
)
from .models import ERROR, POSE, _split, _tracking_error, _tracking_error_one
from .trajectories import ReferenceSample

__all__ = ["TaylorMPC", "tsmpc_input", "tsmpc_outputs"]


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
        Prediction time in s, positive. The outputs decay as ``exp(-t / h)``.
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
    e = as_components(e, "e", 3, ERROR)
    v_ref = as_finite_array(v_ref, "v_ref")
    omega_ref = as_finite_array(omega_ref, "omega_ref")
    h, s0, db = _check_law_options(h, sign_at_zero, omega_deadband)
    eps = _check_smoothing(sign_smoothing)
    if e.ndim == 1 and v_ref.ndim == 0 and omega_ref.ndim == 0:
        # One state: floats through math, ~10x faster than numpy on 0-d arrays.
        ex, ey, eth = e.tolist()
        w_ref = float(omega_ref)
        s = SCALAR.sign(w_ref, db, s0, eps)
        return np.array(_tsmpc_input(ex, ey, eth, float(v_ref), w_ref, s, h, SCALAR))
    s = ARRAY.sign(omega_ref, db, s0, eps)
    u = _tsmpc_input(*_split(e), v_ref, omega_ref, s, h, ARRAY)
    return np.stack(np.broadcast_arrays(*u), -1)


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
    _, s0, db = _check_law_options(1.0, sign_at_zero, omega_deadband)
    s = ARRAY.sign(omega_ref, db, s0)
    ex, ey, eth = _split(e)
    return np.stack(np.broadcast_arrays(ex - s * ey, eth), -1)


@dataclass(frozen=True)
class TaylorMPC:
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

    Examples
    --------
    >>> from tsfmpc import figure_eight
    >>> ctrl = TaylorMPC(h=0.1)
    >>> ref = figure_eight()(0.0)
    >>> ctrl(0.0, ref.q, ref).round(6)   # on the reference: feed-forward
    array([6.708204, 0.      ])
    """

    h: float
    sign_at_zero: float = 0.0
    omega_deadband: float = 0.0
    sign_smoothing: float = 0.0

    #: The paper's law leaves ``e_y`` uncontrolled where ``omega_ref = 0``;
    #: :func:`~tsfmpc.simulate.simulate` warns when that happens.
    controls_lateral_on_straights: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _set_law_options(self)
        object.__setattr__(
            self, "sign_smoothing", _check_smoothing(self.sign_smoothing)
        )

    def max_stable_period(self, omega_ref_max: float) -> float:
        """Return the largest stable control period (s) for this ``|omega_r|``.

        The input held over each sample, from the linearized sampled loop
        (:func:`~tsfmpc.sampled.max_stable_period`): ``2h`` on straight lines,
        ``0.93 h`` at ``|omega_r| h = 1``. :func:`~tsfmpc.simulate.simulate`
        warns above it.
        """
        from .sampled import max_stable_period

        return self.h * max_stable_period(abs(float(omega_ref_max)) * self.h)

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` tracking the reference sample `ref`.

        Parameters
        ----------
        t : float
            Time in s (unused; the law is static).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s) ``(x, y, theta)``.
        ref : ReferenceSample
            The reference at time `t`: ``q (3,)`` (or ``(N, 3)``), ``v``, ``omega``.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)``.
        """
        q = as_components(q, "q", 3, POSE)
        return self._input(q, ref)

    def _input(
        self,
        q: FloatArray,
        ref: ReferenceSample,
        compensation: Callable[..., tuple[Any, Any]] | None = None,
    ) -> FloatArray:
        """Apply the law, with output-space compensation ``phi``.

        ``phi = compensation(e_x, e_y, e_theta, s, v_ref)``, on floats (one
        robot) or arrays.
        """
        if q.ndim == 1 and ref.q.ndim == 1:
            # One robot: plain floats through math are ~10x faster than numpy.
            ex, ey, eth = _tracking_error_one(q, ref.q)
            w_ref = float(ref.omega)
            s = SCALAR.sign(
                w_ref, self.omega_deadband, self.sign_at_zero, self.sign_smoothing
            )
            v_ref = float(ref.v)
            phi = (
                (0.0, 0.0)
                if compensation is None
                else compensation(ex, ey, eth, s, v_ref)
            )
            u = _tsmpc_input(ex, ey, eth, v_ref, w_ref, s, self.h, SCALAR, *phi)
            return np.array(u)
        ex, ey, eth = _tracking_error(*_split(q), *_split(ref.q), ARRAY)
        s = ARRAY.sign(
            ref.omega, self.omega_deadband, self.sign_at_zero, self.sign_smoothing
        )
        phi = (
            (0.0, 0.0) if compensation is None else compensation(ex, ey, eth, s, ref.v)
        )
        u = _tsmpc_input(ex, ey, eth, ref.v, ref.omega, s, self.h, ARRAY, *phi)
        return np.stack(np.broadcast_arrays(*u), -1)


def _set_law_options(law: Any) -> None:
    """Validate and store ``h``, ``sign_at_zero``, ``omega_deadband`` of a law."""
    h, s0, db = _check_law_options(law.h, law.sign_at_zero, law.omega_deadband)
    object.__setattr__(law, "h", h)
    object.__setattr__(law, "sign_at_zero", s0)
    object.__setattr__(law, "omega_deadband", db)


def _check_smoothing(sign_smoothing: Any) -> float:
    eps = check_finite_float(sign_smoothing, "sign_smoothing")
    if eps < 0.0:
        raise ValueError(f"`sign_smoothing` must be >= 0, got {eps}")
    return eps


def _check_law_options(
    h: Any, sign_at_zero: Any, omega_deadband: Any
) -> tuple[float, float, float]:
    h = check_positive(h, "h")
    s0 = check_finite_float(sign_at_zero, "sign_at_zero")
    if not -1.0 <= s0 <= 1.0:
        raise ValueError(f"`sign_at_zero` must be in [-1, 1], got {s0}")
    db = check_finite_float(omega_deadband, "omega_deadband")
    if db < 0.0:
        raise ValueError(f"`omega_deadband` must be >= 0, got {db}")
    return h, s0, db


def _tsmpc_input(
    ex: Any,
    ey: Any,
    eth: Any,
    v_ref: Any,
    omega_ref: Any,
    s: Any,
    h: float,
    ops: Ops,
    phi1: Any = 0.0,
    phi2: Any = 0.0,
) -> tuple[Any, Any]:
    """Eqs. (18)-(19) on components, with output-space compensation ``phi``.

    ``omega`` solves ``e_theta' = -e_theta/h - phi2``; ``v`` solves
    ``y1' = -y1/h - phi1`` given that ``omega`` (Eq. 20 for ``y1'``).
    """
    omega = omega_ref + eth / h + phi2
    v = (
        (ex - s * ey) / h
        + (ey + s * ex) * omega
        + v_ref * (ops.cos(eth) - s * ops.sin(eth))
        + phi1
    )
    return v, omega
