"""Shared type aliases and the protocols that components are composed through."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from .trajectories import ReferenceSample

__all__ = ["BoolArray", "Controller", "FloatArray", "Reference"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class Reference(Protocol):
    """A reference trajectory: a callable of time returning a sample."""

    def __call__(self, t: npt.ArrayLike, /) -> ReferenceSample:
        """Evaluate the reference at time(s) `t`."""
        ...


class Controller(Protocol):
    """The calling convention shared by every controller: ``u = controller(t, q, ref)``.

    `q` is one pose ``(3,)`` or a batch ``(N, 3)``; the returned input has the
    matching shape ``(2,)`` or ``(N, 2)``.
    """

    def __call__(self, t: float, q: FloatArray, ref: ReferenceSample, /) -> FloatArray:
        """Return the input ``u = (v, omega)`` for pose `q` and reference `ref`."""
        ...
