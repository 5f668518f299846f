"""The contract between references, controllers and the simulator.

A **reference** is a callable of time returning a :class:`ReferenceSample`.

A **controller** is a callable ``u = ctrl(t, q, ref)``: the measured pose(s)
``q`` (``(3,)`` or ``(N, 3)``) at time ``t`` and a reference sample give the
input ``u = (v, omega)`` (``(2,)`` or ``(N, 2)``), held until the next call.
Any function of that shape is a controller.

Beyond the call, a controller may **declare** what the loop around it must
know, by implementing either or both of two methods (the protocols
:class:`DeclaresCapabilities` and :class:`DeclaresStabilityBound`):

``capabilities()`` -> :class:`Capabilities`
    its sample period (a controller designed for a period refuses to run at
    another), how far ahead of ``t`` its reference sample must be, whether it
    removes a lateral error on straight lines, and its deadband on
    ``omega_ref``;
``largest_stable_period(reference)`` -> float or None
    the largest control period (s) at which it is known to be stable on this
    reference, or None when no bound is known.

A controller that keeps state (a warm start, its own random stream) or reads
the whole reference (a path follower) implements ``reset(reference)``
(:class:`Resets`): :func:`~tsfmpc.simulate`, each chunk of
:func:`~tsfmpc.monte_carlo` and :class:`~tsfmpc.ControlLoop` call it once,
with the reference object, before the first command.

:func:`~tsfmpc.simulate` reads a controller only through
:func:`capabilities_of`, :func:`stable_period_of` and :func:`reset_controller`;
a plain function gets the defaults of :class:`Capabilities`, no stability
check and no reset.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from ._typing import FloatArray
from ._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
)

__all__ = [
    "Capabilities",
    "Controller",
    "ControlsOne",
    "DeclaresCapabilities",
    "DeclaresStabilityBound",
    "EvaluatesOne",
    "Reference",
    "ReferencePoint",
    "ReferenceSample",
    "Resets",
    "capabilities_of",
    "reset_controller",
    "stable_period_of",
]


@dataclass(frozen=True)
class ReferenceSample:
    """The reference at one time or an array of times.

    Parameters
    ----------
    t : ndarray, shape (...)
        Time in s.
    q : ndarray, shape (..., 3)
        Reference pose ``(x_r, y_r, theta_r)`` in m, m, rad.
    v : ndarray, shape (...)
        Reference speed ``v_r`` in m/s.
    omega : ndarray, shape (...)
        Reference turn rate ``omega_r`` in rad/s.

    Raises
    ------
    ValueError
        If any field is non-finite or the shapes do not agree.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    omega: FloatArray

    def __post_init__(self) -> None:
        t = as_finite_array(self.t, "t")
        q = as_components(self.q, "q", 3, ("x_r", "y_r", "theta_r"))
        v = as_finite_array(self.v, "v")
        omega = as_finite_array(self.omega, "omega")
        for name, arr in (("v", v), ("omega", omega)):
            if arr.shape != q.shape[:-1]:
                raise ValueError(
                    f"`{name}` must have shape {q.shape[:-1]} to match `q` "
                    f"{q.shape}, got {arr.shape}"
                )
        for name, arr in (("t", t), ("q", q), ("v", v), ("omega", omega)):
            object.__setattr__(self, name, arr)

    @classmethod
    def trusted(cls, t: Any, q: Any, v: Any, omega: Any) -> ReferenceSample:
        """Build a sample from arrays already known to be valid, unchecked.

        For hot loops (a reference's own output, a slice of a checked sample);
        anything else should go through the validating constructor.
        """
        sample = object.__new__(cls)
        # the instance's fields set in its dict (what object.__setattr__ does)
        fields = sample.__dict__
        fields["t"], fields["q"], fields["v"], fields["omega"] = t, q, v, omega
        return sample

    def __getitem__(self, index: Any) -> ReferenceSample:
        """Return the sample at `index` of the time axes."""
        return ReferenceSample.trusted(
            self.t[index], self.q[index], self.v[index], self.omega[index]
        )


class ReferencePoint(NamedTuple):
    """The reference at one time, as plain floats (a robot loop's hot path).

    Attributes
    ----------
    x, y : float
        Position in m.
    theta : float
        Heading in rad.
    v : float
        Speed in m/s.
    omega : float
        Turn rate in rad/s.
    """

    x: float
    y: float
    theta: float
    v: float
    omega: float

    def sample(self, t: float) -> ReferenceSample:
        """Return this point as a :class:`ReferenceSample` at time `t` (s)."""
        return ReferenceSample.trusted(
            t, np.array(self[:3]), np.float64(self.v), np.float64(self.omega)
        )


#: A :class:`ReferencePoint` from the tuple of its five floats, without the
#: Python frame of a named tuple's ``__new__`` (the references' float paths).
new_point: Callable[[tuple[float, float, float, float, float]], ReferencePoint] = (
    functools.partial(tuple.__new__, ReferencePoint)
)


class Reference(Protocol):
    """A reference trajectory: a callable of time returning a sample."""

    def __call__(self, t: npt.ArrayLike, /) -> ReferenceSample:
        """Evaluate the reference at time(s) `t`."""
        ...


@runtime_checkable
class EvaluatesOne(Protocol):
    """A reference with a fast path for one time: floats in, floats out.

    Every built-in reference has one (a few microseconds instead of the tens
    that numpy spends on a 0-d array); a control loop uses it when it exists.
    """

    def evaluate_one(self, t: float, /) -> ReferencePoint:
        """Return the reference at time `t` (s) as floats."""
        ...


class Controller(Protocol):
    """The calling convention shared by every controller: ``u = controller(t, q, ref)``.

    `q` is one pose ``(3,)`` or a batch ``(N, 3)``; the returned input has the
    matching shape ``(2,)`` or ``(N, 2)``.
    """

    def __call__(self, t: float, q: FloatArray, ref: ReferenceSample, /) -> FloatArray:
        """Return the input ``u = (v, omega)`` for pose `q` and reference `ref`."""
        ...


@runtime_checkable
class ControlsOne(Protocol):
    """A controller with a fast path for one robot: floats in, floats out.

    The built-ins have one (the law on Python floats, without the arrays of
    the call); a control loop uses it when it exists. It must equal the call
    ``controller(t, q, reference_point.sample(t))`` for that pose.
    """

    def evaluate_one(
        self, t: float, pose: tuple[float, float, float], ref: ReferencePoint, /
    ) -> tuple[float, float]:
        """Return ``(v, omega)`` for one pose and one reference point."""
        ...


@dataclass(frozen=True)
class Capabilities:
    """What a controller declares to the loop that runs it.

    Parameters
    ----------
    period : float or None, optional
        The control period in s the controller was designed for (its input is
        held that long). A loop at another period is refused. None: no period
        is assumed (the law is evaluated at the sample's start, at any rate).
    reference_lead : float, optional
        The reference sample passed with the pose measured at ``t`` must be the
        reference at ``t + reference_lead`` (s, >= 0).
    controls_lateral_on_straights : bool, optional
        False for a law that leaves the lateral error ``e_y`` uncontrolled
        where ``omega_ref = 0`` (the paper's); the simulator then warns when
        that happens.
    omega_deadband : float, optional
        Turn rates up to this magnitude (rad/s) count as zero for the
        controller: its "straight" segments.
    """

    period: float | None = None
    reference_lead: float = 0.0
    controls_lateral_on_straights: bool = True
    omega_deadband: float = 0.0

    def __post_init__(self) -> None:
        if self.period is not None:
            object.__setattr__(self, "period", check_positive(self.period, "period"))
        for name in ("reference_lead", "omega_deadband"):
            value = check_finite_float(getattr(self, name), name)
            if value < 0.0:
                raise ValueError(f"`{name}` must be >= 0, got {value}")
            object.__setattr__(self, name, value)
        if not isinstance(self.controls_lateral_on_straights, bool):
            raise TypeError(
                "`controls_lateral_on_straights` must be a bool, "
                f"got {self.controls_lateral_on_straights!r}"
            )


@runtime_checkable
class DeclaresCapabilities(Protocol):
    """A controller that declares its period, reference lead and lateral behaviour."""

    def capabilities(self) -> Capabilities:
        """Return what the loop around this controller must know."""
        ...


@runtime_checkable
class DeclaresStabilityBound(Protocol):
    """A controller that knows its largest stable control period on a reference."""

    def largest_stable_period(self, reference: ReferenceSample) -> float | None:
        """Return the largest stable control period (s) on `reference`, or None."""
        ...


@runtime_checkable
class Resets(Protocol):
    """A controller that starts every run clean, from the reference it tracks."""

    def reset(self, reference: Reference, /) -> None:
        """Forget any state of a previous run; read `reference` if needed."""
        ...


def reset_controller(controller: object, reference: object) -> None:
    """Call ``controller.reset(reference)`` if the controller has one.

    Parameters
    ----------
    controller : callable
        Any controller.
    reference : callable
        The reference object of the run (not a sample of it).
    """
    if isinstance(controller, Resets):
        controller.reset(reference)  # type: ignore[arg-type]


def capabilities_of(controller: object) -> Capabilities:
    """Return what `controller` declares (the defaults for a plain callable).

    Parameters
    ----------
    controller : callable
        Any controller.

    Returns
    -------
    Capabilities
        Its declaration.

    Raises
    ------
    TypeError
        If ``controller.capabilities()`` returns something else.
    """
    if not isinstance(controller, DeclaresCapabilities):
        return Capabilities()
    declared = controller.capabilities()
    if not isinstance(declared, Capabilities):
        raise TypeError(
            f"`controller.capabilities()` must return a Capabilities, got {declared!r}"
        )
    return declared


def stable_period_of(controller: object, reference: ReferenceSample) -> float | None:
    """Return the largest stable period (s) `controller` declares on `reference`.

    Parameters
    ----------
    controller : callable
        Any controller.
    reference : ReferenceSample
        The reference over the run's time grid.

    Returns
    -------
    float or None
        The bound in s (``inf``: any period), or None when the controller
        knows none.
    """
    if not isinstance(controller, DeclaresStabilityBound):
        return None
    bound = controller.largest_stable_period(reference)
    if bound is None:
        return None
    value = float(bound)
    if not value >= 0.0:  # also refuses NaN; inf means "stable at any period"
        raise ValueError(f"`largest_stable_period` must be >= 0, got {value}")
    return value
