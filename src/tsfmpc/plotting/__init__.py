"""Figures and animations (``tsfmpc.plotting``, imported on first use).

:mod:`tsfmpc.plotting.results` draws simulation results and
:mod:`tsfmpc.plotting.animation` animates them (their functions are
re-exported here), :mod:`tsfmpc.plotting.studies` the figures of the
robustness studies and :mod:`tsfmpc.plotting.paper` those of the paper's
reproduction. No function calls ``plt.show()`` or chooses a backend.
"""

from __future__ import annotations

from .animation import animate
from .results import REFERENCE_STYLE as REFERENCE_STYLE
from .results import ROBOT_STYLE as ROBOT_STYLE
from .results import (
    plot_compensator_activity,
    plot_errors,
    plot_inputs,
    plot_path,
    plot_positions,
)

__all__ = [
    "animate",
    "plot_compensator_activity",
    "plot_errors",
    "plot_inputs",
    "plot_path",
    "plot_positions",
]
