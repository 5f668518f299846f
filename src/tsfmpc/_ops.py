"""Elementwise operations for the component kernels, for floats or for arrays.

The kernels of the law, the tracking error and the RK4 step are written once on
components (``x, y, theta`` ...) with plain arithmetic, and take the few
transcendental functions they need from an `Ops`. With `SCALAR` they run on
Python floats through :mod:`math` (a single robot in microseconds); with `ARRAY`
they run on numpy arrays of any shape (a batch of robots).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

__all__ = ["ARRAY", "SCALAR", "Ops"]


class Ops(NamedTuple):
    """The transcendental functions a component kernel needs."""

    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    wrap: Callable[[Any], Any]
    sign: Callable[..., Any]


def _wrap_scalar(a: float) -> float:
    if -math.pi < a <= math.pi:
        return a
    r = math.remainder(a, 2.0 * math.pi)  # exact, in [-pi, pi]
    return math.pi if r == -math.pi else r


def _wrap_array(a: Any) -> Any:
    # pi - mod(pi - a, 2 pi) lands in (-pi, pi] (mod(a + pi, 2 pi) - pi would give
    # [-pi, pi)); values already inside are returned untouched, so the common
    # case costs two reductions (a batch) or comparisons, and wrapping them is
    # exact. (A NaN fails both reductions and stays NaN.)
    if type(a) is np.ndarray and a.size > 32 and -np.pi < a.min() and a.max() <= np.pi:
        return a
    outside = (a <= -np.pi) | (a > np.pi)
    if not np.any(outside):
        return a
    return np.where(outside, np.pi - np.mod(np.pi - a, 2.0 * np.pi), a)


def _sign_scalar(
    w: float, deadband: float, at_zero: float, smoothing: float = 0.0
) -> float:
    if w > deadband:
        return math.tanh(w / smoothing) if smoothing else 1.0
    if w < -deadband:
        return math.tanh(w / smoothing) if smoothing else -1.0
    return at_zero


def _sign_array(w: Any, deadband: float, at_zero: float, smoothing: float = 0.0) -> Any:
    s = np.tanh(w / smoothing) if smoothing else np.sign(w)
    return np.where(np.abs(w) > deadband, s, at_zero)


SCALAR = Ops(math.cos, math.sin, _wrap_scalar, _sign_scalar)
ARRAY = Ops(np.cos, np.sin, _wrap_array, _sign_array)
