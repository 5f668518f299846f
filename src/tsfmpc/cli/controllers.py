"""The controllers the command line can build, by name: one registry.

``tsfmpc simulate --controller NAME`` and ``tsfmpc track --controller NAME``
both read :data:`CONTROLLERS` (as :func:`scipy.integrate.solve_ivp` reads its
``METHODS``): the names, what each is, its default prediction time and
whether ``--h`` applies. Adding a controller to the command line is one entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .common import UsageError

__all__ = ["CONTROLLERS", "DEFAULT_CONTROLLER", "ControllerChoice", "build", "describe"]


@dataclass(frozen=True)
class ControllerChoice:
    """One name of ``--controller``.

    Parameters
    ----------
    summary : str
        One line for the help.
    make : callable
        ``make(h, period)`` (a law with a prediction time `h` in s) or
        ``make(period)``: the controller, `period` the control period in s or
        None (evaluated at the sample's start).
    h : float or None, optional
        Default prediction time in s; None: the law has none and ``--h`` is
        refused.
    """

    summary: str
    make: Callable[..., Any]
    h: float | None = None


def _taylor(h: float, period: float | None) -> Any:
    from ..controllers import TaylorMPC

    return TaylorMPC(h=h, period=period)


def _tsfmpc(h: float, period: float | None) -> Any:
    from ..controllers import TSFMPC

    return TSFMPC(h=h, period=period)


def _lookahead(h: float, period: float | None) -> Any:
    from ..controllers import LookaheadTaylorMPC

    return LookaheadTaylorMPC(h=h, period=period)


def _tsfmpc_lookahead(h: float, period: float | None) -> Any:
    from ..controllers import TSFMPC

    return TSFMPC(h=h, lookahead=0.2, period=period)


def _kanayama(period: float | None) -> Any:
    from ..controllers import Kanayama

    return Kanayama(period=period)


def _lqr(period: float | None) -> Any:
    from ..controllers import LQRTracker

    return LQRTracker(period=period)


#: Name -> controller, in the order the help lists them. The default ``h`` of
#: the paper's law and its compensator is the paper's reproduction's (0.1 s,
#: ``tsfmpc reproduce``); the look-ahead law's is the one the robot examples
#: run it with at 50 Hz (0.2 s, examples/robot_loop.py and ros2_bag.py).
CONTROLLERS: dict[str, ControllerChoice] = {
    "tsmpc": ControllerChoice(
        "the paper's Taylor-series law (TaylorMPC)", _taylor, 0.1
    ),
    "tsfmpc": ControllerChoice("with the fuzzy compensator (TSFMPC)", _tsfmpc, 0.1),
    "lookahead": ControllerChoice(
        "the law on a point 0.2 m ahead (LookaheadTaylorMPC)", _lookahead, 0.2
    ),
    "tsfmpc-lookahead": ControllerChoice(
        "the compensator on a point 0.2 m ahead (TSFMPC(lookahead=0.2))",
        _tsfmpc_lookahead,
        0.2,
    ),
    "kanayama": ControllerChoice("Kanayama's law (a baseline)", _kanayama),
    "lqr": ControllerChoice("LQR on the linearized error (a baseline)", _lqr),
}


#: The default of ``--controller``: the controller that won ``tsfmpc study paths``
#: (lowest mean error in every nominal, mismatch and TurtleBot3-limits cell;
#: docs/studies/paths.md). Under cm-level pose noise ``lookahead`` (the same law
#: without the compensator) does better (docs/controllers.md).
DEFAULT_CONTROLLER = "tsfmpc-lookahead"


def build(name: str, h: float | None, period: float | None) -> Any:
    """Return the controller `name` with prediction time `h` (``--h``) or its default.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.
    h : float or None
        ``--h`` as given (None: not given).
    period : float or None
        The control period in s (None: evaluated at the sample's start).

    Returns
    -------
    Controller

    Raises
    ------
    UsageError
        `h` given to a controller without a prediction time.
    """
    choice = CONTROLLERS[name]
    if choice.h is None:
        if h is not None:
            raise UsageError(f"`--h` does not apply to the {name} controller")
        return choice.make(period)
    if h is None:
        h = choice.h
    return choice.make(h, period)


def describe() -> str:
    """Return the help's list of controllers with their default ``--h``."""
    lines = ["controllers (--controller):"]
    for name, choice in CONTROLLERS.items():
        h = "no --h" if choice.h is None else f"--h {choice.h:g} s"
        default = " (the default)" if name == DEFAULT_CONTROLLER else ""
        lines.append(f"  {name:16s} {choice.summary}; {h}{default}")
    return "\n".join(lines)
