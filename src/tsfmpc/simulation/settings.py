"""The settings of a run, validated once into one frozen object.

:func:`make_settings` is the front door's only validator: one small check per
concept (time grid, control period against the controller's declared one,
recording, noise, plant, delay, limits, divergence). The run loop trusts what
it returns.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._typing import FloatArray
from .._validation import (
    as_components,
    as_finite_array,
    check_positive,
    check_positive_int,
)
from ..models import POSE
from ..protocols import Capabilities, capabilities_of
from .limits import ActuatorLimits
from .plant import PlantMismatch

__all__ = ["Settings", "make_settings"]


@dataclass(frozen=True)
class Settings:
    """A validated run configuration (see :func:`~tsfmpc.simulate`)."""

    q0: FloatArray
    t_final: float
    dt: float
    n_steps: int
    period: float
    hold: int
    every: int
    sigma: FloatArray
    plant: PlantMismatch
    delay: int
    limits: ActuatorLimits | None
    rng: np.random.Generator | None
    seed: int | None
    bound: float
    capabilities: Capabilities

    @property
    def batch(self) -> bool:
        """True for a batch of robots, ``q0 (N, 3)``."""
        return self.q0.ndim == 2


def make_settings(
    controller: Any,
    reference: Any,
    q0: npt.ArrayLike,
    *,
    t_final: float,
    dt: float,
    control_period: float | None,
    measurement_noise: npt.ArrayLike,
    plant: PlantMismatch | None,
    measurement_delay: int,
    limits: ActuatorLimits | None,
    rng: np.random.Generator | int | None,
    record_every: int,
    divergence_bound: float,
) -> Settings:
    """Validate the arguments of :func:`~tsfmpc.simulate`; see there."""
    if not callable(controller):
        raise TypeError(
            "`controller` must be callable as controller(t, q, ref), "
            f"got {controller!r}"
        )
    if not callable(reference):
        raise TypeError(
            f"`reference` must be callable as reference(t), got {reference!r}"
        )
    q0 = as_components(q0, "q0", 3, POSE)
    if q0.ndim > 2:
        raise ValueError(f"`q0` must have shape (3,) or (N, 3), got {q0.shape}")
    dt = check_positive(dt, "dt")
    t_final = check_positive(t_final, "t_final")
    n_steps = _steps(t_final, dt, "t_final")
    capabilities = capabilities_of(controller)
    period = _control_period(control_period, capabilities.period, dt)
    hold = _steps(
        period,
        dt,
        "control_period" if control_period is not None else "the controller's period",
    )
    if hold > n_steps:
        raise ValueError(
            f"`control_period` must be <= t_final = {t_final:g} s, got {period:g}"
        )
    every = check_positive_int(record_every, "record_every")
    if n_steps % every:
        raise ValueError(
            f"`record_every` must divide the number of steps {n_steps}, got {every}"
        )
    sigma = _noise(measurement_noise)
    noisy = bool(np.any(sigma > 0))
    if noisy and rng is None:
        raise ValueError("`rng` must be given (a seed or Generator) when noise is on")
    if limits is not None and not isinstance(limits, ActuatorLimits):
        raise TypeError(f"`limits` must be an ActuatorLimits, got {limits!r}")
    return Settings(
        q0=q0,
        t_final=t_final,
        dt=dt,
        n_steps=n_steps,
        period=period,
        hold=hold,
        every=every,
        sigma=sigma,
        plant=_plant(plant, q0),
        delay=_delay(measurement_delay),
        limits=limits,
        rng=np.random.default_rng(rng) if noisy else None,
        seed=int(rng) if isinstance(rng, (int, np.integer)) else None,
        bound=check_positive(divergence_bound, "divergence_bound"),
        capabilities=capabilities,
    )


def _steps(duration: float, dt: float, name: str) -> int:
    ratio = duration / dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        label = name if name.startswith("the ") else f"`{name}`"
        raise ValueError(
            f"{label} must be a positive multiple of `dt` = {dt}, got {duration} "
            f"({ratio:.6g} steps)"
        )
    return int(n)


def _control_period(requested: Any, declared: float | None, dt: float) -> float:
    """Return the loop's period: the one asked for, the controller's own."""
    if requested is None:
        return dt if declared is None else declared
    period = check_positive(requested, "control_period")
    if declared is not None and abs(period - declared) > 1e-9 * declared:
        raise ValueError(
            f"`control_period` = {period!r} s differs from the controller's "
            f"declared period {declared!r} s: pass control_period=None to run it "
            "at its own, or use a controller built for this period"
        )
    return period


def _noise(measurement_noise: npt.ArrayLike) -> FloatArray:
    sigma = as_finite_array(measurement_noise, "measurement_noise")
    if sigma.shape not in ((), (3,)) or np.any(sigma < 0):
        raise ValueError(
            "`measurement_noise` must be a standard deviation >= 0, a scalar or "
            f"shape (3,), got {sigma.tolist()}"
        )
    return sigma


def _plant(plant: PlantMismatch | None, q0: FloatArray) -> PlantMismatch:
    if plant is None:
        return PlantMismatch()
    if not isinstance(plant, PlantMismatch):
        raise TypeError(f"`plant` must be a PlantMismatch, got {plant!r}")
    for name, gain in asdict(plant).items():
        if np.ndim(gain) and (q0.ndim != 2 or np.shape(gain) != q0.shape[:1]):
            raise ValueError(
                f"`plant.{name}` has shape {np.shape(gain)}: per-robot gains need a "
                f"batch q0 of {np.shape(gain)[0]} robots, got q0 of shape {q0.shape}"
            )
    return plant


def _delay(measurement_delay: Any) -> int:
    delay = (
        int(measurement_delay)
        if isinstance(measurement_delay, (int, np.integer))
        else -1
    )
    if isinstance(measurement_delay, bool) or delay < 0:
        raise ValueError(
            "`measurement_delay` must be an int >= 0 (samples), "
            f"got {measurement_delay!r}"
        )
    return delay
