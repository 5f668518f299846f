"""Deprecated path of :mod:`tsfmpc.references`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.references", globals(), ("MIN_SPEED",))
