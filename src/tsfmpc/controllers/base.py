"""The base of the built-in controllers: a law on components, run one way.

A :class:`KernelController` subclass writes its law once, as
:meth:`~KernelController.kernel` on components with an
:class:`~tsfmpc._ops.Ops`; the base class turns it into the controller
``u = ctrl(t, q, ref)``: one call path that runs one robot on Python floats
(microseconds) and a batch on numpy, the ``period=`` mid-sample variant
(:mod:`tsfmpc.controllers.midsample`) for every law, and the declaration the
simulator reads (:class:`~tsfmpc.protocols.Capabilities`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from .._kernels import split
from .._kinds import check_sample
from .._ops import ARRAY, SCALAR, Ops
from .._typing import FloatArray
from .._validation import (
    FLOAT64,
    as_components,
    check_positive,
    check_positive_int,
)
from ..models import POSE
from ..protocols import Capabilities, ReferencePoint, ReferenceSample
from .midsample import midsample
from .stability import frozen_time_stable_period

__all__ = ["Input", "KernelController", "Point", "Pose", "overflow_message"]

#: A pose ``(x, y, theta)`` and an input ``(v, omega)`` as components: floats
#: for one robot, arrays for a batch.
Pose = tuple[Any, Any, Any]
Input = tuple[Any, Any]
#: The floats of a :class:`~tsfmpc.protocols.ReferencePoint`: x, y, theta, v, omega.
Point = tuple[float, float, float, float, float]

_SAMPLING = ("period", "passes")


def overflow_message(controller: object) -> str:
    """Return the error of a controller whose input came out non-finite."""
    return (
        f"{controller!r} gives a non-finite input for this `q` and `ref`: its "
        "parameters or the pose are beyond a physical scale"
    )


_empty = np.empty  # one lookup in the one-robot path, not two

#: An upper bound on the mid-sample passes (each is one more law evaluation).
MAX_PASSES = 100


@dataclass(frozen=True, repr=False)
class KernelController:
    """A controller written as a kernel on components.

    Parameters
    ----------
    period : float or None, keyword-only
        None (default): the law is evaluated at the sample's start, as derived
        in continuous time (the paper's). A period ``Ts`` in s: the law is
        evaluated at mid-sample (the reference at ``t + Ts/2``, the pose
        predicted there), which cancels the first-order error of holding the
        input over ``Ts``; the controller then refuses to run at another rate.
    passes : int, keyword-only
        Fixed-point passes of the mid-sample prediction (with a period). One
        makes the error second order in ``Ts``; each pass costs one law
        evaluation.
    """

    period: float | None = field(default=None, kw_only=True)
    passes: int = field(default=1, kw_only=True)

    #: Whether the law removes a lateral error where ``omega_ref = 0``.
    controls_lateral_on_straights: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if self.period is not None:
            object.__setattr__(self, "period", check_positive(self.period, "period"))
        passes = check_positive_int(self.passes, "passes")
        if passes > MAX_PASSES:
            raise ValueError(f"`passes` must be at most {MAX_PASSES}, got {passes}")
        if passes != 1 and self.period is None:
            raise ValueError(
                f"`passes` = {passes} needs a `period` (the mid-sample prediction "
                "it repeats runs only with one), got period=None"
            )
        object.__setattr__(self, "passes", passes)

    def __repr__(self) -> str:
        """Show the law's own parameters first, then the sampling options."""
        own = [f for f in fields(self) if f.repr and f.name not in _SAMPLING]
        items = [*own, *(f for f in fields(self) if f.name in _SAMPLING)]
        args = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in items)
        return f"{type(self).__name__}({args})"

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return ``(v, omega)`` at pose `q` for the reference pose `q_r`.

        Components: floats with ``ops = SCALAR``, broadcasting arrays with
        ``ARRAY``; ``v_r``, ``w_r`` are the reference's speed and turn rate.
        """
        raise NotImplementedError

    @property
    def reference_lead(self) -> float:
        """How far ahead of ``t`` (s) the reference sample must be."""
        return 0.0 if self.period is None else 0.5 * self.period

    def capabilities(self) -> Capabilities:
        """Return the period, the reference lead and the lateral behaviour."""
        return Capabilities(
            period=self.period,
            reference_lead=self.reference_lead,
            controls_lateral_on_straights=self.controls_lateral_on_straights,
        )

    def largest_stable_period(self, reference: ReferenceSample) -> float | None:
        """Return the largest stable control period (s) on `reference`.

        Frozen-time linearization of this law's own held loop
        (:func:`~tsfmpc.controllers.stability.frozen_time_stable_period`), as
        built at each trial period (``period=Ts`` if this one has a period,
        else as it is). The Taylor-series law overrides it with its exact
        scaling in ``h``.
        """
        return frozen_time_stable_period(self._at_period, reference)

    def _at_period(self, period: float) -> KernelController:
        return self if self.period is None else replace(self, period=period)

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` tracking the reference sample `ref`.

        Parameters
        ----------
        t : float
            Time of the measurement in s (unused; the laws are static).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference at ``t + reference_lead``: ``q (3,)`` or ``(N, 3)``,
            ``v``, ``omega``.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)``.
        """
        try:
            rq = ref.q  # a ReferenceSample is valid by construction
        except AttributeError:
            check_sample(ref, ())  # not a sample: names `ref`
            raise
        if (  # one well-formed pose: the checks of as_components, inline
            type(q) is np.ndarray
            and q.shape == (3,)
            and q.dtype is FLOAT64
            and rq.shape == (3,)
        ):
            x, y, th = q.tolist()
            if math.isfinite(x + y + th):  # all three finite
                x_r, y_r, th_r = rq.tolist()
                point = (x_r, y_r, th_r, float(ref.v), float(ref.omega))
                v, w = self._one((x, y, th), point)
                if type(v) is not float or type(w) is not float:
                    return np.array((v, w))  # a kernel's own numbers, dtype kept
                u = _empty(2)  # (filled: ~0.6x the time of np.array((v, w)))
                u[0], u[1] = v, w
                return u
        q = as_components(q, "q", 3, POSE)
        if q.ndim == 1 and rq.ndim == 1:
            # One robot: plain floats through math are ~10x faster than numpy.
            x, y, th = q.tolist()
            x_r, y_r, th_r = ref.q.tolist()
            point = ReferencePoint(x_r, y_r, th_r, float(ref.v), float(ref.omega))
            return np.array(self.evaluate_one(t, (x, y, th), point))
        check_sample(ref, q.shape)
        with np.errstate(all="ignore"):
            v, w = self._evaluate(split(q), split(ref.q), ref.v, ref.omega, ARRAY)
            u = np.stack(np.broadcast_arrays(v, w), -1)
        if not np.isfinite(u).all():
            raise ValueError(overflow_message(self))
        return u

    def evaluate_one(
        self, t: float, pose: tuple[float, float, float], ref: ReferencePoint, /
    ) -> tuple[float, float]:
        """Return ``(v, omega)`` for one pose on Python floats (a robot's loop).

        The call's one-robot path, without its arrays: `pose` is the measured
        ``(x, y, theta)``, `ref` the reference at ``t + reference_lead``.

        Raises
        ------
        ValueError
            If the input is not finite (parameters or pose beyond a physical
            scale).
        """
        return self._one(pose, ref)

    def _one(self, q: Pose, ref: Point) -> tuple[float, float]:
        """Return the law on floats for one robot, its input checked finite.

        `ref` holds the floats of a :class:`ReferencePoint`: ``x, y, theta,
        v, omega``.
        """
        q_r, v_r, w_r = ref[:3], ref[3], ref[4]
        try:
            if self.period is None:
                v, w = self.kernel(q, q_r, v_r, w_r, SCALAR)
            else:
                v, w = self._evaluate(q, q_r, v_r, w_r, SCALAR)
        except (OverflowError, ValueError):  # math's domain/range errors
            v = w = math.nan
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(overflow_message(self))
        return v, w

    def _evaluate(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        if self.period is None:
            return self.kernel(q, q_r, v_r, w_r, ops)

        def law(x_m: Any, y_m: Any, th_m: Any) -> Input:
            return self.kernel((x_m, y_m, th_m), q_r, v_r, w_r, ops)

        tau = 0.5 * self.period
        return midsample(law, *q, v_r, w_r, tau, self.passes, ops)
