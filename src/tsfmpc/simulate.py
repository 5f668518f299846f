"""RK4 closed-loop simulation with the control held over each sample.

The controller is evaluated only at sample instants ``t_k = k * control_period``
and its output is held (zero-order hold) over the RK4 steps of ``dt`` in
between, as on a real robot. Discontinuities of a law (the ``sgn(omega_ref)``
switch) therefore fall on sample boundaries and never inside an RK4 step, which
keeps the integrator's fourth order.
"""

from __future__ import annotations

import collections
import enum
import json
import math
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ops import ARRAY, SCALAR, Ops
from ._typing import Controller, FloatArray, Reference
from ._validation import (
    as_components,
    as_finite_array,
    check_finite_float,
    check_positive,
    check_positive_int,
)
from .limits import ActuatorLimits
from .models import POSE, tracking_error
from .trajectories import ReferenceSample

__all__ = [
    "PlantMismatch",
    "SimulationResult",
    "Status",
    "rk4_step",
    "simulate",
]

Dynamics = Callable[[float, FloatArray, FloatArray], FloatArray]

#: |e_y| (m) above which a straight reference segment counts as "lateral error
#: left uncontrolled" for controllers that declare that limitation, and the
#: time (s) such samples must add up to before `simulate` warns (isolated
#: zero crossings of omega_ref, as on the figure-eight, are not straights).
LATERAL_TOLERANCE = 1e-3
LATERAL_WARN_DURATION = 0.1


#: `simulate` warns when actuator limits changed more than this fraction of the
#: commands.
SATURATION_WARN = 0.25


class Status(str, enum.Enum):
    """How a simulation ended."""

    SUCCESS = "SUCCESS"
    DIVERGED = "DIVERGED"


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
        ``radius_right`` at distance ``track`` then give (RELIABILITY P1, P2)::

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


@dataclass(frozen=True)
class SimulationResult:
    """The record of a closed-loop run.

    ``...`` below is empty for one robot and ``(N,)`` for a batch.

    Attributes
    ----------
    t : ndarray, shape (n+1,)
        Recorded times in s.
    q : ndarray, shape (n+1, ..., 3)
        True robot pose.
    q_ref : ndarray, shape (n+1, 3)
        Reference pose.
    v_ref, omega_ref : ndarray, shape (n+1,)
        Reference speed and turn rate.
    e : ndarray, shape (n+1, ..., 3)
        True tracking error, Eq. (3), ``e_theta`` wrapped.
    u : ndarray, shape (n, ..., 2)
        Commanded input held over ``[t[k], t[k] + dt)`` (recorded at ``t[k]``).
    q_measured : ndarray, shape (n, ..., 3)
        The pose the controller last saw at ``t[k]`` (true pose plus noise).
    success : bool
        False when the run stopped early (``ignore_errors=True``).
    status : Status
        ``SUCCESS`` or ``DIVERGED``.
    message : str
        What happened, with the time of failure if any.
    metadata : dict
        Parameters, seed and library version (JSON-serializable).
    """

    t: FloatArray
    q: FloatArray
    q_ref: FloatArray
    v_ref: FloatArray
    omega_ref: FloatArray
    e: FloatArray
    u: FloatArray
    q_measured: FloatArray
    success: bool = True
    status: Status = Status.SUCCESS
    message: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    _ARRAYS = ("t", "q", "q_ref", "v_ref", "omega_ref", "e", "u", "q_measured")

    def save(self, path: str | Path) -> Path:
        """Save the arrays and the JSON metadata to an ``.npz`` file.

        Parameters
        ----------
        path : str or Path
            Target file; ``.npz`` is appended if missing.

        Returns
        -------
        Path
            The file written.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        info = {
            "success": self.success,
            "status": self.status.value,
            "message": self.message,
            "metadata": self.metadata,
        }
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        np.savez(path, info=np.array(json.dumps(info)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Load a result written by :meth:`save`.

        Parameters
        ----------
        path : str or Path
            The ``.npz`` file.

        Returns
        -------
        SimulationResult
            Equal, array for array, to the saved one.
        """
        with np.load(Path(path), allow_pickle=False) as data:
            info = json.loads(str(data["info"]))
            arrays = {name: data[name] for name in cls._ARRAYS}
        return cls(
            **arrays,
            success=info["success"],
            status=Status(info["status"]),
            message=info["message"],
            metadata=info["metadata"],
        )

    @property
    def saturated_fraction(self) -> float:
        """Fraction of (robot, control sample) commands an actuator limit changed."""
        return float(self.metadata.get("saturated_fraction", 0.0))

    @property
    def reference(self) -> ReferenceSample:
        """The recorded reference as one :class:`ReferenceSample` over time."""
        return ReferenceSample._unchecked(
            self.t, self.q_ref, self.v_ref, self.omega_ref
        )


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

    Examples
    --------
    >>> from tsfmpc import unicycle
    >>> rk4_step(unicycle, 0.0, np.zeros(3), np.array([1.0, 0.0]), 0.5)
    array([0.5, 0. , 0. ])
    """
    k1 = f(t, q, u)
    k2 = f(t + 0.5 * dt, q + 0.5 * dt * k1, u)
    k3 = f(t + 0.5 * dt, q + 0.5 * dt * k2, u)
    k4 = f(t + dt, q + dt * k3, u)
    return np.asarray(q + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def simulate(
    controller: Controller,
    reference: Reference,
    q0: npt.ArrayLike,
    *,
    t_final: float,
    dt: float,
    control_period: float | None = None,
    measurement_noise: npt.ArrayLike = 0.0,
    plant: PlantMismatch | None = None,
    measurement_delay: int = 0,
    limits: ActuatorLimits | None = None,
    rng: np.random.Generator | int | None = None,
    record_every: int = 1,
    divergence_bound: float = 1e3,
    ignore_errors: bool = False,
) -> SimulationResult:
    """Simulate a unicycle tracking `reference` under `controller`.

    The pose is integrated by RK4 with step `dt`; the controller is called as
    ``controller(t_k, q_measured, reference(t_k))`` every `control_period` and
    its output is held in between (zero-order hold). For the unicycle with a
    held input the RK4 stages have a closed form (the heading advances exactly),
    which the simulator uses; it equals :func:`rk4_step` on
    :func:`~tsfmpc.models.unicycle` to round-off (tested).

    Parameters
    ----------
    controller : callable
        ``controller(t, q, ref) -> u``; `q` is ``(3,)`` or ``(N, 3)``, `u` the
        matching ``(2,)`` or ``(N, 2)``. Any :class:`~tsfmpc.Controller`.
    reference : callable
        ``reference(t) -> ReferenceSample``, vectorized over `t`.
    q0 : array_like, shape (3,) or (N, 3)
        Initial pose of one robot, or of a batch of N robots.
    t_final : float
        Duration in s, positive and a multiple of `dt`.
    dt : float
        RK4 step in s, positive.
    control_period : float, optional
        Sample period of the controller in s, a multiple of `dt` (default `dt`).
    measurement_noise : float or array_like, shape (3,), optional
        Standard deviation (m, m, rad) of white Gaussian noise added to the pose
        the controller sees, drawn once per control sample. 0 disables it.
    plant : PlantMismatch, optional
        Actuation of the simulated robot (default: the ideal model).
    measurement_delay : int, optional
        The controller sees the (noisy) pose measured this many control
        samples earlier (the first measurement until there is one that old),
        with the reference of the current sample. A one-sample delay halves
        the heading loop's stable ``Ts/h`` (RELIABILITY T3).
    limits : ActuatorLimits, optional
        Bounds applied to every command before the plant; ``u`` records the
        limited command and ``saturated_fraction`` how often a bound acted
        (a ``UserWarning`` above 25 %). The first command is not rate-limited.
    rng : numpy.random.Generator or int, optional
        Source of the noise (a seed or a generator). Required when noise is on.
    record_every : int, optional
        Keep every k-th step only, so memory is what is kept (a multiple of the
        control period in steps is advised; ``t_final / dt`` must be divisible).
    divergence_bound : float, optional
        A position error above this many metres counts as divergence.
    ignore_errors : bool, optional
        On divergence return the record up to the failure with
        ``success=False`` instead of raising.

    Returns
    -------
    SimulationResult
        The record (true pose, reference, error, inputs, metadata).

    Raises
    ------
    ValueError
        For invalid arguments (each named in the message).
    RuntimeError
        If the state becomes non-finite or the error exceeds
        `divergence_bound` (unless `ignore_errors`).

    Warns
    -----
    UserWarning
        When the controller declares ``controls_lateral_on_straights = False``
        (the paper's law) and the reference is straight (``omega_ref = 0``) while
        ``|e_y| > 1 mm`` for more than 0.1 s in total: that lateral error is not
        being removed.
    """
    if not callable(controller):
        raise TypeError(
            "`controller` must be callable as controller(t, q, ref), "
            f"got {controller!r}"
        )
    if not callable(reference):
        raise TypeError(
            f"`reference` must be callable as reference(t), got {reference!r}"
        )
    q0 = as_components(q0, "q0", 3, POSE)
    if q0.ndim > 2:
        raise ValueError(f"`q0` must have shape (3,) or (N, 3), got {q0.shape}")
    dt = check_positive(dt, "dt")
    t_final = check_positive(t_final, "t_final")
    n_steps = _steps(t_final, dt, "t_final")
    period = (
        dt
        if control_period is None
        else check_positive(control_period, "control_period")
    )
    hold = _steps(period, dt, "control_period")
    if hold > n_steps:
        raise ValueError(
            f"`control_period` must be <= t_final = {t_final:g} s, got {period:g}"
        )
    every = check_positive_int(record_every, "record_every")
    if n_steps % every:
        raise ValueError(
            f"`record_every` must divide the number of steps {n_steps}, got {every}"
        )
    sigma = as_finite_array(measurement_noise, "measurement_noise")
    if sigma.shape not in ((), (3,)) or np.any(sigma < 0):
        raise ValueError(
            "`measurement_noise` must be a standard deviation >= 0, a scalar or "
            f"shape (3,), got {sigma.tolist()}"
        )
    if plant is None:
        plant = PlantMismatch()
    elif not isinstance(plant, PlantMismatch):
        raise TypeError(f"`plant` must be a PlantMismatch, got {plant!r}")
    for name, gain in asdict(plant).items():
        if np.ndim(gain) and (q0.ndim != 2 or np.shape(gain) != q0.shape[:1]):
            raise ValueError(
                f"`plant.{name}` has shape {np.shape(gain)}: per-robot gains need a "
                f"batch q0 of {np.shape(gain)[0]} robots, got q0 of shape {q0.shape}"
            )
    bound = check_positive(divergence_bound, "divergence_bound")
    if limits is not None and not isinstance(limits, ActuatorLimits):
        raise TypeError(f"`limits` must be an ActuatorLimits, got {limits!r}")
    delay = (
        int(measurement_delay)
        if isinstance(measurement_delay, (int, np.integer))
        else -1
    )
    if isinstance(measurement_delay, bool) or delay < 0:
        raise ValueError(
            "`measurement_delay` must be an int >= 0 (samples), "
            f"got {measurement_delay!r}"
        )
    noisy = bool(np.any(sigma > 0))
    if noisy and rng is None:
        raise ValueError("`rng` must be given (a seed or Generator) when noise is on")
    seed = rng if isinstance(rng, (int, np.integer)) else None
    generator = np.random.default_rng(rng) if noisy else None

    t_grid: FloatArray = np.arange(n_steps + 1, dtype=np.float64) * dt
    ref = reference(t_grid)
    if not isinstance(ref, ReferenceSample) or ref.q.shape != (n_steps + 1, 3):
        raise ValueError(
            "`reference(t)` must return a ReferenceSample with q of shape "
            f"{(n_steps + 1, 3)} for t of shape {t_grid.shape}"
        )
    ref_seen = _reference_for(controller, reference, ref, t_grid)
    _warn_sampling_bound(controller, ref, period)
    run = _Run(
        controller,
        ref,
        ref_seen,
        q0,
        n_steps,
        hold,
        every,
        dt,
        plant,
        np.broadcast_to(sigma, (3,)),
        generator,
        bound,
        delay,
        limits,
    )
    n_done, failure = run.loop()
    if failure and not ignore_errors:
        raise RuntimeError(failure)

    rows = slice(0, n_done // every + 1)
    t_rec = t_grid[::every][rows]
    q_ref = ref.q[::every][rows]
    metadata = {
        "version": _version(),
        "controller": _describe(controller),
        "reference": _describe(reference),
        "q0": q0.tolist(),
        "t_final": t_final,
        "dt": dt,
        "control_period": period,
        "measurement_noise": sigma.tolist(),
        "plant": {k: np.asarray(v).tolist() for k, v in asdict(plant).items()},
        "measurement_delay": delay,
        "limits": None if limits is None else asdict(limits),
        "saturated_fraction": run.saturated / max(run.commands, 1),
        "seed": None if seed is None else int(seed),
        "record_every": every,
        "divergence_bound": bound,
    }
    q_rec = run.q[rows]
    e = tracking_error(q_rec, q_ref[:, None, :] if q0.ndim == 2 else q_ref)
    result = SimulationResult(
        t=t_rec,
        q=q_rec,
        q_ref=q_ref,
        v_ref=ref.v[::every][rows],
        omega_ref=ref.omega[::every][rows],
        e=e,
        u=run.u[: rows.stop - 1],
        q_measured=run.q_measured[: rows.stop - 1],
        success=not failure,
        status=Status.DIVERGED if failure else Status.SUCCESS,
        message=failure or f"completed {n_steps} steps",
        metadata=metadata,
    )
    if metadata["saturated_fraction"] > SATURATION_WARN:
        warnings.warn(
            f"actuator limits acted on {metadata['saturated_fraction']:.0%} of the "
            "commands: the law's convergence argument does not hold while saturated",
            UserWarning,
            stacklevel=2,
        )
    if not getattr(controller, "controls_lateral_on_straights", True):
        deadband = float(getattr(controller, "omega_deadband", 0.0))
        _warn_straight_segments(result, deadband)
        _warn_sign_chatter(ref, deadband, t_final)
    return result


#: More sign changes of omega_ref per second than this, outside the deadband,
#: count as round-off chatter (a figure-eight has 2 per period).
CHATTER_RATE = 10.0


def _warn_sign_chatter(ref: ReferenceSample, deadband: float, t_final: float) -> None:
    """Warn when sgn(omega_ref) flips often: v then jumps by 2 e_y / h each time."""
    s = np.sign(ref.omega) * (np.abs(ref.omega) > deadband)
    nonzero = s[s != 0]
    flips = int(np.count_nonzero(nonzero[1:] != nonzero[:-1]))
    if flips > CHATTER_RATE * t_final:
        warnings.warn(
            f"sgn(omega_ref) changes sign {flips / t_final:.3g} times per second: "
            "the law's v jumps by 2 e_y / h at each change (round-off chatter?); "
            "set omega_deadband (e.g. 1e-9) or sign_smoothing",
            UserWarning,
            stacklevel=3,
        )


class _Run:
    """The state of one simulation loop (private; built and used by `simulate`)."""

    def __init__(
        self,
        controller: Controller,
        ref: ReferenceSample,
        ref_seen: ReferenceSample,
        q0: FloatArray,
        n_steps: int,
        hold: int,
        every: int,
        dt: float,
        plant: PlantMismatch,
        sigma: FloatArray,
        rng: np.random.Generator | None,
        bound: float,
        delay: int = 0,
        limits: ActuatorLimits | None = None,
    ) -> None:
        self.controller, self.ref, self.ref_seen, self.q0 = (
            controller,
            ref,
            ref_seen,
            q0,
        )
        self.n_steps, self.hold, self.every, self.dt = n_steps, hold, every, dt
        self.plant, self.sigma, self.rng, self.bound = (
            plant,
            sigma,
            rng,
            bound,
        )
        self.delay, self.limits = delay, limits
        self.saturated = self.commands = 0  # robot-samples limited / commanded
        batch = q0.shape[:-1]
        n_rec = n_steps // every
        self.q = np.empty((n_rec + 1, *batch, 3))
        self.u = np.empty((n_rec, *batch, 2))
        self.q_measured = np.empty((n_rec, *batch, 3))
        self.q[0] = q0

    def loop(self) -> tuple[int, str]:
        """Run the steps; return the number done and a failure message or ''."""
        single = self.q0.ndim == 1
        ops: Ops = SCALAR if single else ARRAY
        if single:
            x, y, th = self.q0.tolist()
        else:
            x, y, th = (self.q0[:, i].copy() for i in range(3))
        cos_th, sin_th = ops.cos(th), ops.sin(th)
        ref_q, t_ref = self.ref.q, self.ref.t
        seen = self.ref_seen
        noise = _NoiseStream(self.rng, self.sigma, self.q0.shape) if self.rng else None
        dt, every = self.dt, self.every
        v: Any = 0.0
        w: Any = 0.0
        v_applied: Any = 0.0
        w_applied: Any = 0.0
        u: FloatArray = np.zeros(2)
        q_seen: Any = None
        history: collections.deque[Any] = collections.deque(maxlen=self.delay + 1)
        limited_before: FloatArray | None = None
        for k in range(self.n_steps):
            if k % self.hold == 0:
                x_r, y_r = ref_q[k, 0], ref_q[k, 1]
                worst = max(_max_abs(ops, x - x_r), _max_abs(ops, y - y_r))
                if not worst <= self.bound:  # also catches NaN
                    return k, (
                        f"simulation diverged at t={t_ref[k]:.6g} s: position "
                        f"error {worst:.3g} m exceeds {self.bound:g} m "
                        f"(or is not finite)"
                    )
                q_seen = np.array((x, y, th)) if single else np.stack((x, y, th), -1)
                if noise is not None:
                    q_seen = q_seen + noise.next()
                if self.delay:
                    # measurements in flight: the controller gets the oldest
                    history.append(q_seen)
                    q_seen = history[0]
                sample = ReferenceSample._unchecked(
                    seen.t[k], seen.q[k], seen.v[k], seen.omega[k]
                )
                u = np.asarray(
                    self.controller(float(t_ref[k]), q_seen, sample), dtype=np.float64
                )
                if u.shape != (*self.q0.shape[:-1], 2):
                    raise ValueError(
                        "the controller must return u of shape "
                        f"{(*self.q0.shape[:-1], 2)}, got {u.shape}"
                    )
                if single:
                    v, w = u.tolist()
                    finite = math.isfinite(v) and math.isfinite(w)
                else:
                    v, w = u[:, 0], u[:, 1]
                    finite = bool(np.isfinite(u).all())
                if not finite:
                    return k, (
                        f"simulation diverged at t={t_ref[k]:.6g} s: the "
                        f"controller returned a non-finite input"
                    )
                if self.limits is not None:
                    u, hit = self.limits.apply(u, limited_before, self.hold * dt)
                    limited_before = u
                    self.saturated += int(np.count_nonzero(hit))
                    self.commands += int(np.size(hit))
                    v, w = u.tolist() if single else (u[:, 0], u[:, 1])
                p = self.plant
                v_applied = p.k_v * v + p.v_per_omega * w
                w_applied = p.k_omega * w + p.omega_per_v * v
            if k % every == 0:
                self.u[k // every] = u
                self.q_measured[k // every] = q_seen
            x, y, th, cos_th, sin_th = _unicycle_rk4(
                x, y, th, cos_th, sin_th, v_applied, w_applied, dt, ops
            )
            if (k + 1) % every == 0:
                row = self.q[(k + 1) // every]
                if single:
                    row[:] = (x, y, th)
                else:
                    row[:, 0], row[:, 1], row[:, 2] = x, y, th
        last = max(_max_abs(ops, x - ref_q[-1, 0]), _max_abs(ops, y - ref_q[-1, 1]))
        if not last <= self.bound:
            return self.n_steps - 1, (
                f"simulation diverged at t={t_ref[-1]:.6g} s: "
                f"position error {last:.3g} m"
            )
        return self.n_steps, ""


def _max_abs(ops: Ops, a: Any) -> float:
    """Largest magnitude of a float or array (NaN propagates)."""
    return abs(a) if ops is SCALAR else float(np.max(np.abs(a)))


class _NoiseStream:
    """White Gaussian pose noise drawn in blocks (same numbers for any block size)."""

    def __init__(
        self, rng: np.random.Generator, sigma: FloatArray, shape: tuple[int, ...]
    ) -> None:
        self.rng, self.sigma, self.shape = rng, sigma, shape
        self.block = max(1, 65536 // max(1, int(np.prod(shape)) // 3))
        self.buffer: FloatArray = np.empty((0, *shape))
        self.index = 0

    def next(self) -> FloatArray:
        if self.index == len(self.buffer):
            self.buffer = (
                self.rng.standard_normal((self.block, *self.shape)) * self.sigma
            )
            self.index = 0
        self.index += 1
        row: FloatArray = self.buffer[self.index - 1]
        return row


def _unicycle_rk4(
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


def _steps(duration: float, dt: float, name: str) -> int:
    ratio = duration / dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"`{name}` must be a positive multiple of `dt` = {dt}, got {duration} "
            f"({ratio:.6g} steps)"
        )
    return int(n)


def _describe(obj: object) -> Any:
    """Describe a controller or reference as JSON-serializable data."""
    name = type(obj).__name__
    if hasattr(obj, "__dataclass_fields__"):
        fields: dict[str, Any] = {}
        for key in (f.name for f in dataclass_fields(obj)):  # type: ignore[arg-type]
            value = getattr(obj, key)
            if isinstance(value, (int, float, str, bool, type(None), list)):
                fields[key] = value
            elif isinstance(value, dict):
                fields[key] = json.loads(json.dumps(value, default=str))
            elif hasattr(value, "__dataclass_fields__"):
                fields[key] = _describe(value)
        if name == "ReferenceTrajectory":
            return {"type": getattr(obj, "name", name), **fields.get("params", {})}
        return {"type": name, **fields}
    return {"type": name}


def _version() -> str:
    from . import __version__

    return __version__


def _reference_for(
    controller: Controller,
    reference: Reference,
    ref: ReferenceSample,
    t_grid: FloatArray,
) -> ReferenceSample:
    """Return the reference samples the controller sees, at ``t + reference_lead``.

    A controller that wants the reference ahead of the measurement time (the
    mid-sample variant) says so with a ``reference_lead`` attribute in s; a
    reference with a ``t_max`` is held at its end.
    """
    lead = check_finite_float(
        getattr(controller, "reference_lead", 0.0), "reference_lead"
    )
    if lead < 0.0:
        raise ValueError(f"the controller's `reference_lead` must be >= 0, got {lead}")
    if lead == 0.0:
        return ref
    t_seen = t_grid + lead
    t_max = getattr(reference, "t_max", None)
    if t_max is not None:
        t_seen = np.minimum(t_seen, float(t_max))
    return reference(t_seen)


def _warn_sampling_bound(
    controller: Controller, ref: ReferenceSample, period: float
) -> None:
    """Warn when the control period exceeds the law's sampled stability bound."""
    bound_of = getattr(controller, "max_stable_period", None)
    if bound_of is None:
        return
    omega_max = float(np.abs(ref.omega).max())
    bound = float(bound_of(omega_max))
    if period > bound:
        warnings.warn(
            f"control_period = {period:g} s exceeds the largest stable period "
            f"{bound:.4g} s of this controller for max |omega_r| = {omega_max:.3g} "
            "rad/s (linearized sampled loop, docs/real_robot.md): expect divergence",
            UserWarning,
            stacklevel=3,
        )


def _warn_straight_segments(result: SimulationResult, deadband: float) -> None:
    straight = np.abs(result.omega_ref) <= deadband
    if not straight.any():
        return
    ey = np.abs(result.e[..., 1])
    lateral = ey if ey.ndim == 1 else ey.max(axis=1)
    blind = straight & (lateral > LATERAL_TOLERANCE)
    dt_rec = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
    # a run of k blind records spans (k - 1) intervals: an isolated instant with
    # omega_r = 0 (a figure-eight's inflection) is no straight segment
    runs = int(blind[0]) + int(np.count_nonzero(blind[1:] & ~blind[:-1]))
    duration = float(blind.sum() - runs) * dt_rec
    if duration > LATERAL_WARN_DURATION:
        warnings.warn(
            f"the reference is straight (omega_r = 0) for {duration:.3g} s while "
            f"|e_y| > {LATERAL_TOLERANCE} m: the paper's law does not remove a "
            "lateral error there (s = sgn(0) = 0)",
            UserWarning,
            stacklevel=3,
        )
