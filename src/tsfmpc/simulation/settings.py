"""The settings of a run, validated once into one frozen object.

:func:`make_settings` is the front door's only validator: one small check per
concept (time grid, control period against the controller's declared one,
recording, noise, plant, delay, limits, divergence). The run loop trusts what
it returns.
"""

from __future__ import annotations

import functools
import math
import os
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
from .plant import KinematicPlant, Plant, PlantMismatch

__all__ = [
    "FEEDBACK",
    "Options",
    "Settings",
    "check_callables",
    "estimate_memory",
    "make_settings",
    "memory_budget",
    "run_length",
]

#: The most steps one run may take (about a day for one robot at 1e5 steps/s).
MAX_STEPS = 10**10
#: Bytes per kept (record row, robot): q, e, u, the measured pose and the error's
#: temporaries when the record is built.
BYTES_PER_ROBOT_ROW = 8 * 20
#: Bytes of one block of the reference (true and seen) and its temporaries.
BYTES_REFERENCE = 8 * 40 * (1 << 16)


def estimate_memory(n_rows: int, n_robots: int) -> int:
    """Return the bytes a run keeping `n_rows` records of `n_robots` needs."""
    return BYTES_PER_ROBOT_ROW * n_rows * n_robots + 8 * 5 * n_rows + BYTES_REFERENCE


def memory_budget() -> int:
    """Half of this machine's physical memory (8 GiB where it cannot be read)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (AttributeError, ValueError, OSError):
        return 8 << 30


#: What the controller sees: the true pose, or the plant's wheel odometry.
FEEDBACK = ("truth", "odometry")


@dataclass(frozen=True)
class Options:
    """The options of a run, validated (see :func:`~tsfmpc.simulate`).

    Everything that does not depend on the controller, the reference or the
    robots: :func:`~tsfmpc.simulate` and :func:`~tsfmpc.monte_carlo` build one
    from their keywords and pass it on, so that each option is declared and
    checked once. :func:`make_settings` binds it to a run.
    """

    t_final: float | None
    dt: float
    control_period: float | None = None
    measurement_noise: Any = 0.0
    plant: Any = None
    measurement_delay: int = 0
    limits: ActuatorLimits | None = None
    record_every: int = 1
    divergence_bound: float = 1e3
    feedback: str = "truth"
    memory_limit: float | None = None
    workers: int = 1

    def __post_init__(self) -> None:
        put = functools.partial(object.__setattr__, self)
        put("dt", check_positive(self.dt, "dt"))
        if self.t_final is not None:
            put("t_final", check_positive(self.t_final, "t_final"))
        if self.control_period is not None:
            put("control_period", check_positive(self.control_period, "control_period"))
        put("measurement_noise", _noise(self.measurement_noise))
        put("plant", _plant(self.plant))
        put("measurement_delay", _delay(self.measurement_delay))
        if self.limits is not None and not isinstance(self.limits, ActuatorLimits):
            raise TypeError(f"`limits` must be an ActuatorLimits, got {self.limits!r}")
        put("record_every", check_positive_int(self.record_every, "record_every"))
        put(
            "divergence_bound",
            check_positive(self.divergence_bound, "divergence_bound"),
        )
        if self.feedback not in FEEDBACK:
            raise ValueError(
                f"`feedback` must be one of {', '.join(map(repr, FEEDBACK))}; "
                f"got {self.feedback!r}"
            )
        if self.memory_limit is not None:
            put("memory_limit", check_positive(self.memory_limit, "memory_limit"))
        put("workers", check_positive_int(self.workers, "workers"))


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
    plant: Any
    delay: int
    limits: ActuatorLimits | None
    rng: np.random.Generator | list[np.random.Generator] | None
    seed: int | None
    bound: float
    capabilities: Capabilities
    feedback: str
    workers: int = 1

    @property
    def batch(self) -> bool:
        """True for a batch of robots, ``q0 (N, 3)``."""
        return self.q0.ndim == 2


def check_callables(controller: Any, reference: Any) -> None:
    """Refuse a controller or a reference that cannot be called."""
    if not callable(controller):
        raise TypeError(
            "`controller` must be callable as controller(t, q, ref), "
            f"got {controller!r}"
        )
    if not callable(reference):
        raise TypeError(
            f"`reference` must be callable as reference(t), got {reference!r}"
        )


def run_length(options: Options, reference: Any) -> tuple[float, int]:
    """Return the run's duration (s) and its number of steps of ``dt``.

    An explicit `t_final` must be a multiple of `dt` (else the error names
    the two nearest that are); None runs to the reference's ``t_max``
    rounded down to a multiple of `dt` (the reference ends there).
    """
    dt = options.dt
    if options.t_final is not None:
        return options.t_final, _steps(options.t_final, dt, "t_final")
    t_max = getattr(reference, "t_max", None)
    if t_max is None:
        raise ValueError(
            "`t_final` must be given for a reference without an end (`t_max`), "
            f"got None for {reference!r}"
        )
    t_max = check_positive(t_max, "reference.t_max")
    ratio = t_max / dt
    n = math.floor(ratio + 1e-9 * max(1.0, ratio))  # a multiple up to round-off
    if n < 1:
        raise ValueError(
            f"`t_final` = None runs to the reference's t_max = {t_max:g} s, "
            f"shorter than one `dt` = {dt:g} s"
        )
    _steps(n * dt, dt, "t_final")  # the step limit
    return n * dt, n


def make_settings(
    controller: Any,
    reference: Any,
    q0: npt.ArrayLike,
    options: Options,
    rng: Any = None,
) -> Settings:
    """Bind validated `options` to a controller, reference, robots and noise."""
    check_callables(controller, reference)
    q0 = as_components(q0, "q0", 3, POSE)
    if q0.ndim > 2 or (q0.ndim == 2 and len(q0) == 0):
        raise ValueError(
            f"`q0` must have shape (3,) or (N, 3) with N >= 1, got {q0.shape}"
        )
    dt = options.dt
    t_final, n_steps = run_length(options, reference)
    capabilities = capabilities_of(controller)
    period = _control_period(options.control_period, capabilities.period, dt)
    hold = _steps(
        period,
        dt,
        "control_period"
        if options.control_period is not None
        else "the controller's period",
    )
    if hold > n_steps:
        raise ValueError(
            f"`control_period` must be <= t_final = {t_final:g} s, got {period:g}"
        )
    every = options.record_every
    if n_steps % every:
        raise ValueError(
            f"`record_every` must divide the number of steps {n_steps}, got {every}"
        )
    _check_memory(n_steps, every, len(q0) if q0.ndim == 2 else 1, options.memory_limit)
    sigma = options.measurement_noise
    noisy = bool(np.any(sigma > 0))
    if noisy and rng is None:
        raise ValueError("`rng` must be given (a seed or Generator) when noise is on")
    return Settings(
        q0=q0,
        t_final=t_final,
        dt=dt,
        n_steps=n_steps,
        period=period,
        hold=hold,
        every=every,
        sigma=sigma,
        plant=_bind_plant(options.plant, q0),
        delay=options.measurement_delay,
        limits=options.limits,
        rng=_noise_source(rng, q0) if noisy else None,
        seed=int(rng) if isinstance(rng, (int, np.integer)) else None,
        bound=options.divergence_bound,
        capabilities=capabilities,
        feedback=options.feedback,
        workers=options.workers,
    )


def _steps(duration: float, dt: float, name: str) -> int:
    ratio = duration / dt
    if not ratio <= MAX_STEPS:  # also inf
        label = name if name.startswith("the ") else f"`{name}`"
        raise ValueError(
            f"{label} / `dt` = {ratio:.3g} steps is beyond the {MAX_STEPS:.0e} a "
            "run may take: lengthen `dt` or shorten the duration"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        label = name if name.startswith("the ") else f"`{name}`"
        below = max(1, math.floor(ratio))
        nearest = sorted({below * dt, (below + 1) * dt})
        raise ValueError(
            f"{label} must be a positive multiple of `dt` = {dt}, got {duration} "
            f"({ratio:.6g} steps): the nearest are "
            + " and ".join(f"{v:.12g}" for v in nearest)
        )
    return int(n)


def _check_memory(
    n_steps: int, every: int, n_robots: int, memory_limit: float | None
) -> None:
    """Refuse, before any work, a run whose record would not fit the budget."""
    budget = memory_budget() if memory_limit is None else memory_limit
    need = estimate_memory(n_steps // every + 1, n_robots)
    if need <= budget:
        return
    rows = (budget - BYTES_REFERENCE) // (BYTES_PER_ROBOT_ROW * n_robots + 40)
    hint = ""
    if rows >= 2:
        wanted = math.ceil(n_steps / (rows - 1))
        # the next divisor of the step count, looked for in a bounded range
        candidates = range(wanted, min(n_steps, wanted + 10**5) + 1)
        divisor = next((d for d in candidates if n_steps % d == 0), None)
        if divisor is None:
            hint = f"raise `record_every` to a divisor of {n_steps} >= {wanted}, "
        else:
            fits = estimate_memory(n_steps // divisor + 1, n_robots)
            hint = f"raise `record_every` to {divisor} (about {fits / 2**30:.3g} GiB), "
    origin = "half this machine's memory" if memory_limit is None else "given"
    raise MemoryError(
        f"simulate would keep about {need / 2**30:.3g} GiB ({n_steps // every + 1} "
        f"records of {n_robots} robots at record_every={every}), above the memory "
        f"limit {budget / 2**30:.3g} GiB ({origin}): {hint}simulate fewer robots "
        "per call (monte_carlo's chunk_size), or pass a larger `memory_limit`"
    )


def _control_period(
    requested: float | None, declared: float | None, dt: float
) -> float:
    """Return the loop's period: the one asked for, the controller's own."""
    if requested is None:
        return dt if declared is None else declared
    period = requested
    if declared is not None and abs(period - declared) > 1e-9 * declared:
        raise ValueError(
            f"`control_period` = {period!r} s differs from the controller's "
            f"declared period {declared!r} s: pass control_period=None to run it "
            "at its own, or use a controller built for this period"
        )
    return period


def _noise(measurement_noise: npt.ArrayLike) -> FloatArray:
    sigma = as_finite_array(measurement_noise, "measurement_noise")
    if sigma.shape not in ((), (3,)) or np.any(sigma < 0) or np.any(sigma > 1e3):
        raise ValueError(
            "`measurement_noise` must be a standard deviation in [0, 1000] (m, m, "
            f"rad), a scalar or shape (3,), got {sigma.tolist()}"
        )
    return sigma


def _noise_source(
    rng: Any, q0: FloatArray
) -> np.random.Generator | list[np.random.Generator]:
    """One generator for the run, or one per robot (a sequence of seeds)."""
    if isinstance(rng, (list, tuple)):
        if q0.ndim != 2 or len(rng) != len(q0):
            n = len(q0) if q0.ndim == 2 else 1
            raise ValueError(
                f"`rng` as a sequence must hold one seed per robot ({n}), "
                f"got {len(rng)}"
            )
        return [np.random.default_rng(r) for r in rng]
    try:
        return np.random.default_rng(rng)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            "`rng` must be a seed, a SeedSequence, a Generator or one seed per "
            f"robot, got {rng!r}"
        ) from exc


def _plant(plant: Any) -> Any:
    """Return the plant to drive: the kinematic one for None or a mismatch."""
    if plant is None:
        return KinematicPlant()
    if isinstance(plant, PlantMismatch):
        return KinematicPlant(plant)
    if not isinstance(plant, Plant):
        raise TypeError(
            "`plant` must be a PlantMismatch or a Plant (an object with "
            f"start(q0, dt) -> (run, state)), got {plant!r}"
        )
    return plant


def _bind_plant(plant: Any, q0: FloatArray) -> Any:
    """Refuse per-robot mismatch gains that do not match the robots."""
    if isinstance(plant, KinematicPlant):
        for name, gain in asdict(plant.mismatch).items():
            if np.ndim(gain) and (q0.ndim != 2 or np.shape(gain) != q0.shape[:1]):
                raise ValueError(
                    f"`plant.{name}` has shape {np.shape(gain)}: per-robot gains "
                    f"need a batch q0 of {np.shape(gain)[0]} robots, got q0 of "
                    f"shape {q0.shape}"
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
