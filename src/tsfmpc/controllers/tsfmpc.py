"""The fuzzy compensator of TS-FMPC and the combined controller.

The paper gives no rule base. This one is designed in
``docs/fuzzy.md``: each controlled output ``y_i`` of the Taylor-series law
drives a single-input Mamdani system whose output ``phi_i`` is injected in
output space, so that ``y_i' = -y_i / h - phi_i``. The outputs are either the
paper's (``y1 = e_x - s e_y`` in m, ``y2 = e_theta`` in rad) or, with
``TSFMPC(lookahead=b)``, the error of a point ahead of the axle in the robot
frame (``z1``, ``z2`` in m, :mod:`tsfmpc.controllers.lookahead`). The sets are
odd-symmetric with a dead zone around zero: ``phi_i = 0`` exactly while
``|y_i| <= deadzone_i`` (the law's exact linear dynamics hold near the
reference), and ``y_i phi_i >= 0`` everywhere (the Lyapunov function ``|y|^2
/ 2`` decays at least as fast as without compensation). ``|phi_i| <= gain_i``.

On the paper's outputs a third, lateral channel turns the robot towards the
path while ``|e_y|`` is outside its dead zone (``phi2 += v_ref K f(e_y /
scale)``, Kanayama's lateral term shaped by the same rules): the law alone
lets ``e_y`` decay only at the rate ``|omega_ref|``. It is outside the sector
argument; its convergence basin is measured instead, and ``lateral_gain=0``
switches it off. The look-ahead outputs need none (``z2`` is lateral).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from .._kernels import (
    check_law_options,
    check_smoothing,
    error_and_heading,
    split,
    taylor_input,
)
from .._ops import ARRAY, Ops
from .._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
)
from ..fuzzy import Mamdani, MembershipFunction, Rule, Variable
from ..models import POSE, tracking_error
from ..protocols import Capabilities, ReferenceSample
from .base import Input, KernelController, Pose
from .lookahead import (
    KeptSchedule,
    check_lookahead,
    lookahead_distance,
    lookahead_input,
    lookahead_terms,
    lookahead_time,
)
from .stability import frozen_time_stable_period
from .taylor import TaylorMPC

__all__ = ["LOOKAHEAD_COMPENSATOR", "TSFMPC", "FuzzyCompensator", "output_rule_base"]

LABELS = ("NB", "NS", "ZE", "PS", "PB")


def output_rule_base(
    deadzone: float, *, centroid: str = "exact", resolution: int = 201
) -> Mamdani:
    """Return the single-input, five-rule Mamdani system of the compensator.

    Input: a normalized output error ``y / scale`` on ``[-1, 1]``; output: a
    normalized compensation on ``[-1, 1]``. Rules: ``IF y is X THEN phi is X``
    for X in NB, NS, ZE, PS, PB.

    Parameters
    ----------
    deadzone : float
        Normalized half-width of the plateau of ZE where no other set fires,
        in (0, 0.2).
    centroid : {'exact', 'sampled'}, optional
        Defuzzification, see :class:`~tsfmpc.fuzzy.Mamdani`; 'sampled' (on
        `resolution` points) is scikit-fuzzy's algorithm, for cross-checks.
    resolution : int, optional
        Output grid points of the sampled centroid.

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
    return Mamdani([inputs], [outputs], rules, resolution=resolution, centroid=centroid)


@functools.lru_cache(maxsize=16)
def _rule_map(deadzone: float) -> tuple[Mamdani, float]:
    """Return the rule base of a dead zone and its ``sup f(x) / x``, built once.

    The engine is immutable, so compensators with the same dead zone (a
    compensator and its copy capped for a period) share it.
    """
    system = output_rule_base(deadzone)
    # sup f(x) / x on a grid of (0, 1] (f = 0 in the dead zone, constant past 1)
    x = np.linspace(0.0, 1.0, 4001)[1:]
    x = x[x > deadzone]
    # + 1e-6 relative: the grid's sup is ~3e-7 below the true one
    slope = float(np.max(system.evaluate(x[:, None]).value[:, 0] / x)) * 1.000001
    return system, slope


@dataclass(frozen=True)
class FuzzyCompensator:
    """Fuzzy compensation: two output channels and a lateral channel.

    ``phi1 = gain1 f(y1 / scale1)`` and ``phi2 = gain2 f(y2 / scale2) +
    v_ref lateral_gain f(e_y / lateral_scale)``, with ``f`` the five-rule
    Mamdani map of :func:`output_rule_base` (odd, dead zone, ``|f| <= 1``).

    Parameters
    ----------
    scale : tuple of float, optional
        Normalization ``(m, rad)`` of ``(y1, y2)``: errors beyond are "big".
    gain : tuple of float, optional
        ``(m/s, rad/s)``: the largest compensation, reached for big errors.
    deadzone : float, optional
        Normalized dead zone: ``f = 0`` for normalized errors up to it, so the
        paper's law acts alone for ``|y_i| <= deadzone * scale_i`` and
        ``|e_y| <= deadzone * lateral_scale``.
    lateral_scale : float, optional
        Normalization of the lateral error ``e_y`` in m.
    lateral_gain : float, optional
        In rad/m: the lateral channel turns the robot towards the path at up to
        ``lateral_gain |v_ref|`` rad/s (Kanayama's ``v_r K_y e_y`` term, shaped
        by ``f``). 0 switches the channel off.

    Notes
    -----
    The centroid is exact (no output grid). One robot is evaluated on Python
    floats (microseconds); a batch, with numpy. The output channels satisfy
    ``y_i phi_i >= 0``; the lateral channel is an extension beyond that sector
    argument (``docs/fuzzy.md``).
    """

    scale: tuple[float, float] = (0.5, 0.5)
    gain: tuple[float, float] = (10.0, 10.0)
    deadzone: float = 0.02
    lateral_scale: float = 0.25
    lateral_gain: float = 0.5
    system: Mamdani = field(init=False, repr=False, compare=False)
    #: ``sup f(x) / x`` of the rule base's map (a grid of 4,001 points, +1e-6).
    f_slope: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("scale", "gain"):
            value = tuple(getattr(self, name))
            if len(value) != 2:
                raise ValueError(f"`{name}` must have 2 entries, got {value!r}")
            checked = tuple(check_finite_float(v, name) for v in value)
            # a gain of 0 switches its channel off (as a period's cap may)
            if any(v < 0.0 for v in checked) or (
                name == "scale" and min(checked) == 0.0
            ):
                expected = "positive" if name == "scale" else ">= 0"
                raise ValueError(f"`{name}` entries must be {expected}, got {value!r}")
            object.__setattr__(self, name, checked)
        object.__setattr__(
            self, "lateral_scale", check_positive(self.lateral_scale, "lateral_scale")
        )
        lateral_gain = check_finite_float(self.lateral_gain, "lateral_gain")
        if lateral_gain < 0.0:
            raise ValueError(f"`lateral_gain` must be >= 0, got {lateral_gain}")
        object.__setattr__(self, "lateral_gain", lateral_gain)
        system, slope = _rule_map(check_positive(self.deadzone, "deadzone"))
        object.__setattr__(self, "system", system)
        object.__setattr__(self, "f_slope", slope)

    @property
    def bound(self) -> tuple[float, float]:
        """The output channels' bound ``|phi_i| <= gain_i`` (without lateral)."""
        return self.gain

    @property
    def sector_slope(self) -> tuple[float, float]:
        """The output channels' sector ``0 <= phi_i / y_i <= K_i`` (1/s).

        ``K_i = gain_i / scale_i * sup f(x) / x`` (:attr:`f_slope`).
        """
        return (
            self.gain[0] / self.scale[0] * self.f_slope,
            self.gain[1] / self.scale[1] * self.f_slope,
        )

    def for_period(self, period: float, h: float) -> FuzzyCompensator:
        """Return this compensator with its gains capped for a sampled loop.

        Held over ``Ts``, a channel ``y' = -y/h - phi(y)`` with ``phi`` in the
        sector ``[0, K]`` gives ``y_(k+1) = y_k - Ts (y_k/h + phi(y_k))``: it
        converges without overshoot (``y`` keeps its sign) if ``Ts (1/h + K)
        <= 1``, and oscillates beyond. Each gain is scaled down, where needed,
        to ``K_i = 1/Ts - 1/h``; with ``Ts >= h`` the law alone is already
        deadbeat and the output channels are switched off. The lateral channel
        is kept (``docs/fuzzy.md``).

        Parameters
        ----------
        period : float
            The control period ``Ts`` in s.
        h : float
            The prediction time of the law in s.

        Returns
        -------
        FuzzyCompensator
            The capped compensator (this one if no cap acts).
        """
        ts, h = check_positive(period, "period"), check_positive(h, "h")
        allowed = max(0.0, 1.0 / ts - 1.0 / h)
        k1, k2 = self.sector_slope
        gains = (
            self.gain[0] * min(1.0, allowed / k1) if k1 > 0.0 else self.gain[0],
            self.gain[1] * min(1.0, allowed / k2) if k2 > 0.0 else self.gain[1],
        )
        if gains == self.gain:
            return self
        return replace(self, gain=gains)

    def _f(self, x: float) -> tuple[float, list[float]]:
        if abs(x) <= self.deadzone:  # only ZE fires: f = 0 exactly (see _batch)
            return 0.0, [0.0, 0.0, 1.0, 0.0, 0.0]
        value, strengths, _, _ = self.system.evaluate_one([x])
        return value[0], strengths

    def _one(
        self, y1: float, y2: float, e_y: float, v_ref: float
    ) -> tuple[tuple[float, float], list[list[float]]]:
        """``phi`` and the activations of the three channels, on floats."""
        f1, a1 = self._f(y1 / self.scale[0])
        f2, a2 = self._f(y2 / self.scale[1])
        if self.lateral_gain > 0.0:
            f3, a3 = self._f(e_y / self.lateral_scale)
        else:
            f3, a3 = 0.0, [0.0] * len(LABELS)
        phi2 = f2 * self.gain[1] + v_ref * self.lateral_gain * f3
        return (f1 * self.gain[0], phi2), [a1, a2, a3]

    def _batch(
        self, y1: Any, y2: Any, e_y: Any, v_ref: Any, return_activations: bool
    ) -> tuple[tuple[Any, Any], Any]:
        x = np.stack(
            np.broadcast_arrays(
                y1 / self.scale[0], y2 / self.scale[1], e_y / self.lateral_scale
            ),
            -1,
        )  # (..., 3): the channels
        if return_activations:
            out = self.system.evaluate(x[..., None], return_activations=True)
            f, activations = out.value[..., 0], out.activations
        else:
            # Inside the dead zone only ZE fires and f is exactly 0 (its centroid):
            # evaluate only the channels outside it, which near the reference
            # (a converged fleet) is almost none of them.
            f = np.zeros(x.shape)
            outside = np.abs(x) > self.deadzone
            if np.any(outside):
                f[outside] = self.system.evaluate(x[outside][:, None]).value[:, 0]
            activations = None
        phi2 = f[..., 1] * self.gain[1] + v_ref * self.lateral_gain * f[..., 2]
        return (f[..., 0] * self.gain[0], phi2), activations

    def phi(self, ex: Any, ey: Any, eth: Any, s: Any, v_ref: Any) -> tuple[Any, Any]:
        """``(phi1, phi2)`` from the tracking error components, floats or arrays."""
        return self.output_phi(ex - s * ey, eth, ey, v_ref)

    def output_phi(self, y1: Any, y2: Any, e_y: Any, v_ref: Any) -> tuple[Any, Any]:
        """``(phi1, phi2)`` from the outputs and the lateral error, floats or arrays."""
        if isinstance(y1, float):
            phi, _ = self._one(y1, y2, float(e_y), float(v_ref))
            return phi
        phi, _ = self._batch(y1, y2, e_y, v_ref, False)
        return phi

    def __call__(
        self,
        y: npt.ArrayLike,
        e_y: npt.ArrayLike = 0.0,
        v_ref: npt.ArrayLike = 0.0,
        *,
        return_activations: bool = False,
    ) -> Any:
        """Return ``phi (..., 2)`` for outputs `y`, lateral error and speed.

        Parameters
        ----------
        y : array_like, shape (..., 2)
            Controlled outputs ``(y1, y2)`` in m and rad.
        e_y : array_like, shape (...), optional
            Lateral error in m (the lateral channel's input).
        v_ref : array_like, shape (...), optional
            Reference speed in m/s (scales the lateral channel).
        return_activations : bool, optional
            Also return rule activations ``(..., 3, 5)`` (channel y1, y2, e_y;
            rule NB..PB).

        Returns
        -------
        ndarray, shape (..., 2), or tuple of it and the activations
            The compensation ``(phi1, phi2)`` in m/s and rad/s.
        """
        y = as_components(y, "y", 2, ("y1", "y2"))
        e_y = as_finite_array(e_y, "e_y")
        v_ref = as_finite_array(v_ref, "v_ref")
        if y.ndim == 1 and e_y.ndim == 0 and v_ref.ndim == 0:
            y1, y2 = y.tolist()
            pair, strengths = self._one(y1, y2, float(e_y), float(v_ref))
            if return_activations:
                return np.array(pair), np.array(strengths)
            return np.array(pair)
        with np.errstate(all="ignore"):  # huge errors saturate; checked below
            (phi1, phi2), act = self._batch(
                y[..., 0], y[..., 1], e_y, v_ref, return_activations
            )
            phi = np.stack(np.broadcast_arrays(phi1, phi2), -1)
        if not np.isfinite(phi).all():
            raise ValueError(
                "the compensation is not finite for these `y`, `e_y`, `v_ref` "
                "(beyond a physical scale)"
            )
        return (phi, act) if return_activations else phi


#: The compensator of the look-ahead outputs ``z`` (m, m): TurtleBot-scale
#: errors (5 cm is "big", a 1 mm dead zone), gains capped for the period by
#: :meth:`FuzzyCompensator.for_period`, no lateral channel (``z2`` is the
#: lateral error of the point). Tuned in ``docs/fuzzy.md``.
LOOKAHEAD_COMPENSATOR = FuzzyCompensator(
    scale=(0.05, 0.05), gain=(1.0, 0.13), deadzone=0.02, lateral_gain=0.0
)


@dataclass(frozen=True, repr=False)
class TSFMPC(KernelController):
    """Taylor-series MPC with fuzzy compensation, ``u = ctrl(t, q, ref)``.

    The Taylor-series law on one of two output pairs, plus the compensation
    of :class:`FuzzyCompensator` injected in output space so that ``y_i' =
    -y_i / h - phi_i`` (``docs/fuzzy.md``):

    * ``lookahead=None`` (the paper's): the law of :class:`~tsfmpc.TaylorMPC`
      on ``y = (e_x - s e_y, e_theta)``: ``omega += phi2``, ``v += phi1 +
      (e_y + s e_x) phi2`` (derivation in ``docs/theory.md``). It leaves
      ``e_y`` uncontrolled where ``omega_ref = 0`` (the lateral channel of the
      compensator turns the robot back only outside its dead zone).
    * ``lookahead=b``: the law of :class:`~tsfmpc.LookaheadTaylorMPC` on the
      error ``z`` of a point ``|b|`` ahead of the axle in the direction of
      travel (robot frame): ``v += phi1``, ``omega += phi2 / b``. It converges
      on straight lines, reverses with ``b < 0`` where ``v_ref < 0`` by
      itself, and from rest backs up only if the point's error is behind the
      robot (``v`` is the projection of the point's desired velocity on the
      heading).

    Parameters
    ----------
    h : float
        Prediction time in s.
    compensator : FuzzyCompensator, 'default' or None, optional
        The compensator; None switches it off (the plain law). 'default':
        ``FuzzyCompensator()`` on the paper's outputs,
        :data:`LOOKAHEAD_COMPENSATOR` on the look-ahead point's.
    sign_at_zero : float, optional
        ``sgn(0)``, see :func:`~tsfmpc.tsmpc_input` (paper's outputs only).
        The default 0 makes ``y1 = e_x`` where ``omega_ref = 0``: the lateral
        error then does not drive ``v`` (at rest and heading along the path,
        the robot backs up only if the reference is behind it).
    omega_deadband : float, optional
        Deadband on ``omega_ref``, see :func:`~tsfmpc.tsmpc_input` (paper's
        outputs only). On a spline path whose straight legs have ``|omega_ref|
        ~ 1e-5`` rad/s, ``sgn`` picks ``y1 = e_x -+ e_y`` and a robot beside
        the path at rest backs up at full speed; a deadband above those values
        keeps ``y1 = e_x`` there.
    sign_smoothing : float, optional
        ``s = tanh(omega_ref / eps)``, see :func:`~tsfmpc.tsmpc_input`.
    lookahead : float or None, optional
        None: the paper's outputs. ``b_0`` in m (non-zero): the look-ahead
        point's, at least ``|b_0|`` ahead (see
        :class:`~tsfmpc.LookaheadTaylorMPC`).
    lookahead_time : float or None, optional
        ``tau`` in s of the schedule ``|b| = max(|b_0|, |v_ref| tau)``; None:
        with a period, the value of
        :func:`~tsfmpc.controllers.lookahead.lookahead_time` for the fastest
        compensated rate ``1/h + K`` (the held heading loop stays stable at
        every speed), else 0. Look-ahead only.
    period : float or None, keyword-only
        None: continuous-time design, evaluated at the sample's start. A
        control period ``Ts`` in s: the law at mid-sample (as
        :class:`~tsfmpc.TaylorMPC`) and the compensator's gains capped for
        that period (:meth:`FuzzyCompensator.for_period`), so that the
        compensated loop still converges without overshoot.
    passes : int, keyword-only
        Passes of the mid-sample prediction (with a period).

    Attributes
    ----------
    applied_compensator : FuzzyCompensator or None
        The compensator as applied: `compensator`, capped for `period`.
    applied_lookahead_time : float
        The ``tau`` in use (0 with the paper's outputs).

    Examples
    --------
    >>> from tsfmpc import line
    >>> ctrl = TSFMPC(h=0.2, lookahead=0.2, period=0.05)
    >>> ref = line(speed=0.2)(0.0)
    >>> ctrl(0.0, ref.q + [0.0, 0.05, 0.0], ref).round(3)  # 5 cm left: turn right
    array([ 0.103, -1.792])
    """

    h: float
    compensator: FuzzyCompensator | Literal["default"] | None = "default"
    sign_at_zero: float = 0.0
    omega_deadband: float = 0.0
    sign_smoothing: float = 0.0
    lookahead: float | None = None
    lookahead_time: float | None = None
    law: TaylorMPC = field(init=False, repr=False, compare=False)
    applied_compensator: FuzzyCompensator | None = field(
        init=False, repr=False, compare=False
    )
    applied_lookahead_time: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        h, s0, db = check_law_options(self.h, self.sign_at_zero, self.omega_deadband)
        eps = check_smoothing(self.sign_smoothing)
        for name, value in (
            ("h", h),
            ("sign_at_zero", s0),
            ("omega_deadband", db),
            ("sign_smoothing", eps),
        ):
            object.__setattr__(self, name, value)
        comp = self.compensator
        if isinstance(comp, str) and comp == "default":
            paper = self.lookahead is None
            comp = FuzzyCompensator() if paper else LOOKAHEAD_COMPENSATOR
            object.__setattr__(self, "compensator", comp)
        if comp is not None and not isinstance(comp, FuzzyCompensator):
            raise TypeError(
                "`compensator` must be a FuzzyCompensator, 'default' or None, "
                f"got {comp!r}"
            )
        law = TaylorMPC(h, s0, db, eps, period=self.period, passes=self.passes)
        object.__setattr__(self, "law", law)
        if comp is not None and self.period is not None:
            comp = comp.for_period(self.period, h)
        object.__setattr__(self, "applied_compensator", comp)
        tau = 0.0
        if self.lookahead is None:
            if self.lookahead_time is not None:
                raise ValueError(
                    "`lookahead_time` needs a `lookahead` (the paper's outputs "
                    f"have no look-ahead point), got {self.lookahead_time!r}"
                )
        else:
            b = check_lookahead(self.lookahead, self.lookahead_time)
            object.__setattr__(self, "lookahead", b)
            if comp is not None and comp.lateral_gain > 0.0:
                raise ValueError(
                    "`compensator.lateral_gain` must be 0 with a `lookahead` (the "
                    "point's error z2 is already lateral), got "
                    f"{comp.lateral_gain}"
                )
            if self.lookahead_time is not None:
                tau = float(self.lookahead_time)
            elif self.period is not None:
                rate = 1.0 / h + (0.0 if comp is None else max(comp.sector_slope))
                tau = lookahead_time(self.period, rate)
        object.__setattr__(self, "applied_lookahead_time", tau)

    def capabilities(self) -> Capabilities:
        """Return the period, lead, lateral behaviour and ``omega`` deadband."""
        caps = self.law.capabilities()
        if self.lookahead is None:
            return caps
        # the look-ahead point's outputs remove e_y on straight lines, no sgn
        return replace(caps, controls_lateral_on_straights=True, omega_deadband=0.0)

    def largest_stable_period(self, reference: ReferenceSample) -> float:
        """Return the largest stable control period (s) on `reference`.

        The smaller of the law's bound (:meth:`TaylorMPC.largest_stable_period`
        for the paper's outputs, the frozen-time bound of the held loop with
        the schedule kept for the look-ahead point's; the compensator is zero
        near the reference) and the compensated
        channels' ``2 / (1/h + K)``, with ``K`` the applied compensator's
        largest sector slope: beyond it, errors outside the dead zone
        oscillate and grow (``docs/fuzzy.md``).
        """
        if self.lookahead is None:
            bound = self.law.largest_stable_period(reference)
        else:
            bound = frozen_time_stable_period(KeptSchedule(self), reference)
        if self.applied_compensator is None:
            return bound
        k = max(self.applied_compensator.sector_slope)
        return min(bound, 2.0 / (1.0 / self.h + k))

    def kernel(self, q: Pose, q_r: Pose, v_r: Any, w_r: Any, ops: Ops) -> Input:
        """Return the law plus the compensation at pose `q`, on components."""
        comp = self.applied_compensator
        if self.lookahead is not None:
            b = lookahead_distance(
                self.lookahead, self.applied_lookahead_time, v_r, ops
            )
            z1, z2, f1, f2 = lookahead_terms(q, q_r, v_r, w_r, b, ops)
            psi = (0.0, 0.0) if comp is None else comp.output_phi(z1, z2, 0.0, v_r)
            return lookahead_input(z1, z2, f1, f2, b, self.h, *psi)
        ex, ey, eth, heading = error_and_heading(*q, *q_r, ops)
        s = self.law.sign(w_r, ops)
        phi = (0.0, 0.0) if comp is None else comp.phi(ex, ey, eth, s, v_r)
        return taylor_input(
            ex, ey, eth, v_r, w_r, s, self.h, ops, phi[0], phi[1], heading
        )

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
            Also return the rule activations ``(..., 3, 5)`` (channel y1, y2,
            e_y; rule NB..PB).

        Returns
        -------
        ndarray, shape (..., 2), or tuple of it and the activations
            ``phi`` in m/s and rad/s (m/s and m/s on the look-ahead outputs,
            see :meth:`outputs`; zeros when the compensator is off), of
            the applied compensator.
        """
        y, e_y = self.outputs(q, ref)
        if self.applied_compensator is None:
            zeros = np.zeros_like(y)
            return (
                (zeros, np.zeros((*y.shape[:-1], 3, len(LABELS))))
                if return_activations
                else zeros
            )
        return self.applied_compensator(
            y, e_y, ref.v, return_activations=return_activations
        )

    def outputs(self, q: npt.ArrayLike, ref: ReferenceSample) -> tuple[Any, Any]:
        """Return the compensated outputs ``y (..., 2)`` and the lateral error.

        The paper's ``(e_x - s e_y, e_theta)`` (m, rad) and ``e_y`` (m), or
        the look-ahead point's error in the robot frame ``(z1, z2)`` (m, m)
        and 0 (that compensator has no lateral channel).

        Parameters
        ----------
        q : array_like, shape (..., 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference sample(s), broadcasting against `q`.

        Returns
        -------
        tuple of ndarray
            ``y (..., 2)`` and ``e_y (...)``.
        """
        q = as_components(q, "q", 3, POSE)
        if self.lookahead is None:
            e = tracking_error(q, ref.q)
            s = self.law.sign(np.asarray(ref.omega, dtype=float))  # as the law does
            y1, e_y = e[..., 0] - s * e[..., 1], e[..., 1]
            y = np.stack(np.broadcast_arrays(y1, e[..., 2]), -1)
            return y, e_y
        v_r = np.asarray(ref.v, dtype=float)
        b = lookahead_distance(self.lookahead, self.applied_lookahead_time, v_r, ARRAY)
        z1, z2, _, _ = lookahead_terms(
            split(q), split(ref.q), v_r, np.asarray(ref.omega, dtype=float), b, ARRAY
        )
        y = np.stack(np.broadcast_arrays(z1, z2), -1)
        return y, np.zeros(y.shape[:-1])
