"""Deprecated path of :mod:`tsfmpc.montecarlo`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.montecarlo", globals())
