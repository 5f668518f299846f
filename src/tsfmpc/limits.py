"""Deprecated path of :mod:`tsfmpc.simulation.limits`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.simulation.limits", globals())
