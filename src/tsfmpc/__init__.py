"""tsfmpc: Taylor-series fuzzy model predictive control for wheeled robots.

A closed-form, microsecond implementation of the Taylor-series predictive
tracking law of Yang et al. (2022) and its fuzzy compensator (TS-FMPC), with
the unicycle model, reference trajectories, baseline controllers, an RK4
closed-loop simulator with zero-order hold, and metrics. Plotting lives in
:mod:`tsfmpc.plotting`, the fuzzy engine in :mod:`tsfmpc.fuzzy` (imported
explicitly).
"""

from __future__ import annotations

from ._version import __version__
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
from .metrics import Metrics, control_energy, iae, ise, rmse, summarize, time_to_tube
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
    """Import ``tsfmpc.plotting`` on first use (it brings in matplotlib.pyplot)."""
    if name == "plotting":
        import importlib

        return importlib.import_module(".plotting", __name__)
    raise AttributeError(f"module 'tsfmpc' has no attribute {name!r}")
