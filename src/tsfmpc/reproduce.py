"""Deprecated path of :mod:`tsfmpc.paper`, kept for one release."""

from ._deprecated import moved

CONSTANTS = "DEFAULT_DT DEFAULT_H FAR_POSES NEAR_POSES NOISE_STD PAPER_TABLE1 SEED"
CONSTANTS += " RMSE_DEFINITION"
moved(__name__, "tsfmpc.paper", globals(), tuple(CONSTANTS.split()))
