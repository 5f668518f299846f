"""tsfmpc: Taylor-series fuzzy model predictive control for wheeled robots.

A closed-form, microsecond implementation of the Taylor-series predictive
tracking law of Yang et al. (2022) and its fuzzy compensator (TS-FMPC), with
the unicycle model, reference trajectories, baseline controllers, an RK4
closed-loop simulator with zero-order hold, and metrics. Plotting lives in
:mod:`tsfmpc.plotting`, the fuzzy engine in :mod:`tsfmpc.fuzzy` (imported
explicitly).
"""

from __future__ import annotations

__version__ = "0.1.0"

from ._typing import Controller, Reference
from .angles import wrap_angle
from .baselines import Kanayama, LQRTracker, lqr_gain
from .compensator import TSFMPC, FuzzyCompensator
from .limits import TURTLEBOT3_BURGER, ActuatorLimits
from .lookahead import LookaheadTaylorMPC
from .metrics import Metrics, control_energy, iae, ise, rmse, summarize, time_to_tube
from .models import (
    error_dynamics,
    tracking_error,
    unicycle,
    unicycle_from_wheel_speeds,
    wheel_speeds_from_unicycle,
)
from .sampled import SampledTaylorMPC, max_stable_period
from .simulate import PlantMismatch, SimulationResult, Status, rk4_step, simulate
from .trajectories import (
    ReferenceSample,
    ReferenceTrajectory,
    circle,
    figure_eight,
    from_curve,
    from_waypoints,
    limacon,
    line,
    spin,
)
from .tsmpc import TaylorMPC, tsmpc_input, tsmpc_outputs

__all__ = [
    "TSFMPC",
    "TURTLEBOT3_BURGER",
    "ActuatorLimits",
    "Controller",
    "FuzzyCompensator",
    "Kanayama",
    "LQRTracker",
    "LookaheadTaylorMPC",
    "Metrics",
    "PlantMismatch",
    "Reference",
    "ReferenceSample",
    "ReferenceTrajectory",
    "SampledTaylorMPC",
    "SimulationResult",
    "Status",
    "TaylorMPC",
    "__version__",
    "circle",
    "control_energy",
    "error_dynamics",
    "figure_eight",
    "from_curve",
    "from_waypoints",
    "iae",
    "ise",
    "limacon",
    "line",
    "lqr_gain",
    "max_stable_period",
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
