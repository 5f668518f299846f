"""The mid-sample correction: evaluate a law where the robot will be mid-sample.

Held over a sample ``Ts``, a law derived in continuous time acts for the whole
sample on the pose and reference of the sample's start: its steady-state error
grows in proportion to ``Ts``. Evaluating it instead at the middle of the
coming sample (the reference at ``t + Ts/2``, passed by the caller, see
:class:`~tsfmpc.protocols.Capabilities`'s ``reference_lead``, and the robot's
pose predicted there along the exact arc of the input being chosen) cancels
the first-order error of the hold, like the midpoint rule. The prediction is a
fixed-point iteration from the feed-forward ``(v_r, omega_r)``: predict, apply
the law there, predict again with its input... ``passes`` times.

:func:`midsample` is that iteration on components, used by every built-in
controller's ``period=`` option (:class:`~tsfmpc.controllers.base.KernelController`);
:class:`MidSample` wraps any controller of the ``u = ctrl(t, q, ref)``
contract, a user's own included. An opt-in extension, not the paper's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .._kernels import arc, split
from .._kinds import check_sample
from .._ops import ARRAY, Ops
from .._typing import FloatArray
from .._validation import (
    as_components,
    check_finite_float,
    check_positive,
    check_positive_int,
)
from ..models import POSE
from ..protocols import Capabilities, Controller, ReferenceSample, capabilities_of

__all__ = ["MidSample", "midsample"]

Law = Callable[[Any, Any, Any], tuple[Any, Any]]


def midsample(
    law: Law,
    x: Any,
    y: Any,
    th: Any,
    v_ref: Any,
    omega_ref: Any,
    tau: float,
    passes: int,
    ops: Ops,
) -> tuple[Any, Any]:
    """Return ``law`` evaluated at the pose predicted `tau` s ahead.

    Parameters
    ----------
    law : callable
        ``law(x, y, theta) -> (v, omega)``: the law at a pose, its reference
        (the one at the prediction time) bound in.
    x, y, th : float or ndarray
        The measured pose.
    v_ref, omega_ref : float or ndarray
        The feed-forward, the first guess of the input.
    tau : float
        How far ahead the law is evaluated, s (half the control period).
    passes : int
        Fixed-point passes (1: predict with the feed-forward, evaluate once).
    ops : Ops
        Floats or arrays.

    Returns
    -------
    tuple
        ``(v, omega)``.
    """
    v, w = v_ref, omega_ref
    for _ in range(passes):
        v, w = law(*arc(x, y, th, v, w, tau, ops))
    return v, w


@dataclass(frozen=True)
class MidSample:
    """Any controller evaluated at mid-sample, ``u = ctrl(t, q, ref)``.

    The built-in controllers take ``period=`` instead (same correction, on
    floats for one robot); this wrapper serves a controller of one's own.

    Parameters
    ----------
    controller : callable
        ``controller(t, q, ref) -> u``, vectorized over robots like the
        built-ins. It must not declare a period of its own.
    period : float
        The control period ``Ts`` in s over which the input is held.
    passes : int, optional
        Fixed-point passes of the mid-sample prediction.

    Notes
    -----
    `ref` must be the reference at ``t + period / 2`` (the declared
    ``reference_lead``; :func:`~tsfmpc.simulate` passes it so). The wrapped
    controller is called with the predicted pose at ``t + period / 2``. No
    stability bound is known for an arbitrary controller
    (:meth:`largest_stable_period` returns None).

    Examples
    --------
    >>> from tsfmpc import Kanayama, line
    >>> reference = line(speed=1.0)
    >>> ctrl = MidSample(Kanayama(), period=0.05)
    >>> q = reference(0.0).q             # on the reference at t = 0 ...
    >>> ref = reference(0.0 + ctrl.capabilities().reference_lead)
    >>> ctrl(0.0, q, ref).round(12)      # ... the feed-forward
    array([1., 0.])
    """

    controller: Controller
    period: float
    passes: int = 1

    def __post_init__(self) -> None:
        if not callable(self.controller):
            raise TypeError(
                "`controller` must be callable as controller(t, q, ref), "
                f"got {self.controller!r}"
            )
        inner = capabilities_of(self.controller).period
        if inner is not None:
            raise ValueError(
                f"`controller` already has a period ({inner:g} s): build it "
                "without one instead of wrapping it"
            )
        object.__setattr__(self, "period", check_positive(self.period, "period"))
        passes = check_positive_int(self.passes, "passes")
        if passes > 100:  # as KernelController's MAX_PASSES
            raise ValueError(f"`passes` must be at most 100, got {passes}")
        object.__setattr__(self, "passes", passes)

    def capabilities(self) -> Capabilities:
        """Return the wrapped controller's declaration, with this period and lead."""
        return replace(
            capabilities_of(self.controller),
            period=self.period,
            reference_lead=0.5 * self.period,
        )

    def largest_stable_period(self, reference: ReferenceSample) -> float | None:
        """None: no bound is known for an arbitrary wrapped controller."""
        return None

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` at `t`, `ref` taken at mid-sample.

        Parameters
        ----------
        t : float
            Time of the measurement in s.
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s) at `t`.
        ref : ReferenceSample
            The reference at ``t + period / 2``.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)`` to hold over ``[t, t + period)``.

        Raises
        ------
        TypeError, ValueError
            If an argument is of the wrong kind or not finite, or the input
            overflows floating point (a pose beyond a physical scale).
        """
        q = as_components(q, "q", 3, POSE)
        check_sample(ref, q.shape)
        t_mid = check_finite_float(t, "t") + 0.5 * self.period

        def law(x: Any, y: Any, th: Any) -> tuple[Any, Any]:
            u = np.asarray(self.controller(t_mid, np.stack((x, y, th), -1), ref))
            return u[..., 0], u[..., 1]

        with np.errstate(all="ignore"):  # an overflow is reported below
            v, w = midsample(
                law, *split(q), ref.v, ref.omega, 0.5 * self.period, self.passes, ARRAY
            )
            u = np.stack(np.broadcast_arrays(v, w), -1)
        if not np.isfinite(u).all():
            raise ValueError(
                f"{self!r} gives a non-finite input for this `q` and `ref`: the "
                "pose or the reference is beyond a physical scale"
            )
        return u
