"""The Taylor-series design on a look-ahead point: it also converges on straight lines.

The paper's outputs ``(e_x - s e_y, e_theta)`` leave ``e_y`` uncontrolled where
``omega_r = 0``. Choosing instead the point ``P = p + b (cos theta, sin theta)``
a distance ``b`` ahead of the axle, and its reference ``P_r = p_r + b (cos
theta_r, sin theta_r)``, the output ``y = P_r - P`` (world frame) has

    y' = P_r' - R(theta) (v, b omega)

so the input enters through an invertible matrix for any ``b != 0``. The same
Taylor-series design as the paper's (first-order prediction ``y(t + h) = y + h
y'``, minimized over a held input) gives ``y + h y' = 0``, that is::

    (v, b omega) = R(theta)^T (P_r' + (P_r - P) / h),
    P_r' = v_r (cos theta_r, sin theta_r) + b omega_r (-sin theta_r, cos theta_r)

and ``P`` converges to ``P_r`` as ``exp(-t / h)`` on every reference: straight
lines, curves, turns on the spot (``P_r`` moves when ``omega_r != 0``). The
heading is not an output: it follows, at the rate ``v_r / b`` when ``v_r > 0``
(for ``v_r < 0`` that internal dynamics is unstable: use ``b < 0`` to reverse).
An opt-in extension, derived in ``docs/theory.md``; not the paper's law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from .._ops import Ops
from .._typing import FloatArray
from .._validation import as_components, check_finite_float, check_positive
from ..models import POSE
from ..protocols import ReferenceSample
from .base import Input, KernelController, Pose

__all__ = ["LookaheadTaylorMPC"]


@dataclass(frozen=True, repr=False)
class LookaheadTaylorMPC(KernelController):
    """Taylor-series law on a point ahead of the axle, ``u = ctrl(t, q, ref)``.

    Parameters
    ----------
    h : float
        Prediction time in s: the point's error decays as ``exp(-t / h)``.
    lookahead : float, optional
        ``b`` in m, non-zero: how far ahead of the axle the controlled point
        is (negative: behind, for references driven backwards).
    period : float or None, keyword-only
        None: evaluated at the sample's start; a control period in s: at
        mid-sample (see :class:`~tsfmpc.controllers.base.KernelController`).
    passes : int, keyword-only
        Passes of the mid-sample prediction (with a period).

    Notes
    -----
    No sampled stability bound is derived in closed form for this law:
    :meth:`largest_stable_period` is the frozen-time linearization of
    :class:`~tsfmpc.controllers.base.KernelController` (the heading follows at
    ``v_r / b``, which bounds the period on fast references).

    Examples
    --------
    >>> from tsfmpc import line
    >>> ref = line(speed=1.0)(0.0)
    >>> LookaheadTaylorMPC(h=0.5)(0.0, ref.q, ref).round(12)  # feed-forward
    array([1., 0.])
    """

    h: float
    lookahead: float = 0.2

    controls_lateral_on_straights: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "h", check_positive(self.h, "h"))
        b = check_finite_float(self.lookahead, "lookahead")
        if b == 0.0:
            raise ValueError(
                "`lookahead` must be non-zero (the axle itself is singular)"
            )
        object.__setattr__(self, "lookahead", b)

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return ``(v, b omega) = R(theta)^T (P_r' + (P_r - P) / h)`` at `q`."""
        (x, y, th), (x_r, y_r, th_r) = q, q_r
        b, h = self.lookahead, self.h
        c, s = ops.cos(th), ops.sin(th)
        c_r, s_r = ops.cos(th_r), ops.sin(th_r)
        # the point's error in the world frame, and the reference point's velocity
        ex = x_r + b * c_r - (x + b * c)
        ey = y_r + b * s_r - (y + b * s)
        dx = v_r * c_r - b * w_r * s_r + ex / h
        dy = v_r * s_r + b * w_r * c_r + ey / h
        return c * dx + s * dy, (c * dy - s * dx) / b

    def outputs(self, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the controlled output ``y = P_r - P`` (world frame, m)."""
        q = as_components(q, "q", 3, POSE)
        b = self.lookahead
        th, th_r = q[..., 2], ref.q[..., 2]
        return np.stack(
            [
                ref.q[..., 0] + b * np.cos(th_r) - q[..., 0] - b * np.cos(th),
                ref.q[..., 1] + b * np.sin(th_r) - q[..., 1] - b * np.sin(th),
            ],
            -1,
        )
