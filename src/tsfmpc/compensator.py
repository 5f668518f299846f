"""The fuzzy compensator of TS-FMPC and the combined controller.

The paper gives no rule base (NOTES section 3). This one is designed in
``docs/fuzzy.md``: each controlled output ``y_i`` of the Taylor-series law
(``y1 = e_x - s e_y`` in m, ``y2 = e_theta`` in rad) drives a single-input
Mamdani system whose output ``phi_i`` is injected in output space, so that
``y_i' = -y_i / h - phi_i``. The sets are odd-symmetric with a dead zone
around zero: ``phi_i = 0`` exactly while ``|y_i| <= deadzone_i`` (the paper's
exact linear dynamics hold near the reference), and ``y_i phi_i >= 0``
everywhere (the Lyapunov function ``|y|^2 / 2`` decays at least as fast as
without compensation). ``|phi_i| <= gain_i``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from ._typing import FloatArray
from ._validation import as_components, check_positive
from .fuzzy import Mamdani, MembershipFunction, Rule, Variable
from .models import POSE, tracking_error
from .trajectories import ReferenceSample
from .tsmpc import TaylorMPC, _check_law_options, tsmpc_outputs

__all__ = ["TSFMPC", "FuzzyCompensator", "output_rule_base"]

LABELS = ("NB", "NS", "ZE", "PS", "PB")


def output_rule_base(deadzone: float, *, resolution: int = 201) -> Mamdani:
    """Return the single-input, five-rule Mamdani system of the compensator.

    Input: a normalized output error ``y / scale`` on ``[-1, 1]``; output: a
    normalized compensation on ``[-1, 1]``. Rules: ``IF y is X THEN phi is X``
    for X in NB, NS, ZE, PS, PB.

    Parameters
    ----------
    deadzone : float
        Normalized half-width of the plateau of ZE where no other set fires,
        in (0, 0.2).
    resolution : int, optional
        Output grid points.

    Returns
    -------
    Mamdani
        The system.
    """
    d = check_positive(deadzone, "deadzone")
    if not d < 0.2:
        raise ValueError(f"`deadzone` must be in (0, 0.2), got {d}")
    s = 0.25  # a small error: the point where PS fully fires
    inputs = Variable(
        "y",
        (-1.0, 1.0),
        {
            "NB": MembershipFunction("trapezoidal", (-1.0, -1.0, -0.6, s * -1.0)),
            "NS": MembershipFunction("triangular", (-0.6, -s, -d)),
            "ZE": MembershipFunction("trapezoidal", (-s, -d, d, s)),
            "PS": MembershipFunction("triangular", (d, s, 0.6)),
            "PB": MembershipFunction("trapezoidal", (s, 0.6, 1.0, 1.0)),
        },
    )
    outputs = Variable(
        "phi",
        (-1.0, 1.0),
        {
            "NB": MembershipFunction("triangular", (-1.0, -1.0, -0.5)),
            "NS": MembershipFunction("triangular", (-0.75, -0.5, -0.25)),
            "ZE": MembershipFunction("triangular", (-0.25, 0.0, 0.25)),
            "PS": MembershipFunction("triangular", (0.25, 0.5, 0.75)),
            "PB": MembershipFunction("triangular", (0.5, 1.0, 1.0)),
        },
    )
    rules = [Rule((("y", t),), ("phi", t)) for t in LABELS]
    return Mamdani([inputs], [outputs], rules, resolution=resolution)


@dataclass(frozen=True)
class FuzzyCompensator:
    """Output-space fuzzy compensation ``phi = gain * f(y / scale)`` per channel.

    Parameters
    ----------
    scale : tuple of float, optional
        Normalization ``(m, rad)`` of ``(y1, y2)``: errors beyond are "big".
    gain : tuple of float, optional
        ``(m/s, rad/s)``: the largest compensation, reached for big errors.
    deadzone : float, optional
        Normalized dead zone: ``phi_i = 0`` for ``|y_i| <= deadzone * scale_i``.
    resolution : int, optional
        Output grid of the Mamdani systems.
    """

    scale: tuple[float, float] = (0.5, 0.5)
    gain: tuple[float, float] = (10.0, 10.0)
    deadzone: float = 0.02
    resolution: int = 201
    system: Mamdani = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "scale", tuple(check_positive(v, "scale") for v in self.scale)
        )
        object.__setattr__(
            self, "gain", tuple(check_positive(v, "gain") for v in self.gain)
        )
        object.__setattr__(
            self, "system", output_rule_base(self.deadzone, resolution=self.resolution)
        )

    @property
    def bound(self) -> tuple[float, float]:
        """The documented output bound ``|phi_i| <= gain_i``."""
        return self.gain

    def __call__(self, y: npt.ArrayLike, *, return_activations: bool = False) -> Any:
        """Return ``phi (..., 2)`` for outputs ``y (..., 2)``.

        Parameters
        ----------
        y : array_like, shape (..., 2)
            Controlled outputs ``(y1, y2)`` in m and rad.
        return_activations : bool, optional
            Also return rule activations ``(..., 2, 5)`` (channel, rule).

        Returns
        -------
        ndarray, shape (..., 2), or tuple of it and the activations
            The compensation ``(phi1, phi2)`` in m/s and rad/s.
        """
        y = as_components(y, "y", 2, ("y1", "y2"))
        normalized = (y / np.asarray(self.scale))[..., None]  # channels as a batch axis
        out = self.system.evaluate(normalized, return_activations=return_activations)
        phi = out.value[..., 0] * np.asarray(self.gain)
        if return_activations:
            return phi, out.activations
        return phi


@dataclass(frozen=True)
class TSFMPC:
    """Taylor-series MPC with fuzzy compensation, ``u = ctrl(t, q, ref)``.

    The law of :class:`~tsfmpc.tsmpc.TaylorMPC` plus the output-space
    compensation of :class:`FuzzyCompensator`:
    ``omega += phi2``, ``v += phi1 + (e_y + s e_x) phi2``, which gives
    ``y_i' = -y_i / h - phi_i`` (derivation in ``docs/theory.md``).

    Parameters
    ----------
    h : float
        Prediction time in s.
    compensator : FuzzyCompensator or None, optional
        The compensator; None switches it off (the plain law).
    sign_at_zero : float, optional
        ``sgn(0)``, see :func:`~tsfmpc.tsmpc.tsmpc_input`.
    omega_deadband : float, optional
        Deadband on ``omega_ref``, see :func:`~tsfmpc.tsmpc.tsmpc_input`.
    """

    h: float
    compensator: FuzzyCompensator | None = field(default_factory=FuzzyCompensator)
    sign_at_zero: float = 0.0
    omega_deadband: float = 0.0
    law: TaylorMPC = field(init=False, repr=False, compare=False)

    controls_lateral_on_straights: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _check_law_options(self.h, self.sign_at_zero, self.omega_deadband)
        if self.compensator is not None and not isinstance(
            self.compensator, FuzzyCompensator
        ):
            raise TypeError(
                "`compensator` must be a FuzzyCompensator or None, "
                f"got {self.compensator!r}"
            )
        object.__setattr__(
            self, "law", TaylorMPC(self.h, self.sign_at_zero, self.omega_deadband)
        )

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` tracking the reference sample `ref`.

        Parameters
        ----------
        t : float
            Time in s (unused; the law is static).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference at time `t`.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)``.
        """
        q = as_components(q, "q", 3, POSE)
        if self.compensator is None:
            return self.law._input(q, ref, 0.0, 0.0)
        phi = self.compensation(q, ref)
        return self.law._input(q, ref, phi[..., 0], phi[..., 1])

    def compensation(
        self,
        q: npt.ArrayLike,
        ref: ReferenceSample,
        *,
        return_activations: bool = False,
    ) -> Any:
        """Return the compensation ``phi (..., 2)`` (and activations) at `q`.

        Parameters
        ----------
        q : array_like, shape (..., 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference sample(s), broadcasting against `q`.
        return_activations : bool, optional
            Also return the rule activations ``(..., 2, 5)``.

        Returns
        -------
        ndarray, shape (..., 2), or tuple of it and the activations
            ``phi`` in m/s and rad/s (zeros when the compensator is off).
        """
        e = tracking_error(q, ref.q)
        y = tsmpc_outputs(
            e,
            ref.omega,
            sign_at_zero=self.sign_at_zero,
            omega_deadband=self.omega_deadband,
        )
        if self.compensator is None:
            zeros = np.zeros_like(y)
            return (
                (zeros, np.zeros((*y.shape, len(LABELS))))
                if return_activations
                else zeros
            )
        return self.compensator(y, return_activations=return_activations)
