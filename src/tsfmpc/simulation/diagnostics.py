"""What `simulate` warns about after (or before) a run, and its thresholds."""

from __future__ import annotations

import warnings

import numpy as np

from ..protocols import ReferenceSample
from .result import SimulationResult

__all__ = [
    "CHATTER_RATE",
    "LATERAL_TOLERANCE",
    "LATERAL_WARN_DURATION",
    "SATURATION_WARN",
    "warn_beyond_stable_period",
    "warn_saturation",
    "warn_sign_chatter",
    "warn_straight_segments",
]

#: |e_y| (m) above which a straight reference segment counts as "lateral error
#: left uncontrolled" for controllers that declare that limitation, and the
#: time (s) such samples must add up to before `simulate` warns (isolated
#: zero crossings of omega_ref, as on the figure-eight, are not straights).
LATERAL_TOLERANCE = 1e-3
LATERAL_WARN_DURATION = 0.1

#: `simulate` warns when actuator limits changed more than this fraction of the
#: commands.
SATURATION_WARN = 0.25

#: More sign changes of omega_ref per second than this, outside the deadband,
#: count as round-off chatter (a figure-eight has 2 per period).
CHATTER_RATE = 10.0

# the warnings point at the caller of `simulate`: simulate -> here
_STACK = 3


def warn_beyond_stable_period(
    bound: float | None, period: float, reference: ReferenceSample
) -> None:
    """Warn when the control period exceeds the controller's declared bound."""
    if bound is None or period <= bound:
        return
    omega_max = float(np.abs(reference.omega).max())
    warnings.warn(
        f"control_period = {period:g} s exceeds the largest stable period "
        f"{bound:.4g} s of this controller for max |omega_r| = {omega_max:.3g} "
        "rad/s (sampled loop, docs/real_robot.md): expect divergence or "
        "oscillation",
        UserWarning,
        stacklevel=_STACK,
    )


def warn_saturation(fraction: float) -> None:
    """Warn when actuator limits changed many commands."""
    if fraction > SATURATION_WARN:
        warnings.warn(
            f"actuator limits acted on {fraction:.0%} of the "
            "commands: the law's convergence argument does not hold while saturated",
            UserWarning,
            stacklevel=_STACK,
        )


def warn_sign_chatter(flips: int, t_final: float) -> None:
    """Warn when sgn(omega_ref) flips often: v then jumps by 2 e_y / h each time.

    `flips` counts the sign changes over every step, outside the deadband.
    """
    if flips > CHATTER_RATE * t_final:
        warnings.warn(
            f"sgn(omega_ref) changes sign {flips / t_final:.3g} times per second: "
            "the law's v jumps by 2 e_y / h at each change (round-off chatter?); "
            "set omega_deadband (e.g. 1e-9) or sign_smoothing",
            UserWarning,
            stacklevel=_STACK,
        )


def warn_straight_segments(result: SimulationResult, deadband: float) -> None:
    """Warn when the lateral error sat uncontrolled on a straight segment."""
    straight = np.abs(result.omega_ref) <= deadband
    if not straight.any():
        return
    ey = np.abs(result.e[..., 1])
    # over the robots still running (a stopped robot's rows are NaN)
    lateral = ey if ey.ndim == 1 else np.fmax.reduce(ey, axis=1)
    blind = straight & (lateral > LATERAL_TOLERANCE)
    dt_rec = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
    # a run of k blind records spans (k - 1) intervals: an isolated instant with
    # omega_r = 0 (a figure-eight's inflection) is no straight segment
    runs = int(blind[0]) + int(np.count_nonzero(blind[1:] & ~blind[:-1]))
    duration = float(blind.sum() - runs) * dt_rec
    if duration > LATERAL_WARN_DURATION:
        warnings.warn(
            f"the reference is straight (omega_r = 0) for {duration:.3g} s while "
            f"|e_y| > {LATERAL_TOLERANCE} m: the paper's law does not remove a "
            "lateral error there (s = sgn(0) = 0); LookaheadTaylorMPC does",
            UserWarning,
            stacklevel=_STACK,
        )
