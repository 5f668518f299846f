"""Angle wrapping."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._ops import ARRAY
from ._typing import FloatArray
from ._validation import as_finite_array

__all__ = ["wrap_angle"]


def wrap_angle(a: npt.ArrayLike) -> FloatArray:
    """Wrap angles to the interval (-pi, pi].

    Parameters
    ----------
    a : array_like, shape (...)
        Angles in rad.

    Returns
    -------
    ndarray, shape (...)
        ``a + 2 pi k`` for the integer ``k`` that puts the result in (-pi, pi].
        ``-pi`` maps to ``+pi``.

    Raises
    ------
    ValueError
        If `a` holds NaN or inf.

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi))
    3.141592653589793
    >>> float(wrap_angle(-np.pi))
    3.141592653589793
    """
    return _wrap(as_finite_array(a, "a"))


def _wrap(a: FloatArray) -> FloatArray:
    # pi - mod(pi - a, 2 pi) maps onto (-pi, pi], unlike mod(a + pi, 2 pi) - pi,
    # which gives [-pi, pi); values already inside pass through unchanged, so
    # wrapping is exact (not merely within an ulp) for them.
    return np.asarray(ARRAY.wrap(a), dtype=np.float64)
