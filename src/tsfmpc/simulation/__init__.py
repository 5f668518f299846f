"""Closed-loop simulation: the run, its result, the plant, limits, diagnostics.

* :mod:`~tsfmpc.simulation.run`: :func:`simulate` and its loop;
* :mod:`~tsfmpc.simulation.settings`: the arguments, validated once;
* :mod:`~tsfmpc.simulation.result`: :class:`SimulationResult` (per robot),
  its status, failures and persistence;
* :mod:`~tsfmpc.simulation.plant`: the plant protocol (:class:`Plant`,
  :class:`PlantRun`, :class:`PlantState`), the default :class:`KinematicPlant`
  with its :class:`PlantMismatch`, and the held-input RK4 step;
* :mod:`~tsfmpc.simulation.limits`: :class:`ActuatorLimits`;
* :mod:`~tsfmpc.simulation.diagnostics`: the warnings and their thresholds.
"""

from .limits import TURTLEBOT3_BURGER, ActuatorLimits
from .plant import (
    KinematicPlant,
    Plant,
    PlantMismatch,
    PlantRun,
    PlantState,
    rk4_step,
)
from .result import Failure, SimulationError, SimulationResult, Status
from .run import simulate

__all__ = [
    "TURTLEBOT3_BURGER",
    "ActuatorLimits",
    "Failure",
    "KinematicPlant",
    "Plant",
    "PlantMismatch",
    "PlantRun",
    "PlantState",
    "SimulationError",
    "SimulationResult",
    "Status",
    "rk4_step",
    "simulate",
]
