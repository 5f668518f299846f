"""Deprecated path of :mod:`tsfmpc.controllers.tsfmpc`, kept for one release."""

from ._deprecated import moved

moved(__name__, "tsfmpc.controllers.tsfmpc", globals(), ("LABELS",))
