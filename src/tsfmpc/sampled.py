"""Deprecated path of :mod:`tsfmpc.controllers.taylor`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.controllers.taylor", globals())
