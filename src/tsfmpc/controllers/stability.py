"""The largest stable control period of the Taylor-series law, held over a sample.

From the spectral radius of the one-sample error map of the closed loop,
linearized at zero error on a circle (exact unicycle, input held over the
sample), built from the law's kernels: the first ``Ts / h`` at which the radius
reaches 1. In units of ``h`` it depends on ``|omega_r| h`` only, not on
``v_r``; it falls from 2 on straight lines (the heading loop alone) to 0.59 at
``|omega_r| h = 2`` (``docs/real_robot.md``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .._kernels import arc, error_components, taylor_input
from .._ops import SCALAR
from .._typing import FloatArray
from .._validation import check_finite_float, check_positive
from .._workload import check_count
from ..protocols import ReferenceSample, capabilities_of
from .midsample import midsample

__all__ = ["frozen_time_stable_period", "max_stable_ratio", "sampled_spectral_radius"]


def _one_sample_map(
    e: FloatArray,
    a: float,
    omega_h: float,
    passes: int,
    k_v: float = 1.0,
    k_omega: float = 1.0,
) -> FloatArray:
    """Return the error after one held sample on a circle (``h = 1``, ``v_r = 1``).

    Time is in units of ``h``: ``Ts = a``, ``omega_r = omega_h``. The
    reference starts at the origin heading along x; the robot at the pose whose
    robot-frame error is `e`; it applies ``(k_v v, k_omega omega)``. ``passes
    = 0`` is the law at the sample's start, ``passes >= 1`` the mid-sample law.
    """
    ex, ey, eth = (float(v) for v in e)
    th = -eth
    c, s = math.cos(th), math.sin(th)
    x, y = -(c * ex - s * ey), -(s * ex + c * ey)
    if passes == 0:
        v, w = taylor_input(ex, ey, eth, 1.0, omega_h, 1.0, 1.0, SCALAR)
    else:
        x_m, y_m, th_m = arc(0.0, 0.0, 0.0, 1.0, omega_h, 0.5 * a, SCALAR)
        sign = SCALAR.sign(omega_h, 0.0, 0.0)  # as TaylorMPC's defaults

        def law(xp: Any, yp: Any, thp: Any) -> tuple[Any, Any]:
            err = error_components(xp, yp, thp, x_m, y_m, th_m, SCALAR)
            return taylor_input(*err, 1.0, omega_h, sign, 1.0, SCALAR)

        v, w = midsample(law, x, y, th, 1.0, omega_h, 0.5 * a, passes, SCALAR)
    x1, y1, th1 = arc(x, y, th, k_v * v, k_omega * w, a, SCALAR)
    x_r, y_r, th_r = arc(0.0, 0.0, 0.0, 1.0, omega_h, a, SCALAR)
    return np.array(error_components(x1, y1, th1, x_r, y_r, th_r, SCALAR))


def spectral_radius(
    a: float, omega_h: float, passes: int = 0, gains: tuple[float, float] = (1.0, 1.0)
) -> float:
    """Spectral radius of the linearized one-sample map (central differences)."""
    return _radius(lambda e: _one_sample_map(e, a, omega_h, passes, *gains))


def _radius(step: Callable[[FloatArray], FloatArray]) -> float:
    """Return the spectral radius of an error map linearized at zero."""
    d = 1e-6
    jac = np.stack([(step(d * u) - step(-d * u)) / (2 * d) for u in np.eye(3)], -1)
    return float(np.abs(np.linalg.eigvals(jac)).max())


#: A spectral radius above this is unstable. At omega_r = 0 the lateral mode is
#: exactly marginal (radius 1 up to the Jacobian's ~1e-10 error) and is not
#: counted.
MARGIN = 1.0 + 1e-8


@functools.lru_cache(maxsize=1024)
def _max_ratio(omega_h: float, passes: int, gains: tuple[float, float]) -> float:
    grid = np.linspace(0.01, 4.0, 400)
    # the scan stops at the first unstable ratio: `simulate` calls this for every
    # new configuration, and the points beyond the bound were never used
    first = next(
        (a for a in grid if spectral_radius(a, omega_h, passes, gains) > MARGIN),
        None,
    )
    if first is None:
        return float(grid[-1])
    hi = float(first)
    lo = hi - float(grid[1] - grid[0])
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if spectral_radius(mid, omega_h, passes, gains) > MARGIN:
            hi = mid
        else:
            lo = mid
    return lo


def max_stable_ratio(
    omega_h: float,
    *,
    passes: int = 0,
    k_v: float = 1.0,
    k_omega: float = 1.0,
) -> float:
    """Return the largest stable ``Ts / h`` of the held Taylor-series law.

    From the spectral radius of the one-sample error map of the closed loop,
    linearized at zero error on a circle (exact unicycle, input held over the
    sample): the first ``Ts / h`` at which it reaches 1 (scanned on a grid of
    0.01, then bisected). It does not depend on ``v_r``.

    Parameters
    ----------
    omega_h : float
        ``|omega_r| h``, in [0, 1000].
    passes : int, optional
        0: the law at the sample's start (``TaylorMPC()``); ``n >= 1``: the
        mid-sample law with ``n`` passes (``TaylorMPC(period=..., passes=n)``).
    k_v, k_omega : float, optional
        Actuator gains of the plant (``PlantMismatch``) in [0.001, 1000],
        linearized at zero error: the heading loop alone then needs
        ``Ts/h < 2 / k_omega``.

    Returns
    -------
    float
        The bound on ``Ts / h`` (4.0 if stable up to there).

    Examples
    --------
    >>> round(max_stable_ratio(0.0), 2)  # the heading loop alone: Ts < 2h
    2.0
    """
    w = check_finite_float(omega_h, "omega_h")
    if not 0.0 <= w <= 1e3:
        raise ValueError(f"`omega_h` must be in [0, 1000], got {w}")
    passes = check_count(passes, "passes", 0, 100, "as TaylorMPC's `MAX_PASSES`")
    gains = (check_positive(k_v, "k_v"), check_positive(k_omega, "k_omega"))
    for name, gain in zip(("k_v", "k_omega"), gains, strict=True):
        if not 1e-3 <= gain <= 1e3:
            raise ValueError(f"`{name}` must be in [0.001, 1000], got {gain}")
    return _max_ratio(round(w, 9), int(passes), gains)


def sampled_spectral_radius(
    controller: Any, period: float, v_ref: float, omega_ref: float
) -> float:
    """Spectral radius of any controller's linearized one-sample error map.

    The controller runs on a circle (constant ``v_ref``, ``omega_ref``), its
    input held over `period`, the reference passed at its declared lead; the
    map from the error at a sample to the error at the next is linearized at
    zero error by central differences. Below 1: the held loop is stable there
    (frozen-time: on a curve whose ``v_r``, ``omega_r`` vary slowly).

    Parameters
    ----------
    controller : callable
        ``u = controller(t, q, ref)``, designed for `period` if it has one.
    period : float
        The hold ``Ts`` in s.
    v_ref, omega_ref : float
        The circle's speed (m/s) and turn rate (rad/s).

    Returns
    -------
    float
        The spectral radius.
    """
    lead = capabilities_of(controller).reference_lead
    seen = ReferenceSample.trusted(
        np.array(lead),
        np.array(arc(0.0, 0.0, 0.0, v_ref, omega_ref, lead, SCALAR)),
        np.array(v_ref),
        np.array(omega_ref),
    )
    x_r, y_r, th_r = arc(0.0, 0.0, 0.0, v_ref, omega_ref, period, SCALAR)

    def step(e: FloatArray) -> FloatArray:
        ex, ey, eth = e.tolist()
        th = -eth
        c, s = math.cos(th), math.sin(th)
        x, y = -(c * ex - s * ey), -(s * ex + c * ey)
        v, w = np.asarray(controller(0.0, np.array([x, y, th]), seen)).tolist()
        x1, y1, th1 = arc(x, y, th, v, w, period, SCALAR)
        return np.array(error_components(x1, y1, th1, x_r, y_r, th_r, SCALAR))

    return _radius(step)


@functools.lru_cache(maxsize=4096)
def _frozen_bound(build: Any, v_ref: float, omega_ref: float) -> float:
    """First unstable period on a log grid of 1 ms ... 2 s, then bisected."""
    grid = np.geomspace(1e-3, 2.0, 34)  # steps of 26 %
    for i, ts in enumerate(grid):
        if sampled_spectral_radius(build(float(ts)), float(ts), v_ref, omega_ref) > (
            MARGIN
        ):
            if i == 0:
                return 0.0
            lo, hi = float(grid[i - 1]), float(ts)
            for _ in range(14):  # to 1.4e-5 relative
                mid = math.sqrt(lo * hi)
                radius = sampled_spectral_radius(build(mid), mid, v_ref, omega_ref)
                lo, hi = (lo, mid) if radius > MARGIN else (mid, hi)
            return lo
    return math.inf


def frozen_time_stable_period(build: Any, reference: ReferenceSample) -> float:
    """Largest stable period of a controller family along a reference (frozen time).

    The smallest, over samples of the reference (its fastest and its most
    curved instants and 12 spread in time), of the first period at which
    :func:`sampled_spectral_radius` exceeds 1 (log grid of 1 ms ... 2 s,
    then bisected to 1.4e-5 relative). A linearization at frozen ``(v_r,
    omega_r)``: a guide for references whose feed-forward varies slowly
    against the period, not a proof.

    Parameters
    ----------
    build : callable
        ``build(Ts)`` returns the controller as used at period ``Ts``
        (hashable: results are cached).
    reference : ReferenceSample
        The reference over the run's time grid.

    Returns
    -------
    float
        The bound in s (``inf`` if stable up to 2 s).
    """
    v = np.atleast_1d(reference.v)
    w = np.atleast_1d(reference.omega)
    picks = {int(np.argmax(np.abs(v))), int(np.argmax(np.abs(w)))}
    picks |= {int(i) for i in np.linspace(0, len(v) - 1, 12).round()}
    pairs = {(round(float(v[i]), 6), round(float(w[i]), 6)) for i in picks}
    bound: Callable[[Any, float, float], float] = _frozen_bound
    try:
        hash(build)
    except TypeError:  # a controller with unhashable fields: no cache
        bound = _frozen_bound.__wrapped__
    return min(bound(build, vi, wi) for vi, wi in sorted(pairs))
