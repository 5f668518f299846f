"""Deprecated path of :mod:`tsfmpc.controllers.lookahead`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.controllers.lookahead", globals())
