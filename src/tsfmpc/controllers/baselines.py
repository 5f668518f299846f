"""Baseline tracking controllers on the same interface, ``u = ctrl(t, q, ref)``.

Two controllers a reader compares the Taylor-series law against:

* :class:`Kanayama`: the nonlinear tracking law of Kanayama, Kimura, Miyazaki
  and Noguchi (1990), ``v = v_r cos e_theta + K_x e_x``, ``omega = omega_r +
  v_r (K_y e_y + K_theta sin e_theta)``; Lyapunov-stable for ``v_r > 0``.
* :class:`LQRTracker`: a linear-quadratic regulator on the error model
  linearized about the reference, its gain recomputed from ``(v_r, omega_r)``
  at every call (gain scheduling with the exact Riccati solution).

Both use the robot-frame error of Eq. (3) with the heading error wrapped, and
both control the lateral error on straight segments (unlike the paper's law).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._kernels import error_components
from .._ops import SCALAR, Ops
from .._typing import FloatArray
from .._validation import as_finite_array, check_finite_float, check_positive
from .base import Input, KernelController, Pose

__all__ = ["Kanayama", "LQRTracker", "lqr_cost_to_go", "lqr_gain"]


@dataclass(frozen=True, repr=False)
class Kanayama(KernelController):
    """Kanayama et al. (1990) tracking controller, ``u = ctrl(t, q, ref)``.

    Parameters
    ----------
    k_x : float, optional
        Longitudinal gain in 1/s.
    k_y : float, optional
        Lateral gain in 1/m^2 (multiplied by ``v_r``).
    k_theta : float, optional
        Heading gain in 1/m (multiplied by ``v_r``).
    period : float or None, keyword-only
        None: evaluated at the sample's start; a control period in s: at
        mid-sample (see :class:`~tsfmpc.controllers.base.KernelController`).
    passes : int, keyword-only
        Passes of the mid-sample prediction (with a period).

    Notes
    -----
    Linearized on a straight reference, the lateral loop has the poles of
    ``s^2 + v_r k_theta s + v_r^2 k_y``: with ``k_y = k_theta^2 / 4`` a double
    pole at ``-v_r k_theta / 2``. The defaults ``(10, 4, 4)`` put it at
    ``-2 v_r`` (2-13 /s on the paper's references, whose speed is 1-6.7 m/s) and
    ``e_x`` at the rate 10/s of the paper's law at ``h = 0.1`` s. The 1990
    paper's ``(10, 64, 16)`` suit slow robots: on maneuver 2 (6 m/s, 20 m away)
    they ask for 1e4 rad/s and the 1 kHz sampled loop fails. With ``v_r = 0``
    only ``e_x`` is controlled. No sampled stability bound is derived in
    closed form: :meth:`largest_stable_period` is the frozen-time
    linearization of :class:`~tsfmpc.controllers.base.KernelController`.

    Examples
    --------
    >>> from tsfmpc import figure_eight
    >>> ref = figure_eight()(0.0)
    >>> Kanayama()(0.0, ref.q, ref).round(6)  # on the reference: feed-forward
    array([6.708204, 0.      ])
    """

    k_x: float = 10.0
    k_y: float = 4.0
    k_theta: float = 4.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("k_x", "k_y", "k_theta"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return Kanayama's law at pose `q`, on components."""
        ex, ey, eth = error_components(*q, *q_r, ops)
        v = v_r * ops.cos(eth) + self.k_x * ex
        omega = w_r + v_r * (self.k_y * ey + self.k_theta * ops.sin(eth))
        return v, omega


#: Input matrix of the linearized error model (feedback ``u1 = v - v_r cos e_theta``,
#: ``u2 = omega - omega_r``).
_B = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])


def lqr_gain(
    v_ref: float,
    omega_ref: float,
    q_weights: npt.ArrayLike = (100.0, 100.0, 100.0),
    r_weights: npt.ArrayLike = (1.0, 1.0),
) -> FloatArray:
    """Return the LQR gain ``K (2, 3)`` of the error model linearized at a reference.

    The model ``e' = A e + B u`` with ``A = [[0, omega_r, 0], [-omega_r, 0, v_r],
    [0, 0, 0]]`` and ``B = [[-1, 0], [0, 0], [0, -1]]``; ``u = -K e`` minimizes
    ``int e' Q e + u' R u dt``. The Riccati equation is solved through the
    stable invariant subspace of the Hamiltonian matrix (a 6x6 eigenproblem,
    10x faster than ``scipy.linalg.solve_continuous_are``, same result to
    round-off).

    Parameters
    ----------
    v_ref, omega_ref : float
        The reference's speed (m/s) and turn rate (rad/s).
    q_weights : array_like, shape (3,), optional
        Diagonal of ``Q`` for ``(e_x, e_y, e_theta)``, positive.
    r_weights : array_like, shape (2,), optional
        Diagonal of ``R`` for ``(u1, u2)``, positive.

    Returns
    -------
    ndarray, shape (2, 3)
        The gain.

    Raises
    ------
    ValueError
        If ``v_ref = omega_ref = 0`` (``e_y`` is then not stabilizable).
    """
    v, w, q, r = _checked(v_ref, omega_ref, q_weights, r_weights)
    return _lqr_gain(v, w, q, 1.0 / r)


def lqr_cost_to_go(
    v_ref: float,
    omega_ref: float,
    q_weights: npt.ArrayLike = (100.0, 100.0, 100.0),
    r_weights: npt.ArrayLike = (1.0, 1.0),
) -> FloatArray:
    """Return the Riccati solution ``P (3, 3)``: the LQR's cost-to-go ``e' P e``.

    Of the model and cost of :func:`lqr_gain` (whose gain is ``R^-1 B' P``),
    solved the same way.

    Parameters
    ----------
    v_ref, omega_ref, q_weights, r_weights : float or array_like
        The reference's speed and turn rate and the weights, as in
        :func:`lqr_gain`.

    Returns
    -------
    ndarray, shape (3, 3)
        ``P``, symmetric positive definite.

    Raises
    ------
    ValueError
        Where :func:`lqr_gain` does.
    """
    v, w, q, r = _checked(v_ref, omega_ref, q_weights, r_weights)
    return _riccati(v, w, q, 1.0 / r)


def _checked(
    v_ref: Any, omega_ref: Any, q_weights: Any, r_weights: Any
) -> tuple[float, float, FloatArray, FloatArray]:
    v = check_finite_float(v_ref, "v_ref")
    w = check_finite_float(omega_ref, "omega_ref")
    q = as_finite_array(q_weights, "q_weights")
    r = as_finite_array(r_weights, "r_weights")
    if q.shape != (3,) or r.shape != (2,) or q.min() <= 0 or r.min() <= 0:
        raise ValueError(
            "`q_weights` and `r_weights` must be 3 and 2 positive numbers, "
            f"got {q.tolist()} and {r.tolist()}"
        )
    return v, w, q, r


def _riccati(v_r: float, w_r: float, q: FloatArray, r_inv: FloatArray) -> FloatArray:
    # Hamiltonian [[A, -B R^-1 B'], [-Q, -A']] filled in place (np.block is slow)
    hamiltonian = np.zeros((6, 6))
    hamiltonian[0, 1], hamiltonian[1, 0], hamiltonian[1, 2] = w_r, -w_r, v_r
    hamiltonian[3, 4], hamiltonian[4, 3], hamiltonian[5, 4] = w_r, -w_r, -v_r
    hamiltonian[0, 3], hamiltonian[2, 5] = -r_inv[0], -r_inv[1]  # B R^-1 B' diag
    hamiltonian[3, 0], hamiltonian[4, 1], hamiltonian[5, 2] = -q[0], -q[1], -q[2]
    eigenvalues, vectors = np.linalg.eig(hamiltonian)
    stable = vectors[:, eigenvalues.real < 0.0]
    if stable.shape[1] != 3 or np.min(np.abs(eigenvalues.real)) < 1e-9:
        why = (
            "`v_ref` and `omega_ref` both zero: e_y cannot be steered"
            if v_r == 0.0 and w_r == 0.0
            else "the Riccati solution is ill-conditioned: `v_ref`, `omega_ref` "
            "or the weights are far from a physical scale"
        )
        raise ValueError(
            "the linearized error model is not stabilizable at "
            f"v_ref={v_r}, omega_ref={w_r}: {why}"
        )
    p = np.real(np.linalg.solve(stable[:3].T, stable[3:].T)).T  # U2 U1^-1
    symmetric: FloatArray = 0.5 * (p + p.T)
    return symmetric


def _lqr_gain(v_r: float, w_r: float, q: FloatArray, r_inv: FloatArray) -> FloatArray:
    p = _riccati(v_r, w_r, q, r_inv)
    # K = R^-1 B' P with B' = [[-1, 0, 0], [0, 0, -1]]
    return np.stack([-r_inv[0] * p[0], -r_inv[1] * p[2]])


@functools.lru_cache(maxsize=4096)
def _scheduled_gain(
    v_r: float, w_r: float, q: tuple[float, ...], r: tuple[float, ...]
) -> FloatArray:
    """Return :func:`_lqr_gain` at ``(v_r, w_r)``, read-only, memoized.

    A gain depends on the reference's ``(v_r, w_r)`` only: constant segments
    and the stability check's repeated surveys of one reference solve each
    Riccati equation once (the same numbers: the same function of the same
    floats).
    """
    gain = _lqr_gain(v_r, w_r, np.array(q), 1.0 / np.array(r))
    gain.flags.writeable = False
    return gain


@dataclass(frozen=True, repr=False)
class LQRTracker(KernelController):
    """Gain-scheduled LQR on the linearized error model, ``u = ctrl(t, q, ref)``.

    ``v = v_r cos e_theta - K_1 e``, ``omega = omega_r - K_2 e`` with ``K`` from
    :func:`lqr_gain` at the current ``(v_r, omega_r)``.

    Parameters
    ----------
    q_weights : tuple of float, optional
        State weights for ``(e_x, e_y, e_theta)``. The defaults with
        ``R = I`` give ``e_x`` and ``e_theta`` the rate 10/s of the paper's law
        at ``h = 0.1`` s.
    r_weights : tuple of float, optional
        Input weights for ``(v, omega)``.
    min_speed : float, optional
        The gain is scheduled at ``|v_r| >= min_speed`` (m/s, keeping its
        sign) so that a stopped reference does not make ``e_y`` unstabilizable.
    period : float or None, keyword-only
        None: evaluated at the sample's start; a control period in s: at
        mid-sample (see :class:`~tsfmpc.controllers.base.KernelController`).
    passes : int, keyword-only
        Passes of the mid-sample prediction (with a period).

    Examples
    --------
    >>> from tsfmpc import figure_eight
    >>> ref = figure_eight()(0.0)
    >>> LQRTracker()(0.0, ref.q, ref).round(6)  # on the reference: feed-forward
    array([6.708204, 0.      ])
    """

    q_weights: tuple[float, float, float] = (100.0, 100.0, 100.0)
    r_weights: tuple[float, float] = (1.0, 1.0)
    min_speed: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("q_weights", "r_weights"):
            if np.ndim(getattr(self, name)) != 1:
                raise TypeError(
                    f"`{name}` must be a sequence of positive numbers, "
                    f"got {getattr(self, name)!r}"
                )
        q = tuple(check_positive(v, "q_weights") for v in self.q_weights)
        r = tuple(check_positive(v, "r_weights") for v in self.r_weights)
        if len(q) != 3 or len(r) != 2:
            raise ValueError(
                "`q_weights` and `r_weights` must have 3 and 2 entries, "
                f"got {len(q)} and {len(r)}"
            )
        object.__setattr__(self, "q_weights", q)
        object.__setattr__(self, "r_weights", r)
        object.__setattr__(
            self, "min_speed", check_positive(self.min_speed, "min_speed")
        )

    def gain(self, v_ref: float, omega_ref: float) -> FloatArray:
        """Return the scheduled gain ``K (2, 3)`` at ``(v_ref, omega_ref)``."""
        gain: FloatArray = self._gain(v_ref, omega_ref).copy()
        return gain

    def _gain(self, v_ref: float, omega_ref: float) -> FloatArray:
        v = float(v_ref)
        if abs(v) < self.min_speed:
            v = self.min_speed if v >= 0.0 else -self.min_speed
        return _scheduled_gain(v, float(omega_ref), self.q_weights, self.r_weights)

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return the scheduled LQR law at pose `q`, on components.

        For per-robot reference samples the gain is computed per robot.
        """
        ex, ey, eth = error_components(*q, *q_r, ops)
        if ops is SCALAR:
            (k1, k2) = self._gain(v_r, w_r).tolist()
            v = v_r * ops.cos(eth) - (k1[0] * ex + k1[1] * ey + k1[2] * eth)
            omega = w_r - (k2[0] * ex + k2[1] * ey + k2[2] * eth)
            return v, omega
        e = np.stack(np.broadcast_arrays(ex, ey, eth), -1)
        v_all, w_all = np.broadcast_arrays(v_r, w_r)
        if v_all.ndim == 0:
            feedback = e @ self._gain(float(v_all), float(w_all)).T
        else:  # a reference sample per robot: one gain each
            pairs = zip(v_all.ravel().tolist(), w_all.ravel().tolist(), strict=True)
            gains = np.stack([self._gain(v, w) for v, w in pairs])
            feedback = np.einsum(
                "...ij,...j->...i", gains.reshape(*v_all.shape, 2, 3), e
            )
        return (
            v_all * np.cos(e[..., 2]) - feedback[..., 0],
            w_all - feedback[..., 1],
        )
