"""The Taylor-series law under sampled control: a mid-sample variant, and its bound.

Held over a sample ``Ts``, the paper's law (derived in continuous time) acts on
the pose and reference of the sample's start for the whole sample: its
steady-state error grows in proportion to ``Ts``. :class:`SampledTaylorMPC`
evaluates the same law at the middle of the coming sample instead: the
reference at ``t + Ts/2`` (the caller passes it, see ``reference_lead``) and the
robot's pose predicted there along the exact arc of the input being chosen (a
fixed-point pass from the feed-forward: predict with ``(v_r, omega_r)``, apply
the law there). Like the midpoint rule,
this cancels the first-order error of the hold; the extension is opt-in and not
the paper's.

:func:`max_stable_period` is the largest stable ``Ts/h`` of either variant as a
function of ``|omega_r| h``, from the spectral radius of the linearized
one-sample error map on a circle (exact plant, held input; RELIABILITY T2).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from ._ops import ARRAY, SCALAR, Ops
from ._typing import FloatArray
from ._validation import as_components, check_positive, check_positive_int
from .models import POSE, _split, _tracking_error
from .trajectories import ReferenceSample
from .tsmpc import _set_law_options, _tsmpc_input

__all__ = ["SampledTaylorMPC", "max_stable_period"]


def _arc(x: Any, y: Any, th: Any, v: Any, w: Any, tau: float, ops: Ops) -> Any:
    """Return the pose after `tau` s at constant ``(v, w)`` (the exact arc)."""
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


@dataclass(frozen=True)
class SampledTaylorMPC:
    """The Taylor-series law evaluated at mid-sample, ``u = ctrl(t, q, ref)``.

    Parameters
    ----------
    h : float
        Prediction time in s.
    period : float
        The control period ``Ts`` in s over which the input is held.
    passes : int, optional
        Fixed-point passes of the mid-sample prediction (1 is enough for the
        error to become second order in ``Ts``; 2 trims the constant).
    sign_at_zero : float, optional
        ``sgn(0)``, see :func:`~tsfmpc.tsmpc.tsmpc_input`.
    omega_deadband : float, optional
        Deadband on ``omega_ref``, see :func:`~tsfmpc.tsmpc.tsmpc_input`.

    Notes
    -----
    ``ref`` must be the reference at ``t + reference_lead`` (= ``period / 2``):
    :func:`~tsfmpc.simulate.simulate` passes it so; a robot's loop passes the
    planned reference half a sample ahead. The measured pose is the one at
    ``t``. Like the paper's law, it leaves ``e_y`` uncontrolled where
    ``omega_ref = 0``.

    Examples
    --------
    >>> from tsfmpc import figure_eight
    >>> ctrl = SampledTaylorMPC(h=0.1, period=0.02)
    >>> ctrl.reference_lead
    0.01
    """

    h: float
    period: float
    passes: int = 1
    sign_at_zero: float = 0.0
    omega_deadband: float = 0.0

    controls_lateral_on_straights: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _set_law_options(self)
        object.__setattr__(self, "period", check_positive(self.period, "period"))
        object.__setattr__(self, "passes", check_positive_int(self.passes, "passes"))

    @property
    def reference_lead(self) -> float:
        """How far ahead of ``t`` the reference sample must be: ``period / 2``."""
        return 0.5 * self.period

    def max_stable_period(self, omega_ref_max: float) -> float:
        """Largest stable control period in s on references with this |omega_r|."""
        return self.h * max_stable_period(abs(omega_ref_max) * self.h, "midpoint")

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` at `t`, `ref` taken at mid-sample.

        Parameters
        ----------
        t : float
            Time of the measurement in s (unused; the law is static).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s) at `t`.
        ref : ReferenceSample
            The reference at ``t + reference_lead``.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)`` to hold over ``[t, t + period)``.
        """
        q = as_components(q, "q", 3, POSE)
        if q.ndim == 1 and ref.q.ndim == 1:
            x, y, th = q.tolist()
            x_r, y_r, th_r = ref.q.tolist()
            v, w = self._input(
                x, y, th, x_r, y_r, th_r, float(ref.v), float(ref.omega), SCALAR
            )
            return np.array((v, w))
        v, w = self._input(*_split(q), *_split(ref.q), ref.v, ref.omega, ARRAY)
        return np.stack(np.broadcast_arrays(v, w), -1)

    def _input(
        self,
        x: Any,
        y: Any,
        th: Any,
        x_r: Any,
        y_r: Any,
        th_r: Any,
        v_r: Any,
        w_r: Any,
        ops: Ops,
    ) -> tuple[Any, Any]:
        s = ops.sign(w_r, self.omega_deadband, self.sign_at_zero)
        v, w = v_r, w_r  # first guess: the robot moves like the reference
        for _ in range(self.passes):
            x_m, y_m, th_m = _arc(x, y, th, v, w, 0.5 * self.period, ops)
            ex, ey, eth = _tracking_error(x_m, y_m, th_m, x_r, y_r, th_r, ops)
            v, w = _tsmpc_input(ex, ey, eth, v_r, w_r, s, self.h, ops)
        return v, w


def _one_sample_map(
    e: FloatArray,
    a: float,
    omega_h: float,
    variant: str,
    k_v: float = 1.0,
    k_omega: float = 1.0,
) -> FloatArray:
    """Return the error after one held sample on a circle (``h = 1``, ``v_r = 1``).

    Time is in units of ``h``: ``Ts = a``, ``omega_r = omega_h``. The
    reference starts at the origin heading along x; the robot at the pose whose
    robot-frame error is `e`; it applies ``(k_v v, k_omega omega)``.
    """
    ex, ey, eth = (float(v) for v in e)
    th = -eth
    c, s = math.cos(th), math.sin(th)
    x, y = -(c * ex - s * ey), -(s * ex + c * ey)
    if variant == "plain":
        v, w = _tsmpc_input(ex, ey, eth, 1.0, omega_h, 1.0, 1.0, SCALAR)
    else:
        x_m, y_m, th_m = _arc(0.0, 0.0, 0.0, 1.0, omega_h, 0.5 * a, SCALAR)
        law = SampledTaylorMPC(h=1.0, period=a)
        v, w = law._input(x, y, th, x_m, y_m, th_m, 1.0, omega_h, SCALAR)
    x1, y1, th1 = _arc(x, y, th, k_v * v, k_omega * w, a, SCALAR)
    x_r, y_r, th_r = _arc(0.0, 0.0, 0.0, 1.0, omega_h, a, SCALAR)
    return np.array(_tracking_error(x1, y1, th1, x_r, y_r, th_r, SCALAR))


def _spectral_radius(
    a: float, omega_h: float, variant: str, gains: tuple[float, float] = (1.0, 1.0)
) -> float:
    step = 1e-6
    jac = np.empty((3, 3))
    for j in range(3):
        d = np.zeros(3)
        d[j] = step
        jac[:, j] = (
            _one_sample_map(d, a, omega_h, variant, *gains)
            - _one_sample_map(-d, a, omega_h, variant, *gains)
        ) / (2 * step)
    return float(np.abs(np.linalg.eigvals(jac)).max())


#: A spectral radius above this is unstable. At omega_r = 0 the lateral mode is
#: exactly marginal (radius 1 up to the Jacobian's ~1e-10 error) and is not
#: counted, as in RELIABILITY T2's table.
_MARGIN = 1.0 + 1e-8


@functools.lru_cache(maxsize=1024)
def _max_ratio(omega_h: float, variant: str, gains: tuple[float, float]) -> float:
    grid = np.linspace(0.01, 4.0, 400)
    # the scan stops at the first unstable ratio: `simulate` calls this for every
    # new configuration, and the points beyond the bound were never used
    first = next(
        (a for a in grid if _spectral_radius(a, omega_h, variant, gains) > _MARGIN),
        None,
    )
    if first is None:
        return float(grid[-1])
    hi = float(first)
    lo = hi - float(grid[1] - grid[0])
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if _spectral_radius(mid, omega_h, variant, gains) > _MARGIN:
            hi = mid
        else:
            lo = mid
    return lo


def max_stable_period(
    omega_h: float,
    variant: str = "plain",
    *,
    k_v: float = 1.0,
    k_omega: float = 1.0,
) -> float:
    """Return the largest stable ``Ts / h`` for a given ``|omega_r| h``.

    From the spectral radius of the one-sample error map of the closed loop,
    linearized at zero error on a circle (exact unicycle, input held over the
    sample): the first ``Ts / h`` at which it reaches 1 (scanned on a grid of
    0.01, then bisected). It does not depend on ``v_r`` (RELIABILITY T2).

    Parameters
    ----------
    omega_h : float
        ``|omega_r| h``, >= 0.
    variant : {'plain', 'midpoint'}, optional
        The paper's law (:class:`~tsfmpc.TaylorMPC`) or the mid-sample variant
        (:class:`SampledTaylorMPC`, one pass).
    k_v, k_omega : float, optional
        Actuator gains of the plant (RELIABILITY P1), linearized at zero error:
        the heading loop alone then needs ``Ts/h < 2 / k_omega``.

    Returns
    -------
    float
        The bound on ``Ts / h`` (4.0 if stable up to there).

    Examples
    --------
    >>> round(max_stable_period(0.0), 2)  # the heading loop alone: Ts < 2h
    2.0
    """
    w = check_positive(omega_h, "omega_h") if omega_h != 0 else 0.0
    if variant not in ("plain", "midpoint"):
        raise ValueError(f"`variant` must be 'plain' or 'midpoint', got {variant!r}")
    gains = (check_positive(k_v, "k_v"), check_positive(k_omega, "k_omega"))
    return _max_ratio(round(float(w), 9), variant, gains)
