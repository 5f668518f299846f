"""Deprecated path of :mod:`tsfmpc.controllers.baselines`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.controllers.baselines", globals())
