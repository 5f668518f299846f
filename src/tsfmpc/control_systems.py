"""python-control systems: the plant, any controller, the loop, its linearization.

For control engineers who work in `python-control <https://python-control.org>`_
(the optional extra ``tsfmpc[control]``): the unicycle as a
:class:`control.NonlinearIOSystem`, any tsfmpc controller with its reference
as another (static: its output is the command for the measured pose), the
closed loop by :func:`control.interconnect`, and the closed-loop tracking-error
dynamics linearized about a reference point as a :class:`control.StateSpace`.

Signals are named ``x, y, theta`` (the pose, m, m, rad) and ``v, omega`` (the
command, m/s, rad/s), so the loop connects by name. A controller with a
period (``period=Ts``) is a discrete-time system of that period; its plant is
then the unicycle sampled exactly over each held sample (a circular arc), so
the discrete loop is the sampled loop that :func:`~tsfmpc.simulate` integrates.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._kernels import arc
from ._ops import SCALAR
from ._optional import import_optional
from ._typing import FloatArray
from .models import error_dynamics, unicycle
from .montecarlo import poses_from_errors
from .protocols import Controller, Reference, capabilities_of
from .simulation.plant import PlantMismatch

__all__ = [
    "closed_loop",
    "controller_system",
    "linearized_error_dynamics",
    "unicycle_system",
]

POSE_SIGNALS, INPUT_SIGNALS = ["x", "y", "theta"], ["v", "omega"]


def _control() -> Any:
    return import_optional("control", "control", "python-control systems")


def unicycle_system(
    plant: PlantMismatch | None = None,
    *,
    period: float | None = None,
    name: str = "unicycle",
) -> Any:
    """Return the unicycle (with its actuation) as a python-control system.

    Parameters
    ----------
    plant : PlantMismatch, optional
        The actuation of the simulated robot (default: ideal).
    period : float, optional
        None: continuous time, ``q' = (v cos theta, v sin theta, omega)``. A
        period ``Ts``: discrete time, the exact motion over ``Ts`` with the
        input held (an arc), to pair with a controller of that period.
    name : str, optional
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``v, omega``; states and outputs ``x, y, theta``.
    """
    control = _control()
    p = PlantMismatch() if plant is None else plant

    def applied(u: Any) -> tuple[float, float]:
        v, w = float(u[0]), float(u[1])
        return (
            float(p.k_v * v + p.v_per_omega * w),
            float(p.k_omega * w + p.omega_per_v * v),
        )

    if period is None:

        def update(t: float, q: FloatArray, u: FloatArray, params: Any) -> FloatArray:
            return unicycle(t, q, np.array(applied(u)))

        dt: Any = 0
    else:
        dt = float(period)

        def update(t: float, q: FloatArray, u: FloatArray, params: Any) -> FloatArray:
            v, w = applied(u)
            x, y, th = (float(c) for c in q)
            return np.array(arc(x, y, th, v, w, dt, SCALAR))

    return control.nlsys(
        update,
        lambda t, q, u, params: q,
        inputs=INPUT_SIGNALS,
        outputs=POSE_SIGNALS,
        states=POSE_SIGNALS,
        name=name,
        dt=dt,
    )


def controller_system(
    controller: Controller, reference: Reference, *, name: str = "controller"
) -> Any:
    """Return a controller and its reference as a static python-control system.

    Its output at time ``t`` is ``controller(t, q, reference(t + lead))`` for
    the measured pose ``q`` (``lead``: the reference lead the controller
    declares). Discrete time of the controller's period, if it has one.

    Parameters
    ----------
    controller : Controller
        Any controller ``u = ctrl(t, q, ref)``.
    reference : Reference
        The reference it tracks.
    name : str, optional
        The system's name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``x, y, theta``; outputs ``v, omega``; no state.
    """
    control = _control()
    caps = capabilities_of(controller)
    lead = caps.reference_lead

    def output(t: float, state: Any, q: FloatArray, params: Any) -> FloatArray:
        return np.asarray(
            controller(t, np.asarray(q, dtype=np.float64), reference(t + lead))
        )

    return control.nlsys(
        None,
        output,
        inputs=POSE_SIGNALS,
        outputs=INPUT_SIGNALS,
        name=name,
        dt=0 if caps.period is None else caps.period,
    )


def closed_loop(
    controller: Controller,
    reference: Reference,
    plant: PlantMismatch | None = None,
    *,
    name: str = "loop",
) -> Any:
    """Return the closed loop of :func:`unicycle_system` and :func:`controller_system`.

    Parameters
    ----------
    controller : Controller
        Any controller; one with a period makes the loop discrete-time.
    reference : Reference
        The reference it tracks.
    plant : PlantMismatch, optional
        The robot's actuation.
    name : str, optional
        The system's name.

    Returns
    -------
    control.InterconnectedSystem
        No inputs; states ``x, y, theta`` of the robot; outputs
        ``x, y, theta, v, omega``. Simulate it with
        ``control.input_output_response(loop, T, initial_state=q0)``.

    Examples
    --------
    >>> import control, numpy as np, tsfmpc
    >>> loop = closed_loop(tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle())
    >>> response = control.input_output_response(
    ...     loop, np.linspace(0, 1, 11), initial_state=[1.0, 0.1, 1.6])
    >>> response.outputs.shape
    (5, 11)
    """
    control = _control()
    period = capabilities_of(controller).period
    return control.interconnect(
        [
            unicycle_system(plant, period=period),
            controller_system(controller, reference),
        ],
        inplist=[],
        outlist=[*POSE_SIGNALS, *INPUT_SIGNALS],
        outputs=[*POSE_SIGNALS, *INPUT_SIGNALS],
        name=name,
    )


def linearized_error_dynamics(
    controller: Controller,
    reference: Reference,
    t: float,
    *,
    step: float = 1e-4,
) -> Any:
    """Return the closed-loop tracking-error dynamics linearized at a reference point.

    The reference is frozen at time `t` (its pose, ``v_r``, ``omega_r``); the
    system is ``e' = f(e, u(e) + d)`` linearized about ``e = 0``, ``d = 0``,
    with ``d`` an additive disturbance of the command. The Jacobians are
    central differences at `step` and `step` / 2, Richardson-extrapolated
    (truncation ``O(step^4)``, round-off ``O(eps / step)``: about 1e-12 at the
    default for unit-scale errors).

    Parameters
    ----------
    controller : Controller
        A controller without a period (a continuous-time law).
    reference : Reference
        The reference.
    t : float
        The reference time of the operating point, s.
    step : float, optional
        Finite-difference step.

    Returns
    -------
    control.StateSpace
        States and outputs ``e_x, e_y, e_theta``; inputs ``d_v, d_omega``.
        For the Taylor-series law its poles are ``-1/h`` (twice) and
        ``-|omega_r|`` where ``omega_r != 0`` (docs/theory.md, section 5).

    Raises
    ------
    ValueError
        For a controller with a period (linearize its discrete loop instead).
    """
    control = _control()
    if capabilities_of(controller).period is not None:
        raise ValueError(
            "`controller` has a period: its loop is discrete-time; linearize "
            "closed_loop(...) with control.linearize instead"
        )
    ref = reference(float(t))
    zero = np.zeros(3)

    def with_disturbance(e: FloatArray, d: FloatArray) -> FloatArray:
        q = poses_from_errors(ref.q, e)
        u = np.asarray(controller(float(ref.t), q, ref), dtype=np.float64) + d
        return error_dynamics(e, u, ref.v, ref.omega)

    def jacobian(f: Any, n: int) -> FloatArray:
        # central differences at step and step/2, Richardson-extrapolated
        columns = []
        for k in range(n):
            d = np.zeros(n)
            d[k] = step
            wide = (f(d) - f(-d)) / (2 * step)
            narrow = (f(0.5 * d) - f(-0.5 * d)) / step
            columns.append((4.0 * narrow - wide) / 3.0)
        return np.stack(columns, -1)

    a = jacobian(lambda de: with_disturbance(de, np.zeros(2)), 3)
    b = jacobian(lambda dd: with_disturbance(zero, dd), 2)
    return control.ss(
        a,
        b,
        np.eye(3),
        np.zeros((3, 2)),
        inputs=["d_v", "d_omega"],
        outputs=["e_x", "e_y", "e_theta"],
        states=["e_x", "e_y", "e_theta"],
        name="error_dynamics",
    )
