"""Deprecated: the Monte Carlo engine moved to :mod:`tsfmpc.montecarlo`.

This module re-exports the same objects for one release and warns on import.
"""

from __future__ import annotations

import warnings

from .montecarlo import (
    StudyTable,
    monte_carlo,
    poses_from_errors,
    random_initial_errors,
    wilson_interval,
)

__all__ = [
    "StudyTable",
    "monte_carlo",
    "poses_from_errors",
    "random_initial_errors",
    "wilson_interval",
]

warnings.warn(
    "tsfmpc.study is deprecated; import from tsfmpc.montecarlo",
    DeprecationWarning,
    stacklevel=2,
)
