"""The controllers, all on the contract ``u = ctrl(t, q, ref)``.

* :mod:`~tsfmpc.controllers.taylor`: the paper's Taylor-series law;
* :mod:`~tsfmpc.controllers.tsfmpc`: the law with the fuzzy compensator;
* :mod:`~tsfmpc.controllers.lookahead`: the same design on a point ahead of
  the axle (converges on straight lines; its sampled heading bound and the
  speed schedule of the look-ahead distance);
* :mod:`~tsfmpc.controllers.baselines`: Kanayama (1990) and a scheduled LQR;
* :mod:`~tsfmpc.controllers.pure_pursuit` and :mod:`~tsfmpc.controllers.mppi`:
  Nav2's Regulated Pure Pursuit and MPPI path followers;
* :mod:`~tsfmpc.controllers.nmpc`: a numerical NMPC (CasADi + IPOPT, an
  optional extra imported when one is built);
* :mod:`~tsfmpc.controllers.midsample`: the mid-sample correction behind every
  ``period=`` option, and :class:`MidSample` for a controller of one's own;
* :mod:`~tsfmpc.controllers.stability`: the sampled law's stability bound;
* :mod:`~tsfmpc.controllers.base`: the base class the built-ins share.
"""

from .base import KernelController
from .baselines import Kanayama, LQRTracker, lqr_cost_to_go, lqr_gain
from .lookahead import LookaheadTaylorMPC, lookahead_time, max_heading_ratio
from .midsample import MidSample, midsample
from .mppi import MPPI
from .nmpc import NMPC, SolveLog, SolveRecord
from .pure_pursuit import RegulatedPurePursuit
from .stability import max_stable_ratio
from .taylor import SampledTaylorMPC, TaylorMPC, tsmpc_input, tsmpc_outputs
from .tsfmpc import LOOKAHEAD_COMPENSATOR, TSFMPC, FuzzyCompensator, output_rule_base

__all__ = [
    "LOOKAHEAD_COMPENSATOR",
    "MPPI",
    "NMPC",
    "TSFMPC",
    "FuzzyCompensator",
    "Kanayama",
    "KernelController",
    "LQRTracker",
    "LookaheadTaylorMPC",
    "MidSample",
    "RegulatedPurePursuit",
    "SampledTaylorMPC",
    "SolveLog",
    "SolveRecord",
    "TaylorMPC",
    "lookahead_time",
    "lqr_cost_to_go",
    "lqr_gain",
    "max_heading_ratio",
    "max_stable_ratio",
    "midsample",
    "output_rule_base",
    "tsmpc_input",
    "tsmpc_outputs",
]
