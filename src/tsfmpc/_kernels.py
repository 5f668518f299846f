"""Component kernels shared by the controllers (private; plain names).

Each kernel is written once on components (``x, y, theta`` ...) with plain
arithmetic and the transcendental functions of an :class:`~tsfmpc._ops.Ops`:
with ``SCALAR`` it runs on Python floats (one robot in microseconds), with
``ARRAY`` on numpy arrays of any shape (a batch). Inputs are trusted: the
public functions and classes validate before calling these.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._ops import SCALAR, Ops
from ._typing import FloatArray
from ._validation import check_finite_float, check_positive

__all__ = [
    "MIN_H",
    "arc",
    "check_law_options",
    "check_smoothing",
    "error_and_heading",
    "error_components",
    "error_one",
    "split",
    "taylor_input",
]


def split(a: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return the three components of ``a (..., 3)``, as views."""
    return a[..., 0], a[..., 1], a[..., 2]


def error_components(
    x: Any, y: Any, theta: Any, x_ref: Any, y_ref: Any, theta_ref: Any, ops: Ops
) -> tuple[Any, Any, Any]:
    """Eq. (3), the robot-frame tracking error, ``e_theta`` wrapped."""
    dx, dy = x_ref - x, y_ref - y
    c, s = ops.cos(theta), ops.sin(theta)
    return c * dx + s * dy, c * dy - s * dx, ops.wrap(theta_ref - theta)


def error_and_heading(
    x: Any, y: Any, theta: Any, x_ref: Any, y_ref: Any, theta_ref: Any, ops: Ops
) -> tuple[Any, Any, Any, tuple[Any, Any]]:
    """Eq. (3), and ``(cos e_theta, sin e_theta)`` without trigonometry of it.

    The angle-difference identities on the pose's ``cos, sin`` (which Eq. (3)
    needs anyway) and the reference heading's: for a batch tracking one
    reference, two array trigonometric calls instead of four (they dominate
    the law's cost). Equal to ``cos, sin`` of ``e_theta`` to round-off.
    """
    dx, dy = x_ref - x, y_ref - y
    c, s = ops.cos(theta), ops.sin(theta)
    c_r, s_r = ops.cos(theta_ref), ops.sin(theta_ref)
    heading = (c_r * c + s_r * s, s_r * c - c_r * s)
    return c * dx + s * dy, c * dy - s * dx, ops.wrap(theta_ref - theta), heading


def error_one(q: FloatArray, q_ref: FloatArray) -> tuple[float, float, float]:
    """Eq. (3) for one robot ``q (3,)`` and reference pose ``q_ref (3,)``, on floats."""
    x, y, th = q.tolist()
    x_r, y_r, th_r = q_ref.tolist()
    ex, ey, eth = error_components(x, y, th, x_r, y_r, th_r, SCALAR)
    return float(ex), float(ey), float(eth)


def taylor_input(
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
    heading: tuple[Any, Any] | None = None,
) -> tuple[Any, Any]:
    """Eqs. (18)-(19) on components, with output-space compensation ``phi``.

    ``omega`` solves ``e_theta' = -e_theta/h - phi2``; ``v`` solves
    ``y1' = -y1/h - phi1`` given that ``omega`` (Eq. 20 for ``y1'``).
    `heading` is ``(cos e_theta, sin e_theta)`` when the caller has it
    (:func:`error_and_heading`); else they are computed here.
    """
    cos_e, sin_e = (ops.cos(eth), ops.sin(eth)) if heading is None else heading
    omega = omega_ref + eth / h + phi2
    v = (ex - s * ey) / h + (ey + s * ex) * omega + v_ref * (cos_e - s * sin_e) + phi1
    return v, omega


def taylor_one(
    x: float,
    y: float,
    theta: float,
    x_ref: float,
    y_ref: float,
    theta_ref: float,
    v_ref: float,
    omega_ref: float,
    h: float,
    deadband: float,
    at_zero: float,
    smoothing: float,
) -> tuple[float, float]:
    """Return the Taylor-series law for one robot on floats (its hot path).

    :func:`error_and_heading`, ``SCALAR.sign`` and :func:`taylor_input`
    (no compensation) written out in one function: their operations in their
    order, so the same floats bit for bit (tested), without the calls and
    the lookups of the component kernels.
    """
    dx, dy = x_ref - x, y_ref - y
    c, s_th = _cos(theta), _sin(theta)
    c_r, s_r = _cos(theta_ref), _sin(theta_ref)
    cos_e, sin_e = c_r * c + s_r * s_th, s_r * c - c_r * s_th
    ex, ey = c * dx + s_th * dy, c * dy - s_th * dx
    eth = theta_ref - theta
    if not -_PI < eth <= _PI:
        eth = _wrap(eth)
    if omega_ref > deadband:
        s = _tanh(omega_ref / smoothing) if smoothing else 1.0
    elif omega_ref < -deadband:
        s = _tanh(omega_ref / smoothing) if smoothing else -1.0
    else:
        s = at_zero
    # `+ 0.0`: taylor_input's zero compensation, kept for the same floats
    omega = omega_ref + eth / h + 0.0
    v = (ex - s * ey) / h + (ey + s * ex) * omega + v_ref * (cos_e - s * sin_e) + 0.0
    return v, omega


# taylor_one's functions as module globals: one lookup each, not two
_cos, _sin, _tanh, _PI, _wrap = math.cos, math.sin, math.tanh, math.pi, SCALAR.wrap


def arc(x: Any, y: Any, th: Any, v: Any, w: Any, tau: Any, ops: Ops) -> Any:
    """Return the pose after `tau` s at constant ``(v, w)`` (the exact arc).

    `tau` is a float, or (with ``ARRAY``) an array of durations.
    """
    half = 0.5 * w * tau
    if ops is SCALAR:
        sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    else:
        sinc = np.sinc(half / np.pi)
    chord = v * tau * sinc
    return (
        x + chord * ops.cos(th + half),
        y + chord * ops.sin(th + half),
        th + 2.0 * half,
    )


#: The shortest prediction time (s) the laws accept.
MIN_H = 1e-6


def check_law_options(
    h: Any, sign_at_zero: Any, omega_deadband: Any
) -> tuple[float, float, float]:
    """Validate the prediction time and the ``sgn(omega_ref)`` options."""
    h = check_positive(h, "h")
    if h < MIN_H:  # below it, e / h overflows for errors of a physical scale
        raise ValueError(f"`h` must be at least {MIN_H:g} s, got {h!r}")
    s0 = check_finite_float(sign_at_zero, "sign_at_zero")
    if not -1.0 <= s0 <= 1.0:
        raise ValueError(f"`sign_at_zero` must be in [-1, 1], got {s0}")
    db = check_finite_float(omega_deadband, "omega_deadband")
    if db < 0.0:
        raise ValueError(f"`omega_deadband` must be >= 0, got {db}")
    return h, s0, db


def check_smoothing(sign_smoothing: Any) -> float:
    """Validate the ``tanh`` width of the smoothed ``sgn`` (0: none)."""
    eps = check_finite_float(sign_smoothing, "sign_smoothing")
    if eps < 0.0:
        raise ValueError(f"`sign_smoothing` must be >= 0, got {eps}")
    return eps
