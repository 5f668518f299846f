"""Deprecated: the paper's reproduction moved to :mod:`tsfmpc.paper`.

This module re-exports the same public objects (the names of ``__all__``
and the constants) for one release and warns on import.
"""

from __future__ import annotations

import warnings

from .paper import (
    BOUNDS,
    CONTROLLERS,
    DEFAULT_DT,
    DEFAULT_H,
    FAR_POSES,
    MANEUVERS,
    NEAR_POSES,
    NOISE_STD,
    PAPER_TABLE1,
    RMSE_DEFINITION,
    SEED,
    Maneuver,
    expected_files,
    reproduce,
)

__all__ = [
    "BOUNDS",
    "CONTROLLERS",
    "DEFAULT_DT",
    "DEFAULT_H",
    "FAR_POSES",
    "MANEUVERS",
    "NEAR_POSES",
    "NOISE_STD",
    "PAPER_TABLE1",
    "RMSE_DEFINITION",
    "SEED",
    "Maneuver",
    "expected_files",
    "reproduce",
]

warnings.warn(
    "tsfmpc.reproduce is deprecated; import from tsfmpc.paper",
    DeprecationWarning,
    stacklevel=2,
)
