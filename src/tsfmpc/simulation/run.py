"""The closed-loop run: a plant driven with the control held over each sample.

The controller is evaluated only at sample instants ``t_k = k * control_period``
and its output is held (zero-order hold) over the steps of ``dt`` in
between, as on a real robot; the plant (:mod:`.plant`: the kinematic one by
default) advances under it. Discontinuities of a law (the ``sgn(omega_ref)``
switch) therefore fall on sample boundaries and never inside an RK4 step, which
keeps the integrator's fourth order. The simulator imports no controller: it
reads what a controller declares through :mod:`tsfmpc.protocols`.
"""

from __future__ import annotations

import collections
import copy
import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .._kernels import error_components, split
from .._ops import ARRAY, Ops
from .._typing import FloatArray
from .._version import __version__
from ..protocols import (
    Controller,
    ControlsOne,
    Reference,
    ReferencePoint,
    ReferenceSample,
    reset_controller,
    stable_period_of,
)
from .diagnostics import (
    warn_beyond_stable_period,
    warn_saturation,
    warn_sign_chatter,
    warn_straight_segments,
)
from .forked import Arena, can_fork, run_forked
from .limits import ActuatorLimits
from .plant import KinematicPlant, KinematicRun, Plant, PlantMismatch, PlantState
from .result import (
    Failure,
    SimulationError,
    SimulationResult,
    Status,
    describe,
    status_array,
)
from .settings import Options, Settings, check_callables, make_settings

__all__ = ["simulate", "simulate_options"]


def simulate(
    controller: Controller,
    reference: Reference,
    q0: npt.ArrayLike,
    *,
    t_final: float | None = None,
    dt: float,
    control_period: float | None = None,
    measurement_noise: npt.ArrayLike = 0.0,
    plant: PlantMismatch | Plant | None = None,
    feedback: str = "truth",
    measurement_delay: int = 0,
    limits: ActuatorLimits | None = None,
    rng: Any = None,
    record_every: int = 1,
    divergence_bound: float = 1e3,
    ignore_errors: bool = False,
    memory_limit: float | None = None,
    workers: int = 1,
) -> SimulationResult:
    """Simulate a batch of robots tracking `reference` under `controller`.

    The plant (by default the unicycle, integrated by RK4 with step `dt`)
    advances under the command; the controller is called as
    ``controller(t_k, q_measured, reference(t_k + lead))`` every
    `control_period` (``lead``: the reference lead it declares, 0 by default)
    and its output is held in between (zero-order hold). For the unicycle with
    a held input the RK4 stages have a closed form (the heading advances
    exactly), which the kinematic plant uses; it equals :func:`rk4_step` on
    :func:`~tsfmpc.models.unicycle` to round-off (tested). A controller that
    has a ``reset(reference)`` method (:class:`~tsfmpc.protocols.Resets`) is
    reset once before the first command.

    Parameters
    ----------
    controller : callable
        ``controller(t, q, ref) -> u``; `q` is ``(3,)`` or ``(N, 3)``, `u` the
        matching ``(2,)`` or ``(N, 2)``. Any :class:`~tsfmpc.Controller`; what
        it declares (:mod:`tsfmpc.protocols`: its period, reference lead,
        stability bound, lateral behaviour) is checked and used.
    reference : callable
        ``reference(t) -> ReferenceSample``, vectorized over `t`.
    q0 : array_like, shape (3,) or (N, 3)
        Initial pose of one robot, or of a batch of N robots.
    t_final : float, optional
        Duration in s, positive and a multiple of `dt` (otherwise refused,
        the message naming the two nearest multiples). None (default): the
        reference's ``t_max`` rounded down to a multiple of `dt`; a reference
        without ``t_max`` needs `t_final`.
    dt : float
        The step in s, positive: the kinematic plant's RK4 step, the grid of
        control samples and of the record.
    control_period : float, optional
        Sample period of the controller in s, a multiple of `dt`. Default: the
        controller's declared period, else `dt`. A controller that declares a
        period refuses any other (``ValueError`` naming both).
    measurement_noise : float or array_like, shape (3,), optional
        Standard deviation (m, m, rad; at most 1000) of white Gaussian noise
        added to the pose the controller sees, drawn once per control sample.
        0 disables it.
    plant : PlantMismatch or Plant, optional
        The simulated robots: a :class:`~tsfmpc.simulation.plant.Plant` (see
        :mod:`tsfmpc.simulation.plant`), or a :class:`PlantMismatch` for the
        kinematic plant with that actuation (default: the ideal unicycle).
        A robot the plant reports failed (tipped over...) is stopped and
        recorded with status ``PLANT_FAILED``.
    feedback : {'truth', 'odometry'}, optional
        What the controller sees (before noise and delay): the true pose, or
        the plant's wheel odometry (a plant that reports none is refused).
    measurement_delay : int, optional
        The controller sees the (noisy) pose measured this many control
        samples earlier (the first measurement until there is one that old),
        with the reference of the current sample. A one-sample delay halves
        the heading loop's stable ``Ts/h`` (docs/real_robot.md).
    limits : ActuatorLimits, optional
        Bounds applied to every command before the plant; ``u`` records the
        limited command and ``saturated_fraction`` how often a bound acted
        (a ``UserWarning`` above 25 %). The first command is not rate-limited.
    rng : int, SeedSequence, Generator or sequence of seeds, optional
        Source of the noise: one seed or generator for the run, or (a batch)
        one seed per robot, so that robot ``i``'s noise is that of a single
        run with ``rng[i]`` whatever the batch around it. Required when
        noise is on.
    record_every : int, optional
        Keep every k-th step only, so memory is what is kept (a multiple of the
        control period in steps is advised; ``t_final / dt`` must be divisible).
    divergence_bound : float, optional
        A position error above this many metres, checked at every control
        sample, counts as divergence.
    ignore_errors : bool, optional
        Return the record with the failed robots flagged instead of raising.
        Either way a failed robot is stopped where that is detected (its
        rows are NaN after it) and the others of the batch run to the end.
    memory_limit : float, optional
        Bytes the run may take (default: half of this machine's memory). The
        memory follows what is kept (records of every robot every
        `record_every` steps; the reference is evaluated in blocks); a run
        whose estimate exceeds the limit is refused before any work.
    workers : int, optional
        Workers that share a batch's robots in contiguous shares. With the
        kinematic plant on a platform that forks (Linux, macOS), the shares
        beyond the first run in forked processes that write their records
        into shared memory; with other plants, in threads (numpy releases the
        interpreter lock over each array operation). The result is the one
        worker's, bit for bit. Each worker runs its own copy of the
        controller (reset, if it resets) and its own
        :meth:`~tsfmpc.simulation.plant.Plant.start` of the plant with its
        robots; the reference is shared (the built-ins are pure). A worker's
        exception is raised here; a worker that dies is a RuntimeError.

    Returns
    -------
    SimulationResult
        The record (true pose, reference, error, inputs, odometry when the
        plant reports it, metadata).

    Raises
    ------
    ValueError
        For invalid arguments (each named in the message).
    MemoryError
        Before any work, when the record would exceed `memory_limit`; the
        message gives the estimate and a `record_every` that fits.
    SimulationError
        A ``RuntimeError``: some robot's state or input became non-finite, its
        error exceeded `divergence_bound`, or the plant reported it failed
        (unless `ignore_errors`). The message names the robots with time and
        reason; ``error.result`` is the whole record.

    Warns
    -----
    UserWarning
        When the controller declares ``controls_lateral_on_straights = False``
        (the paper's law) and the reference is straight (``omega_ref = 0``) while
        ``|e_y| > 1 mm`` for more than 0.1 s in total: that lateral error is not
        being removed; when the control period exceeds the controller's
        declared stability bound on this reference (the nominal bound: plant
        mismatch and measurement delay, which lower it, are not included);
        when actuator limits changed more than 25 % of the commands.
    """
    check_callables(controller, reference)
    options = Options(
        t_final=t_final,
        dt=dt,
        control_period=control_period,
        measurement_noise=measurement_noise,
        plant=plant,
        feedback=feedback,
        measurement_delay=measurement_delay,
        limits=limits,
        record_every=record_every,
        divergence_bound=divergence_bound,
        memory_limit=memory_limit,
        workers=workers,
    )
    return simulate_options(
        controller, reference, q0, options, rng=rng, ignore_errors=ignore_errors
    )


def simulate_options(
    controller: Controller,
    reference: Reference,
    q0: npt.ArrayLike,
    options: Options,
    *,
    rng: Any = None,
    ignore_errors: bool = False,
) -> SimulationResult:
    """Run :func:`simulate` with options already validated into `options`.

    Parameters
    ----------
    controller : callable
        As for :func:`simulate`.
    reference : callable
        As for :func:`simulate`.
    q0 : array_like, shape (3,) or (N, 3)
        As for :func:`simulate`.
    options : Options
        The run's options (:class:`~tsfmpc.simulation.settings.Options`).
    rng : int, SeedSequence, Generator or sequence of seeds, optional
        As for :func:`simulate`.
    ignore_errors : bool, optional
        As for :func:`simulate`.

    Returns
    -------
    SimulationResult
        As for :func:`simulate`.
    """
    settings = make_settings(controller, reference, q0, options, rng)
    n_steps, every = settings.n_steps, settings.every
    caps = settings.capabilities
    blocks = _ReferenceBlocks(reference, settings.dt, n_steps, caps.reference_lead)
    # the stability check reads the reference over the run: all of it when it
    # fits one block (the usual case), else a survey of one block's size
    survey = blocks.survey()
    warn_beyond_stable_period(
        stable_period_of(controller, survey), settings.period, survey
    )
    if settings.workers > 1 and settings.batch and len(settings.q0) > 1:
        loop: Any = _run_shared(controller, reference, settings, blocks)
        n_done = loop.n_done
    else:
        reset_controller(controller, reference)
        loop = _Loop(controller, settings, blocks, caps.omega_deadband)
        n_done = loop.run()
    failures = tuple(sorted(loop.failures, key=lambda f: f.robot))

    rows = slice(0, n_done // every + 1)
    q_rec, u_rec, seen_rec = (
        loop.q[rows],
        loop.u[: rows.stop - 1],
        loop.q_measured[: rows.stop - 1],
    )
    odo_rec = None if loop.q_odometry is None else loop.q_odometry[rows]
    q_ref = loop.q_ref[rows]
    t_rec = np.arange(rows.stop, dtype=np.float64) * (every * settings.dt)
    if settings.batch and failures:
        for f in failures:  # a stopped robot has no record after its stop
            stop = loop.stopped_at[f.robot]
            q_rec[stop // every + 1 :, f.robot] = np.nan
            if odo_rec is not None:
                odo_rec[stop // every + 1 :, f.robot] = np.nan
            u_rec[-(-stop // every) :, f.robot] = np.nan
            seen_rec[-(-stop // every) :, f.robot] = np.nan
    with np.errstate(over="ignore", invalid="ignore"):  # a pose stopped far out
        e = np.stack(
            np.broadcast_arrays(
                *error_components(
                    *split(q_rec),
                    *split(q_ref[:, None, :] if settings.batch else q_ref),
                    ARRAY,
                )
            ),
            -1,
        )
    saturated = loop.saturated / max(loop.commands, 1)
    limits = settings.limits
    metadata = {
        "version": __version__,
        "controller": describe(controller),
        "reference": describe(reference),
        "q0": settings.q0.tolist(),
        "t_final": settings.t_final,
        "dt": settings.dt,
        "control_period": settings.period,
        "measurement_noise": settings.sigma.tolist(),
        "plant": _describe_plant(settings.plant),
        "feedback": settings.feedback,
        "measurement_delay": settings.delay,
        "limits": None if limits is None else asdict(limits),
        "saturated_fraction": saturated,
        "saturated_fraction_per_robot": (
            (loop.hits / np.maximum(loop.samples, 1)).tolist()
            if settings.batch and limits is not None
            else None
        ),
        "seed": settings.seed,
        "record_every": every,
        "divergence_bound": settings.bound,
    }
    status_of = loop.status_of
    if settings.batch:
        n = len(settings.q0)
        success: Any = np.array([i not in status_of for i in range(n)])
        status: Any = status_array([status_of.get(i, Status.SUCCESS) for i in range(n)])
    else:
        success = not failures
        status = status_of.get(0, Status.SUCCESS)
    result = SimulationResult(
        t=t_rec,
        q=q_rec,
        q_ref=q_ref,
        v_ref=loop.v_ref[rows],
        omega_ref=loop.omega_ref[rows],
        e=e,
        u=u_rec,
        q_measured=seen_rec,
        success=success,
        status=status,
        message=_message(failures, settings, n_steps),
        failures=failures,
        metadata=metadata,
        q_odometry=odo_rec,
    )
    if failures and not ignore_errors:
        raise SimulationError(result.message, result)
    warn_saturation(saturated)
    if not caps.controls_lateral_on_straights:
        warn_straight_segments(result, caps.omega_deadband)
        warn_sign_chatter(loop.sign_flips, settings.t_final)
    return result


#: What a worker's loop records (large arrays: shared memory when forked) and
#: the rest of its state that the merge reads.
_RECORDS = ("q", "u", "q_measured", "q_odometry")
_REST = (
    "q_ref", "v_ref", "omega_ref", "sign_flips", "failures", "status_of",
    "stopped_at", "hits", "samples", "saturated", "commands",
)  # fmt: skip


def _outcome(loop: _Loop) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run a worker's loop; return its records and the rest of its state."""
    n_done = loop.run()
    rest = {name: getattr(loop, name) for name in _REST}
    return {name: getattr(loop, name) for name in _RECORDS}, {**rest, "n_done": n_done}


class _Merged:
    """The loops of a batch's workers seen as one loop (their robots in order)."""

    def __init__(
        self, outcomes: list[tuple[dict[str, Any], dict[str, Any]]], starts: list[int]
    ) -> None:
        loops = [{**records, **rest} for records, rest in outcomes]
        done = [w["n_done"] for w in loops]
        self.n_done = max(done)
        last = loops[done.index(self.n_done)]  # it kept the reference to the end
        self.q_ref, self.v_ref = last["q_ref"], last["v_ref"]
        self.omega_ref, self.sign_flips = last["omega_ref"], last["sign_flips"]
        self.q = np.concatenate([w["q"] for w in loops], axis=1)
        self.u = np.concatenate([w["u"] for w in loops], axis=1)
        self.q_measured = np.concatenate([w["q_measured"] for w in loops], axis=1)
        odometry = [w["q_odometry"] for w in loops if w["q_odometry"] is not None]
        self.q_odometry: FloatArray | None = (
            np.concatenate(odometry, axis=1) if odometry else None
        )
        self.failures = [
            Failure(f.robot + start, f.t, f.reason)
            for w, start in zip(loops, starts, strict=True)
            for f in w["failures"]
        ]
        self.status_of = {
            i + start: status
            for w, start in zip(loops, starts, strict=True)
            for i, status in w["status_of"].items()
        }
        self.stopped_at = np.concatenate([w["stopped_at"] for w in loops])
        self.hits = np.concatenate([w["hits"] for w in loops])
        self.samples = np.concatenate([w["samples"] for w in loops])
        self.saturated = sum(w["saturated"] for w in loops)
        self.commands = sum(w["commands"] for w in loops)


def _run_shared(
    controller: Any, reference: Any, settings: Settings, blocks: _ReferenceBlocks
) -> _Merged:
    """Run a batch as `settings.workers` loops over its robots.

    Each robot's arithmetic is its own (the kernels are elementwise), so the
    robots split into contiguous shares give the one loop's numbers bit for
    bit. Each worker gets its own copy of the controller (reset), its own
    run of the plant, its robots' noise (its seeds, or its columns of the
    whole batch's draws from a copy of the one generator). With the
    kinematic plant, where the platform forks, the shares beyond the first
    run in forked processes (:mod:`.forked`); other plants (which may hold
    threads or handles a fork would not carry) share threads, which numpy
    lets overlap only inside its array operations.
    """
    n = len(settings.q0)
    workers = min(settings.workers, n)
    starts = [n * j // workers for j in range(workers + 1)]

    def build(j: int, empty: Callable[[tuple[int, ...]], FloatArray]) -> _Loop:
        robots = slice(starts[j], starts[j + 1])
        rng: Any = settings.rng
        if isinstance(rng, list):
            rng = rng[robots]
        elif rng is not None and j > 0:  # the caller's generator: worker 0's
            rng = copy.deepcopy(rng)
        share = replace(
            settings,
            q0=settings.q0[robots],
            rng=rng,
            plant=_plant_share(settings.plant, robots),
        )
        own = controller if j == 0 else copy.deepcopy(controller)
        reset_controller(own, reference)
        deadband = settings.capabilities.omega_deadband
        return _Loop(own, share, blocks, deadband, (settings.q0.shape, robots), empty)

    if can_fork() and isinstance(settings.plant, KinematicPlant):
        n_rec = settings.n_steps // settings.every
        sizes = []
        for j in range(workers):
            m = starts[j + 1] - starts[j]
            rows, cols = (n_rec + 1, m, 3), (n_rec, m, 3)
            sizes.append(Arena.bytes_for(rows, (n_rec, m, 2), cols, rows))
        outcomes = run_forked(
            lambda j, empty: _outcome(build(j, empty)), workers, sizes
        )
    else:
        loops = [build(j, np.empty) for j in range(workers)]
        with ThreadPoolExecutor(max_workers=workers) as pool:
            outcomes = list(pool.map(_outcome, loops))
    return _Merged(outcomes, starts[:-1])


def _plant_share(plant: Any, robots: slice) -> Any:
    """Return the kinematic plant of some robots (their gains); others as is."""
    if not isinstance(plant, KinematicPlant):
        return plant
    gains = {
        name: gain[robots] if np.ndim(gain) else gain
        for name, gain in asdict(plant.mismatch).items()
    }
    return replace(plant, mismatch=PlantMismatch(**gains))


def _describe_plant(plant: Any) -> Any:
    """Describe the kinematic plant by its gains (and odometry), others by type."""
    if isinstance(plant, KinematicPlant):
        gains = {k: np.asarray(v).tolist() for k, v in asdict(plant.mismatch).items()}
        return {**gains, "odometry": True} if plant.odometry else gains
    return describe(plant)


def _message(failures: tuple[Failure, ...], settings: Settings, n_steps: int) -> str:
    if not failures:
        return f"completed {n_steps} steps"
    if not settings.batch:
        return failures[0].reason
    shown = "; ".join(f"robot {f.robot}: {f.reason}" for f in failures[:10])
    more = f"; and {len(failures) - 10} more" if len(failures) > 10 else ""
    n = len(settings.q0)
    rest = (
        f"(the others completed {n_steps} steps)"
        if len(failures) < n
        else "(all of them)"
    )
    return f"{len(failures)} of {n} robots stopped {rest}: {shown}{more}"


#: Reference samples evaluated at once: the memory a run takes follows what it
#: keeps (``record_every``), not its number of steps.
REFERENCE_BLOCK = 1 << 16


class _ReferenceBlocks:
    """The reference on the step grid ``k dt``, evaluated block by block.

    Each block holds the true reference at ``t_k`` and the one the controller
    sees at ``t_k + lead`` (held at the reference's ``t_max``, if it has one).
    """

    def __init__(self, reference: Reference, dt: float, n_steps: int, lead: float):
        self.reference, self.dt, self.n_steps, self.lead = (
            reference,
            dt,
            n_steps,
            lead,
        )
        self.t_max = getattr(reference, "t_max", None)
        self._first: tuple[ReferenceSample, ReferenceSample] | None = None

    def _evaluate(self, t: FloatArray) -> ReferenceSample:
        sample = self.reference(t)
        if not isinstance(sample, ReferenceSample) or sample.q.shape != (len(t), 3):
            raise ValueError(
                "`reference(t)` must return a ReferenceSample with q of shape "
                f"{(len(t), 3)} for t of shape {t.shape}"
            )
        return sample

    def block(self, start: int) -> tuple[ReferenceSample, ReferenceSample]:
        """Return the true and the seen reference at steps ``start`` to ``+ B``."""
        if start == 0 and self._first is not None:
            return self._first
        stop = min(start + REFERENCE_BLOCK, self.n_steps + 1)
        t = np.arange(start, stop, dtype=np.float64) * self.dt
        # a run to t_max (t_final=None) ends at n dt, which round-off may put
        # an ulp past t_max; a longer run is the reference's to refuse
        if self.t_max is not None and 0.0 < t[-1] - self.t_max <= 1e-9 * max(
            1.0, abs(self.t_max)
        ):
            t = np.minimum(t, self.t_max)
        true = self._evaluate(t)
        if self.lead == 0.0:
            return true, true
        t_seen = t + self.lead
        if self.t_max is not None:
            t_seen = np.minimum(t_seen, float(self.t_max))
        return true, self._evaluate(t_seen)

    def survey(self) -> ReferenceSample:
        """Return the reference over the run: every step if they fit one block."""
        if self.n_steps + 1 <= REFERENCE_BLOCK:
            self._first = self.block(0)  # the loop's first block: evaluated once
            return self._first[0]
        t_final = self.n_steps * self.dt
        return self._evaluate(np.linspace(0.0, t_final, REFERENCE_BLOCK))


class _NoiseStream:
    """White Gaussian pose noise drawn in blocks (same numbers for any block size).

    From one generator for the whole batch, or one per robot: then robot ``i``
    draws its own ``(samples, 3)`` sequence, the same as a single run with
    that robot's seed, whatever the batch around it.
    """

    def __init__(
        self,
        rng: np.random.Generator | list[np.random.Generator],
        sigma: FloatArray,
        shape: tuple[int, ...],
        columns: slice | None = None,
    ) -> None:
        # `columns`: this loop's robots of a batch of `shape` drawn from one
        # generator (a worker's share, the same numbers as the whole batch's)
        self.rng, self.sigma, self.shape, self.columns = rng, sigma, shape, columns
        robots = max(1, int(np.prod(shape)) // 3)
        if isinstance(rng, list):  # one generator call per robot and block:
            # blocks of ~2**21 numbers (16 MB) amortize them
            self.block = min(4096, max(16, (1 << 21) // robots))
        else:
            self.block = max(1, 65536 // robots)
        self.buffer: FloatArray = np.empty((0, *shape))
        self.index = 0

    def next(self) -> FloatArray:
        if self.index == len(self.buffer):
            if isinstance(self.rng, list):
                draws = [g.standard_normal((self.block, 3)) for g in self.rng]
                self.buffer = np.stack(draws, axis=1) * self.sigma
            else:
                self.buffer = (
                    self.rng.standard_normal((self.block, *self.shape)) * self.sigma
                )
                if self.columns is not None:
                    self.buffer = self.buffer[:, self.columns]
            self.index = 0
        self.index += 1
        row: FloatArray = self.buffer[self.index - 1]
        return row


def _diverged(t: float, what: str) -> str:
    return f"simulation diverged at t={t:.6g} s: {what}"


class _ArrayRun:
    """Any :class:`~.plant.PlantRun`, seen on components as the loop reads them.

    The loop reads ``x, y, th`` (floats for one robot, ``(N,)`` arrays for a
    batch) and the odometry's; it commands with :meth:`command` and advances
    with :meth:`advance`, which returns the robots the plant reports failed.
    """

    def __init__(self, run: Any, state: PlantState, n: int, single: bool) -> None:
        self.run, self.n, self.single = run, n, single
        self.u = np.zeros((n, 2))
        self._read(state)

    def _read(self, state: Any) -> None:
        if not isinstance(state, PlantState):
            raise TypeError(f"a plant run must report a PlantState, got {state!r}")
        self.q = _plant_array(state.q, self.n, "q")
        odo = state.odometry
        self.odo = None if odo is None else _plant_array(odo, self.n, "odometry")
        self.status = state.status
        if self.status is not None and len(self.status) != self.n:
            raise ValueError(
                f"the plant's `status` must hold one entry per robot ({self.n}), "
                f"got {len(self.status)}"
            )
        source = self.q[0] if self.single else self.q.T
        self.x, self.y, self.th = source.tolist() if self.single else source

    def command(self, v: Any, w: Any) -> None:
        self.u = np.stack(np.broadcast_arrays(v, w), -1).reshape(self.n, 2)

    def advance(self, steps: int) -> Sequence[str | None] | None:
        self._read(self.run.advance(self.u, steps))
        return self.status

    def odometry_components(self) -> tuple[Any, Any, Any] | None:
        if self.odo is None:
            return None
        source = self.odo[0] if self.single else self.odo.T
        x, y, th = source.tolist() if self.single else source
        return x, y, th


def _plant_array(value: Any, n: int, name: str) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n, 3):
        raise ValueError(
            f"the plant's `{name}` must have shape ({n}, 3), got {arr.shape}"
        )
    return arr


def _start_plant(settings: Settings) -> Any:
    """Start the plant on the robots; the loop's view of its run."""
    plant, q0 = settings.plant, settings.q0
    if isinstance(plant, KinematicPlant):  # components natively
        run: Any = plant.start(q0, settings.dt)[0]
    else:
        n = len(q0) if settings.batch else 1
        started = plant.start(q0.reshape(n, 3).copy(), settings.dt)
        if not (isinstance(started, tuple) and len(started) == 2):
            raise TypeError(
                f"`plant.start(q0, dt)` must return (run, state), got {started!r}"
            )
        run = _ArrayRun(started[0], started[1], n, not settings.batch)
    if settings.feedback == "odometry" and run.odometry_components() is None:
        raise ValueError(
            "`feedback` = 'odometry' needs a plant that reports odometry, got "
            f"{plant!r} (KinematicPlant(odometry=True) does)"
        )
    return run


class _Loop:
    """One simulation loop: the state it advances and what it records.

    A robot that fails a check is stopped: its command is zero from then on and
    (kinematic plant) its state is parked (finite) at the reference pose, so
    that the others of the batch run on; ``simulate`` masks its rows afterwards.
    """

    def __init__(
        self,
        controller: Controller,
        settings: Settings,
        blocks: _ReferenceBlocks,
        deadband: float,
        share: tuple[tuple[int, ...], slice] | None = None,
        empty: Callable[[tuple[int, ...]], FloatArray] = np.empty,
    ) -> None:
        # `empty` allocates the records (shared memory in a forked worker)
        self.controller, self.s, self.blocks, self.deadband = (
            controller,
            settings,
            blocks,
            deadband,
        )
        # a worker's share of a batch: the batch's shape and its robots in it
        self.share = share
        self.saturated = self.commands = 0  # robot-samples limited / commanded
        self.plant = _start_plant(settings)
        self.batch, self.bound = settings.batch, settings.bound
        batch = settings.q0.shape[:-1]
        n_rec = settings.n_steps // settings.every
        self.q = empty((n_rec + 1, *batch, 3))
        self.u = empty((n_rec, *batch, 2))
        self.q_measured = empty((n_rec, *batch, 3))
        self.q[0] = settings.q0
        self.q_odometry: FloatArray | None = None
        odo = self.plant.odometry_components()
        if odo is not None:
            self.q_odometry = empty((n_rec + 1, *batch, 3))
            self._record(self.q_odometry[0], odo)
        self.q_ref = np.empty((n_rec + 1, 3))
        self.v_ref = np.empty(n_rec + 1)
        self.omega_ref = np.empty(n_rec + 1)
        self.failures: list[Failure] = []
        self.status_of: dict[int, Status] = {}
        n = len(settings.q0) if settings.batch else 1
        self.alive = np.ones(n, dtype=bool)
        self.stopped_at = np.full(n, settings.n_steps)
        self.hits = np.zeros(n)  # per robot: samples a limit changed, and all
        self.samples = np.zeros(n)
        self.sign_flips = 0  # of sgn(omega_ref) outside the deadband, all steps
        self._last_sign = 0.0

    def _record(self, row: FloatArray, components: tuple[Any, Any, Any]) -> None:
        if self.batch:
            row[:, 0], row[:, 1], row[:, 2] = components
        else:
            row[:] = components

    def _take(self, true: ReferenceSample, start: int) -> None:
        """Keep the recorded rows of a reference block and count its sign flips."""
        every = self.s.every
        first = -(-start // every) * every  # the first recorded step in the block
        rows = slice(first // every, None)
        picked = slice(first - start, None, every)
        n = len(true.v[picked])
        self.q_ref[rows][:n] = true.q[picked]
        self.v_ref[rows][:n] = true.v[picked]
        self.omega_ref[rows][:n] = true.omega[picked]
        sign = np.sign(true.omega) * (np.abs(true.omega) > self.deadband)
        nonzero = sign[sign != 0]
        if nonzero.size:
            self.sign_flips += int(np.count_nonzero(nonzero[1:] != nonzero[:-1]))
            self.sign_flips += int(self._last_sign not in (0.0, nonzero[0]))
            self._last_sign = float(nonzero[-1])

    def _stop(
        self, robots: Any, k: int, what: Any, status: Status = Status.DIVERGED
    ) -> None:
        """Stop `robots` at step `k`; `what` is a reason, or one per robot."""
        t = float(k * self.s.dt)
        for i in np.flatnonzero(robots).tolist():
            reason = what if isinstance(what, str) else what[i]
            if status is Status.DIVERGED:
                reason = _diverged(t, reason)
            self.failures.append(Failure(int(i), t, reason))
            self.status_of[int(i)] = status
            self.stopped_at[i] = k
        self.alive[robots] = False

    def _stop_far(self, worst: Any, k: int) -> Any:
        """Stop the running robots whose position error `worst` (N,) is too large."""
        bad = ~(worst <= self.s.bound) & self.alive  # also catches NaN
        if bad.any():
            reasons = {
                int(i): _position(float(worst[i]), self.s.bound)
                for i in np.flatnonzero(bad)
            }
            self._stop(bad, k, reasons)
        return bad

    def _stop_failed(self, status: Sequence[str | None], k: int) -> Any:
        """Stop the running robots the plant reports failed; return them."""
        named = {i: name for i, name in enumerate(status) if name is not None}
        bad = np.zeros(len(self.alive), dtype=bool)
        bad[list(named)] = True
        bad &= self.alive
        if bad.any():
            t = k * self.s.dt
            reasons = {
                i: f"the plant failed at t={t:.6g} s: {named[i]}"
                for i in np.flatnonzero(bad).tolist()
            }
            self._stop(bad, k, reasons, Status.PLANT_FAILED)
        return bad

    def _far(self, k: int, x_r: float, y_r: float, th_r: float) -> bool:
        """Stop the robots beyond the bound at step `k`; True if any stopped now.

        One robot: two comparisons. A batch: the extremes of ``x`` and ``y``,
        and the per-robot analysis only when one of them flags (a NaN also
        flags): the same robots as checking each one, without building
        per-robot arrays at every sample. (A rounded difference is monotone in
        its operand, so ``max |x - x_r|`` is ``max(x) - x_r`` or ``x_r -
        min(x)``, exactly.)
        """
        plant, bound = self.plant, self.bound
        if not self.batch:
            dx, dy = plant.x - x_r, plant.y - y_r
            if -bound <= dx <= bound and -bound <= dy <= bound:
                return False
            self._stop(True, k, _position(max(abs(dx), abs(dy)), bound))
            return True
        x, y = plant.x, plant.y
        if (
            x.max() - x_r <= bound
            and x_r - x.min() <= bound
            and y.max() - y_r <= bound
            and y_r - y.min() <= bound
        ):
            return False
        bad = self._stop_far(np.maximum(np.abs(x - x_r), np.abs(y - y_r)), k)
        if not bad.any():
            return False
        if isinstance(plant, KinematicRun) and self.alive.any():
            plant.park(bad, x_r, y_r, th_r)  # finite, where the reference is
        return True

    def run(self) -> int:
        """Run the steps; return the number done (up to the last robot's stop)."""
        single = not self.batch
        # one robot's rows as floats, written to the arrays in chunks
        rec_q, rec_u, rec_seen = (
            _Rows(self.q, 1, single),
            _Rows(self.u, 0, single),
            _Rows(self.q_measured, 0, single),
        )
        try:
            return self._steps(rec_q, rec_u, rec_seen)
        finally:
            for rows in (rec_q, rec_u, rec_seen):
                rows.flush()

    def _steps(self, rec_q: _Rows, rec_u: _Rows, rec_seen: _Rows) -> int:
        s = self.s
        single = not s.batch
        plant = self.plant
        kinematic = isinstance(plant, KinematicRun)
        block_stop = 0
        sigma = np.broadcast_to(s.sigma, (3,))
        noise = None
        if s.rng is not None:
            share = self.share
            shape = s.q0.shape if share is None else share[0]
            columns = None if share is None or isinstance(s.rng, list) else share[1]
            noise = _NoiseStream(s.rng, sigma, shape, columns)
        dt, every, hold = s.dt, s.every, s.hold
        shape_u = (*s.q0.shape[:-1], 2)
        odometry = s.feedback == "odometry"
        # one robot and a controller with a float path: the call without arrays
        fast = single and isinstance(self.controller, ControlsOne) and s.limits is None
        one: Any = self.controller.evaluate_one if fast else None  # type: ignore[attr-defined]
        # a batch fed its true poses through a component-kernel law: the law on
        # the plant's own arrays, with the cos, sin of the heading the plant
        # has already taken (what the call would take again)
        law: Any = None
        if (
            kinematic
            and not single
            and noise is None
            and not s.delay
            and not odometry
            and s.limits is None
        ):
            law = _kernel_law(self.controller)
            ops = _plant_ops(plant)
        u: Any = np.zeros(2)
        q_seen: Any = None
        history: collections.deque[Any] = collections.deque(maxlen=s.delay + 1)
        limited_before: FloatArray | None = None
        all_alive = True
        k = 0
        n_steps = s.n_steps
        unit = hold == 1 and every == 1  # every step is a sample and a record
        while k < n_steps:
            if k == block_stop:  # the next block of the reference
                true, seen = self.blocks.block(k)
                self._take(true, k)
                block_start, block_stop = k, k + len(true.v)
                window = (0, 0) if single else (0, block_stop - block_start)
                ref_q: Any = true.q
            if k % hold == 0:
                i = k - block_start
                if i >= window[1]:  # one robot: the next steps of the block as
                    # floats (a list index is ~10x cheaper than numpy's), and
                    # its rows so far written: memory stays a block's
                    window = (i, i + _WINDOW)
                    part = slice(*window)
                    ref_q = true.q[part].tolist()
                    if fast:
                        t_list = true.t[part].tolist()
                        seen_q = ref_q if seen is true else seen.q[part].tolist()
                        seen_v, seen_w = (
                            seen.v[part].tolist(),
                            seen.omega[part].tolist(),
                        )
                    for rows in (rec_q, rec_u, rec_seen):
                        rows.flush()
                j = i - window[0]
                x_r, y_r, th_r = ref_q[j]
                if self._far(k, x_r, y_r, th_r):
                    if single or not self.alive.any():
                        return k
                    all_alive = False
                if odometry:
                    x, y, th = plant.odometry_components()
                else:
                    x, y, th = plant.x, plant.y, plant.th
                if fast:
                    if noise is not None:
                        n_x, n_y, n_th = noise.next().tolist()
                        x, y, th = x + n_x, y + n_y, th + n_th
                    q_seen = (x, y, th)
                    if s.delay:
                        history.append(q_seen)
                        q_seen = history[0]
                    r_x, r_y, r_th = seen_q[j]
                    point = ReferencePoint(r_x, r_y, r_th, seen_v[j], seen_w[j])
                    v, w = u = one(t_list[j], q_seen, point)
                    if not (math.isfinite(v) and math.isfinite(w)):
                        self._stop(True, k, _NON_FINITE)
                        return k
                    plant.command(v, w)
                elif law is not None:
                    v, w = law((x, y, th), seen.q[i], seen.v[i], seen.omega[i], ops)
                    if not all_alive:
                        v, w = (
                            np.where(self.alive, v, 0.0),
                            np.where(self.alive, w, 0.0),
                        )
                    plant.command(v, w)
                    if hold > 1 or k % every == 0:  # (what the record needs)
                        q_seen = np.stack((x, y, th), -1)
                        u = np.stack((v, w), -1)
                else:
                    q_seen = (
                        np.array((x, y, th)) if single else np.stack((x, y, th), -1)
                    )
                    if noise is not None:
                        q_seen = q_seen + noise.next()
                    if s.delay:
                        # measurements in flight: the controller gets the oldest
                        history.append(q_seen)
                        q_seen = history[0]
                    sample = ReferenceSample.trusted(
                        seen.t[i], seen.q[i], seen.v[i], seen.omega[i]
                    )
                    u = np.asarray(
                        self.controller(float(true.t[i]), q_seen, sample),
                        dtype=np.float64,
                    )
                    if u.shape != shape_u:
                        raise ValueError(
                            f"the controller must return u of shape {shape_u}, "
                            f"got {u.shape}"
                        )
                    if single:
                        v, w = u.tolist()
                        if not (math.isfinite(v) and math.isfinite(w)):
                            self._stop(True, k, _NON_FINITE)
                            return k
                    # a reduction first: the per-robot check only if it flags
                    elif not all_alive or not np.isfinite(u.sum()):
                        bad = ~np.isfinite(u).all(axis=-1) & self.alive
                        if bad.any():
                            self._stop(bad, k, _NON_FINITE)
                            if not self.alive.any():
                                return k
                        all_alive = False
                        u = np.where(self.alive[:, None], u, 0.0)
                    if s.limits is not None:
                        u, hit = s.limits.apply(u, limited_before, hold * dt)
                        limited_before = u
                        counted = hit if single else hit[self.alive]
                        self.saturated += int(np.count_nonzero(counted))
                        self.hits += np.where(self.alive, hit, False)
                        self.samples += self.alive
                        self.commands += int(np.size(counted))
                    if single:
                        v, w = u.tolist()
                        plant.command(v, w)
                    else:
                        plant.command(u[:, 0], u[:, 1])
            if k % every == 0:
                rec_u.append(u)
                rec_seen.append(q_seen)
            # to the next event: a sample, a record or a block of the reference
            steps = (
                1 if unit else min(hold - k % hold, every - k % every, block_stop - k)
            )
            if kinematic:
                for _ in range(steps):
                    plant.step()
                status = None
            else:
                status = plant.advance(steps)
            k += steps
            if k % every == 0:
                if single:
                    rec_q.append((plant.x, plant.y, plant.th))
                else:
                    self._record(self.q[k // every], (plant.x, plant.y, plant.th))
                if self.q_odometry is not None:
                    self._record(
                        self.q_odometry[k // every], plant.odometry_components()
                    )
            if status is not None:
                bad = self._stop_failed(status, k)
                if bad.any():
                    if not self.alive.any():
                        return k
                    all_alive = False
        # the state at t_final is checked like any sample's; its row is kept
        if n_steps == block_stop:  # t_final starts a block of its own
            true, _ = self.blocks.block(n_steps)
            self._take(true, n_steps)
            block_start = n_steps
        self._far(n_steps, *true.q[n_steps - block_start].tolist())
        return n_steps


#: Steps of a reference block that one robot's loop takes as floats at once.
_WINDOW = 4096


class _Rows:
    """The next rows of a record, from `first` on, in order.

    A batch's rows (arrays) are written as they come; one robot's (floats)
    are kept in a list and written in chunks: a numpy row assignment per
    step costs more than the step's arithmetic.
    """

    def __init__(self, out: FloatArray, first: int, buffered: bool) -> None:
        self.out, self.next = out, first
        self.rows: list[Any] = []
        # one robot: the list's own append (the loop flushes every _WINDOW steps)
        self.append = self.rows.append if buffered else self._write

    def _write(self, row: Any) -> None:
        self.out[self.next] = row
        self.next += 1

    def flush(self) -> None:
        if self.rows:
            self.out[self.next : self.next + len(self.rows)] = self.rows
            self.next += len(self.rows)
            self.rows.clear()


_NON_FINITE = "the controller returned a non-finite input"


def _kernel_law(controller: Any) -> Callable[..., Any] | None:
    """Return what a controller's call does to a batch, on components, or None.

    For a :class:`~tsfmpc.controllers.base.KernelController` whose call,
    kernel and mid-sample evaluation are the library's own (a user's kernel
    may return another dtype or shape, or write into the pose it is given,
    which the call's stacked copy absorbs): ``(q, q_ref, v_ref, omega_ref,
    ops) -> (v, omega)`` with the pose as three ``(N,)`` arrays (read, not
    written) and the reference pose ``(3,)``; the call's law, and the
    simulator's check of its output's shape and the call's of its finiteness
    (the same errors).
    """
    # (imported here: the controllers import the simulator's modules)
    from ..controllers.base import KernelController, overflow_message

    if not isinstance(controller, KernelController):
        return None
    kind = type(controller)
    if kind.__call__ is not KernelController.__call__ or not all(
        getattr(kind, name).__module__.startswith("tsfmpc.")
        for name in ("kernel", "_evaluate")
    ):
        return None

    def law(q: Any, q_ref: Any, v_ref: Any, omega_ref: Any, ops: Ops) -> Any:
        with np.errstate(all="ignore"):
            v, w = controller._evaluate(q, split(q_ref), v_ref, omega_ref, ops)
            v, w = np.broadcast_arrays(
                np.asarray(v, dtype=np.float64), np.asarray(w, dtype=np.float64)
            )
            if v.shape != q[0].shape:
                raise ValueError(
                    f"the controller must return u of shape {(*q[0].shape, 2)}, "
                    f"got {(*v.shape, 2)}"
                )
            # a sum first (a NaN or an inf makes it non-finite; so may finite
            # floats too large to add): the elementwise check only then
            total = float(v.sum() + w.sum())
        if not math.isfinite(total) and not (
            np.isfinite(v).all() and np.isfinite(w).all()
        ):
            raise ValueError(overflow_message(controller))
        return v, w

    return law


def _plant_ops(plant: KinematicRun) -> Ops:
    """Array ops whose cos, sin of the plant's heading are the plant's own.

    The plant's heading array itself (``a is plant.th``, the one the law is
    given): its ``cos, sin`` are what the plant computed of it after its
    last step or park; any other array gets numpy's.
    """

    def cos(a: Any) -> Any:
        return plant.cos if a is plant.th else np.cos(a)

    def sin(a: Any) -> Any:
        return plant.sin if a is plant.th else np.sin(a)

    return Ops(cos, sin, ARRAY.wrap, ARRAY.sign)


def _position(worst: float, bound: float) -> str:
    return f"position error {worst:.3g} m exceeds {bound:g} m (or is not finite)"
