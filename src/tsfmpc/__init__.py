"""tsfmpc: Taylor-series fuzzy model predictive control for wheeled robots.

A closed-form, microsecond implementation of the Taylor-series predictive
tracking law of Yang et al. (2022) and its fuzzy compensator (TS-FMPC), with
the unicycle model, reference trajectories, baseline controllers, an RK4
closed-loop simulator with zero-order hold, and metrics. Plotting lives in
:mod:`tsfmpc.plotting`, the fuzzy engine in :mod:`tsfmpc.fuzzy`.

Every name below is imported on first use (``import tsfmpc`` itself imports
neither numpy's dependants nor matplotlib: ``benchmarks/bench_import.py``),
and so is every submodule reached as an attribute (``tsfmpc.plotting``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._version import __version__

if TYPE_CHECKING:  # what the names are, for type checkers and readers
    from .angles import wrap_angle
    from .control_loop import Command, ControlLoop, LoopStatus
    from .controllers import (
        NMPC,
        TSFMPC,
        FuzzyCompensator,
        Kanayama,
        LookaheadTaylorMPC,
        LQRTracker,
        MidSample,
        SampledTaylorMPC,
        TaylorMPC,
        lqr_gain,
        max_stable_ratio,
        tsmpc_input,
        tsmpc_outputs,
    )
    from .controllers.taylor import max_stable_period
    from .metrics import (
        Metrics,
        control_energy,
        iae,
        ise,
        rmse,
        summarize,
        time_to_tube,
    )
    from .models import (
        error_dynamics,
        tracking_error,
        unicycle,
        unicycle_from_wheel_speeds,
        wheel_speeds_from_unicycle,
    )
    from .paths import PathReference, feasible_path
    from .protocols import (
        Capabilities,
        Controller,
        ControlsOne,
        DeclaresCapabilities,
        DeclaresStabilityBound,
        EvaluatesOne,
        Reference,
        ReferencePoint,
        ReferenceSample,
    )
    from .references import (
        ReferenceTrajectory,
        circle,
        figure_eight,
        from_curve,
        from_timed_points,
        from_waypoints,
        limacon,
        line,
        spin,
    )
    from .simulation import (
        TURTLEBOT3_BURGER,
        ActuatorLimits,
        Failure,
        PlantMismatch,
        SimulationError,
        SimulationResult,
        Status,
        rk4_step,
        simulate,
    )

#: Public name -> the submodule that defines it, imported on first use.
_HOME = {
    "ActuatorLimits": "simulation",
    "Capabilities": "protocols",
    "Command": "control_loop",
    "ControlLoop": "control_loop",
    "Controller": "protocols",
    "ControlsOne": "protocols",
    "DeclaresCapabilities": "protocols",
    "DeclaresStabilityBound": "protocols",
    "EvaluatesOne": "protocols",
    "Failure": "simulation",
    "FuzzyCompensator": "controllers",
    "Kanayama": "controllers",
    "LQRTracker": "controllers",
    "LookaheadTaylorMPC": "controllers",
    "LoopStatus": "control_loop",
    "Metrics": "metrics",
    "MidSample": "controllers",
    "NMPC": "controllers",
    "PathReference": "paths",
    "PlantMismatch": "simulation",
    "Reference": "protocols",
    "ReferencePoint": "protocols",
    "ReferenceSample": "protocols",
    "ReferenceTrajectory": "references",
    "SampledTaylorMPC": "controllers",
    "SimulationError": "simulation",
    "SimulationResult": "simulation",
    "Status": "simulation",
    "TSFMPC": "controllers",
    "TURTLEBOT3_BURGER": "simulation",
    "TaylorMPC": "controllers",
    "circle": "references",
    "control_energy": "metrics",
    "error_dynamics": "models",
    "feasible_path": "paths",
    "figure_eight": "references",
    "from_curve": "references",
    "from_timed_points": "references",
    "from_waypoints": "references",
    "iae": "metrics",
    "ise": "metrics",
    "limacon": "references",
    "line": "references",
    "lqr_gain": "controllers",
    "max_stable_period": "controllers.taylor",
    "max_stable_ratio": "controllers",
    "rk4_step": "simulation",
    "rmse": "metrics",
    "simulate": "simulation",
    "spin": "references",
    "summarize": "metrics",
    "time_to_tube": "metrics",
    "tracking_error": "models",
    "tsmpc_input": "controllers",
    "tsmpc_outputs": "controllers",
    "unicycle": "models",
    "unicycle_from_wheel_speeds": "models",
    "wheel_speeds_from_unicycle": "models",
    "wrap_angle": "angles",
}

__all__ = [
    "NMPC",
    "TSFMPC",
    "TURTLEBOT3_BURGER",
    "ActuatorLimits",
    "Capabilities",
    "Command",
    "ControlLoop",
    "Controller",
    "ControlsOne",
    "DeclaresCapabilities",
    "DeclaresStabilityBound",
    "EvaluatesOne",
    "Failure",
    "FuzzyCompensator",
    "Kanayama",
    "LQRTracker",
    "LookaheadTaylorMPC",
    "LoopStatus",
    "Metrics",
    "MidSample",
    "PathReference",
    "PlantMismatch",
    "Reference",
    "ReferencePoint",
    "ReferenceSample",
    "ReferenceTrajectory",
    "SampledTaylorMPC",
    "SimulationError",
    "SimulationResult",
    "Status",
    "TaylorMPC",
    "__version__",
    "circle",
    "control_energy",
    "error_dynamics",
    "feasible_path",
    "figure_eight",
    "from_curve",
    "from_timed_points",
    "from_waypoints",
    "iae",
    "ise",
    "limacon",
    "line",
    "lqr_gain",
    "max_stable_period",
    "max_stable_ratio",
    "rk4_step",
    "rmse",
    "simulate",
    "spin",
    "summarize",
    "time_to_tube",
    "tracking_error",
    "tsmpc_input",
    "tsmpc_outputs",
    "unicycle",
    "unicycle_from_wheel_speeds",
    "wheel_speeds_from_unicycle",
    "wrap_angle",
]


def __getattr__(name: str) -> object:
    """Import a public name's module (or a submodule) on first use."""
    home = _HOME.get(name)
    if home is not None:
        value = getattr(importlib.import_module(f".{home}", __name__), name)
    elif name in _submodules():
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'tsfmpc' has no attribute {name!r}")
    globals()[name] = value  # found once: later lookups skip this function
    return value


def __dir__() -> list[str]:
    """List the public names and submodules (for completion)."""
    return sorted({*globals(), *__all__, *_submodules()})


def _submodules() -> set[str]:
    import pkgutil

    return {
        m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")
    }
