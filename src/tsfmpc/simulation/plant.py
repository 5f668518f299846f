"""The simulated robot: the plant protocol and the kinematic plant.

A **plant** is what :func:`~tsfmpc.simulate` drives: a batch of N robots that
starts from poses ``q0 (N, 3)`` and advances under commands ``u (N, 2)`` held
over whole steps of the simulator's ``dt``. It is two small objects
(:class:`Plant`, :class:`PlantRun`): the plant is the configuration and may be
shared, :meth:`Plant.start` makes one run's state, so that runs (a
Monte Carlo chunk, a worker thread) never share state. After each advance the
run reports a :class:`PlantState`: the true pose, optionally the wheel
odometry, and per robot either nothing (running) or a named failure (tipped
over, left the floor...), which ``simulate`` records as that robot's failure
instead of raising.

:class:`KinematicPlant` is the default: the unicycle with a linear actuation
mismatch (:class:`PlantMismatch`), integrated by RK4 with the command held, in
closed form. A physics engine's plant implements the same two methods (the
simulator imports none).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .._ops import ARRAY, SCALAR, Ops
from .._typing import FloatArray
from .._validation import (
    as_finite_array,
    check_finite_float,
    check_positive,
    finite_output,
)

__all__ = [
    "Dynamics",
    "KinematicPlant",
    "KinematicRun",
    "Plant",
    "PlantMismatch",
    "PlantRun",
    "PlantState",
    "rk4_step",
    "unicycle_rk4",
]

Dynamics = Callable[[float, FloatArray, FloatArray], FloatArray]


class PlantState(NamedTuple):
    """What a plant reports after starting or advancing.

    Attributes
    ----------
    q : ndarray, shape (N, 3)
        True pose ``(x, y, theta)`` of every robot, m, m, rad.
    odometry : ndarray, shape (N, 3), or None
        The pose the robots' wheel odometry reports (None: the plant has no
        odometry; ``simulate(feedback="odometry")`` then refuses it).
    status : sequence of (str or None), length N, or None
        Per robot: None while it runs, else the name of its failure ("tipped
        over"); a robot keeps failing once failed. None for the whole
        sequence: every robot runs.
    """

    q: FloatArray
    odometry: FloatArray | None = None
    status: Sequence[str | None] | None = None


@runtime_checkable
class PlantRun(Protocol):
    """One run of a plant: the state of N robots, advanced in place."""

    def advance(self, u: FloatArray, steps: int, /) -> PlantState:
        """Hold the commands `u` (N, 2) over `steps` steps of ``dt``; report.

        Advancing ``a`` steps then ``b`` under the same command must equal
        advancing ``a + b`` (the simulator splits a held command where it
        records).
        """
        ...


@runtime_checkable
class Plant(Protocol):
    """A plant :func:`~tsfmpc.simulate` can drive (see :mod:`.plant`)."""

    def start(self, q0: FloatArray, dt: float, /) -> tuple[PlantRun, PlantState]:
        """Start N robots at `q0` (N, 3) on a grid of `dt` s; return the run.

        The state returned is the one at ``t = 0`` (its ``q`` is `q0`).
        """
        ...


@dataclass(frozen=True)
class PlantMismatch:
    """How the simulated robot's actuation differs from the controller's model.

    The plant applies ``v_act = k_v v + v_per_omega omega`` and ``omega_act =
    k_omega omega + omega_per_v v`` for a commanded ``(v, omega)``: a linear map,
    which is exactly what wrong wheel radii and track width give (see
    :meth:`from_wheels`). With equal wheels of radius ``r`` (nominal ``r_hat``)
    and track ``l`` (nominal ``l_hat``): ``k_v = r / r_hat``, ``k_omega = (r /
    r_hat)(l_hat / l)`` and no cross terms.

    Each gain may also be an array of shape ``(N,)``: one plant per robot of a
    batch, so that a sweep over mismatch is one batched simulation.

    Parameters
    ----------
    k_v : float or ndarray, optional
        Speed gain, positive or negative (a negative gain is a wiring fault; the
        run then diverges and says so).
    k_omega : float, optional
        Turn-rate gain.
    omega_per_v : float, optional
        Turn rate per unit speed (rad/m): a yaw bias from unequal wheel radii.
    v_per_omega : float, optional
        Speed per unit turn rate (m/rad), likewise.
    """

    k_v: float | FloatArray = 1.0
    k_omega: float | FloatArray = 1.0
    omega_per_v: float | FloatArray = 0.0
    v_per_omega: float | FloatArray = 0.0

    def __post_init__(self) -> None:
        for name in ("k_v", "k_omega", "omega_per_v", "v_per_omega"):
            value = getattr(self, name)
            if np.ndim(value) == 0:
                object.__setattr__(self, name, check_finite_float(value, name))
            else:  # one value per robot of a batch (shape (N,))
                arr = as_finite_array(value, name)
                if arr.ndim != 1:
                    raise ValueError(
                        f"`{name}` must be a float or a 1-d array (one per robot), "
                        f"got shape {arr.shape}"
                    )
                object.__setattr__(self, name, arr)

    @classmethod
    def from_wheels(
        cls,
        radius_left: float,
        radius_right: float,
        track: float,
        *,
        nominal_radius: float,
        nominal_track: float,
    ) -> PlantMismatch:
        """Return the mismatch of a differential drive with these true wheels.

        The controller turns ``(v, omega)`` into wheel speeds with the nominal
        radius and track; the robot's wheels of radii ``radius_left`` and
        ``radius_right`` at distance ``track`` then give (``docs/robustness.md``)::

            v_act = (r_R + r_L) / (2 r_hat) v + (r_R - r_L) l_hat / (4 r_hat) w
            w_act = (r_R - r_L) / (r_hat l) v + (r_R + r_L) l_hat / (2 r_hat l) w

        Parameters
        ----------
        radius_left, radius_right : float
            True wheel radii in m, positive.
        track : float
            True distance between the wheels in m, positive.
        nominal_radius : float
            The radius the controller assumes, m.
        nominal_track : float
            The track the controller assumes, m.

        Returns
        -------
        PlantMismatch
            The equivalent linear actuation map.
        """
        r_l = check_positive(radius_left, "radius_left")
        r_r = check_positive(radius_right, "radius_right")
        l_true = check_positive(track, "track")
        r_hat = check_positive(nominal_radius, "nominal_radius")
        l_hat = check_positive(nominal_track, "nominal_track")
        return cls(
            k_v=(r_r + r_l) / (2.0 * r_hat),
            k_omega=(r_r + r_l) * l_hat / (2.0 * r_hat * l_true),
            omega_per_v=(r_r - r_l) / (r_hat * l_true),
            v_per_omega=(r_r - r_l) * l_hat / (4.0 * r_hat),
        )


@finite_output
def rk4_step(
    f: Dynamics, t: float, q: FloatArray, u: FloatArray, dt: float
) -> FloatArray:
    """Advance ``q' = f(t, q, u)`` by one classical Runge-Kutta step, `u` held.

    Parameters
    ----------
    f : callable
        ``f(t, q, u) -> q'`` with the shapes of `q`.
    t : float
        Time at the start of the step in s.
    q : ndarray, shape (..., n)
        State at `t`.
    u : ndarray, shape (..., m)
        Input, constant over the step (zero-order hold).
    dt : float
        Step in s.

    Returns
    -------
    ndarray, shape (..., n)
        State at ``t + dt``; the local error is ``O(dt^5)``.

    Raises
    ------
    ValueError
        If `dt` is not finite, or the step overflows floating point.

    Examples
    --------
    >>> from tsfmpc import unicycle
    >>> rk4_step(unicycle, 0.0, np.zeros(3), np.array([1.0, 0.0]), 0.5)
    array([0.5, 0. , 0. ])
    """
    if not callable(f):
        raise TypeError(f"`f` must be callable as f(t, q, u), got {f!r}")
    dt = check_finite_float(dt, "dt")
    k1 = f(t, q, u)
    k2 = f(t + 0.5 * dt, q + 0.5 * dt * k1, u)
    k3 = f(t + 0.5 * dt, q + 0.5 * dt * k2, u)
    k4 = f(t + dt, q + dt * k3, u)
    return np.asarray(q + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def unicycle_rk4(
    x: Any,
    y: Any,
    th: Any,
    cos_th: Any,
    sin_th: Any,
    v: Any,
    w: Any,
    dt: float,
    ops: Ops,
) -> tuple[Any, Any, Any, Any, Any]:
    """One RK4 step of the unicycle with held ``(v, w)``, in closed form.

    The heading rate is constant, so the stages are at ``th``, ``th + w dt/2``
    (twice) and ``th + w dt``, and RK4 gives
    ``x + dt v (cos th0 + 4 cos th_mid + cos th1) / 6`` (same for y with sin).
    ``cos_th, sin_th`` are those of `th`; the ones of the new heading are
    returned so that the next step reuses them (4 trigonometric calls a step).
    """
    th_mid, th_end = th + 0.5 * dt * w, th + dt * w
    cos_end, sin_end = ops.cos(th_end), ops.sin(th_end)
    g = dt * v / 6.0
    x = x + g * (cos_th + 4.0 * ops.cos(th_mid) + cos_end)
    y = y + g * (sin_th + 4.0 * ops.sin(th_mid) + sin_end)
    return x, y, th_end, cos_end, sin_end


def unicycle_rk4_arrays(
    x: FloatArray,
    y: FloatArray,
    th: FloatArray,
    cos_th: FloatArray,
    sin_th: FloatArray,
    v: Any,
    w: Any,
    dt: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`unicycle_rk4` on ``(N,)`` arrays in fewer new arrays (a batch's step).

    The same operations on the same operands (a product or a sum with its
    operands swapped is the same float), written into a few buffers instead
    of a new array each: the same floats, bit for bit (tested). `v`, `w` are
    ``(N,)`` arrays or numbers (the command before the first). The inputs
    are not changed.
    """
    th_mid = np.multiply(w, 0.5 * dt)
    th_mid += th
    th_end = np.multiply(w, dt)
    th_end += th
    cos_end, sin_end = np.cos(th_end), np.sin(th_end)
    g = np.multiply(v, dt)
    g /= 6.0
    x_new = np.cos(th_mid)
    x_new *= 4.0
    x_new += cos_th
    x_new += cos_end
    x_new *= g
    x_new += x
    y_new = np.sin(th_mid, out=th_mid)
    y_new *= 4.0
    y_new += sin_th
    y_new += sin_end
    y_new *= g
    y_new += y
    return x_new, y_new, th_end, cos_end, sin_end


@dataclass(frozen=True)
class KinematicPlant:
    """The unicycle with a linear actuation mismatch: the default plant.

    Each robot's pose follows ``x' = v_act cos theta``, ``y' = v_act sin
    theta``, ``theta' = omega_act`` with ``(v_act, omega_act)`` the command
    through `mismatch`, integrated by RK4 with the command held over each step
    of ``dt`` (in closed form, :func:`unicycle_rk4`).

    Parameters
    ----------
    mismatch : PlantMismatch, optional
        The actuation mismatch (default: none, the ideal model).
    odometry : bool, optional
        Also report wheel odometry: the nominal unicycle integrated (the same
        RK4) under the commanded input, from the same start. With a mismatch
        it drifts from the true pose as a real robot's encoders do when the
        wheels are not what the controller assumes; without one it equals
        the true pose.
    """

    mismatch: PlantMismatch = field(default_factory=lambda: PlantMismatch())
    odometry: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.mismatch, PlantMismatch):
            raise TypeError(
                f"`mismatch` must be a PlantMismatch, got {self.mismatch!r}"
            )
        if not isinstance(self.odometry, bool):
            raise TypeError(f"`odometry` must be a bool, got {self.odometry!r}")

    def start(self, q0: npt.ArrayLike, dt: float, /) -> tuple[KinematicRun, PlantState]:
        """Start robots at `q0` ``(N, 3)`` (or one robot, ``(3,)``); see `Plant`.

        Parameters
        ----------
        q0 : array_like, shape (N, 3) or (3,)
            Initial poses, m, m, rad (finite: validated by the caller).
        dt : float
            The RK4 step in s.

        Returns
        -------
        tuple of KinematicRun and PlantState
            The run and its state at ``t = 0``.
        """
        run = KinematicRun(self, np.asarray(q0, dtype=np.float64), float(dt))
        return run, run.state()


class KinematicRun:
    """A run of :class:`KinematicPlant`, on components.

    Besides the :class:`PlantRun` method (arrays), it offers the simulator's
    hot path on components: floats for one robot (``q0 (3,)``), ``(N,)``
    arrays for a batch, which the simulator's loop reads and writes directly
    (``x, y, th``; :meth:`command`, :meth:`step`, :meth:`park`).
    """

    def __init__(self, plant: KinematicPlant, q0: FloatArray, dt: float) -> None:
        self.single = q0.ndim == 1
        self.ops: Ops = SCALAR if self.single else ARRAY
        self.dt = dt
        self.mismatch = plant.mismatch
        self.x, self.y, self.th = self._components(q0)
        self.cos, self.sin = self.ops.cos(self.th), self.ops.sin(self.th)
        self.v: Any = 0.0  # the applied input (through the mismatch)
        self.w: Any = 0.0
        self.with_odometry = plant.odometry
        if plant.odometry:
            self.odo = [*self._components(q0), self.cos, self.sin]
            self.odo_u: tuple[Any, Any] = (0.0, 0.0)

    def _components(self, q: FloatArray) -> list[Any]:
        if self.single:
            return list(q.tolist())
        return [q[:, i].copy() for i in range(3)]

    def command(self, v: Any, w: Any) -> None:
        """Hold the commanded ``(v, omega)`` (components) from now on."""
        p = self.mismatch
        self.v = p.k_v * v + p.v_per_omega * w
        self.w = p.k_omega * w + p.omega_per_v * v
        if self.with_odometry:
            self.odo_u = (v, w)

    def step(self) -> None:
        """Advance one RK4 step of ``dt`` under the held command."""
        self.x, self.y, self.th, self.cos, self.sin = self._rk4(
            self.x, self.y, self.th, self.cos, self.sin, self.v, self.w
        )
        if self.with_odometry:
            x, y, th, c, s = self.odo
            self.odo = list(self._rk4(x, y, th, c, s, *self.odo_u))

    def _rk4(
        self, x: Any, y: Any, th: Any, c: Any, s: Any, v: Any, w: Any
    ) -> tuple[Any, Any, Any, Any, Any]:
        """One step: floats for one robot, a batch's arrays in buffers."""
        if self.single:
            return unicycle_rk4(x, y, th, c, s, v, w, self.dt, self.ops)
        return unicycle_rk4_arrays(x, y, th, c, s, v, w, self.dt)

    def park(self, robots: Any, x: float, y: float, th: float) -> None:
        """Put the stopped `robots` (a mask) at a finite pose, at rest."""
        self.x[robots], self.y[robots], self.th[robots] = x, y, th
        self.cos, self.sin = np.cos(self.th), np.sin(self.th)

    def odometry_components(self) -> tuple[Any, Any, Any] | None:
        """Return the odometry's ``(x, y, theta)``, or None without odometry."""
        if not self.with_odometry:
            return None
        x, y, th = self.odo[:3]
        return x, y, th

    def state(self) -> PlantState:
        """Return the current state as arrays (``(N, 3)``, or ``(3,)`` alone)."""
        q = np.stack(np.broadcast_arrays(self.x, self.y, self.th), -1)
        odo = self.odometry_components()
        return PlantState(q, None if odo is None else np.stack(odo, -1))

    def advance(self, u: FloatArray, steps: int, /) -> PlantState:
        """Hold `u` (N, 2) over `steps` steps; see :class:`PlantRun`."""
        u = np.asarray(u, dtype=np.float64)
        if self.single:
            v, w = u.reshape(2).tolist()
            self.command(v, w)
        else:
            self.command(u[:, 0], u[:, 1])
        for _ in range(steps):
            self.step()
        return self.state()
