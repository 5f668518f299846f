"""The closed-loop run: RK4 with the control held over each sample.

The controller is evaluated only at sample instants ``t_k = k * control_period``
and its output is held (zero-order hold) over the RK4 steps of ``dt`` in
between, as on a real robot. Discontinuities of a law (the ``sgn(omega_ref)``
switch) therefore fall on sample boundaries and never inside an RK4 step, which
keeps the integrator's fourth order. The simulator imports no controller: it
reads what a controller declares through :mod:`tsfmpc.protocols`.
"""

from __future__ import annotations

import collections
import math
from dataclasses import asdict
from typing import Any

import numpy as np
import numpy.typing as npt

from .._kernels import error_components, split
from .._ops import ARRAY, SCALAR, Ops
from .._typing import FloatArray
from .._version import __version__
from ..protocols import Controller, Reference, ReferenceSample, stable_period_of
from .diagnostics import (
    warn_beyond_stable_period,
    warn_saturation,
    warn_sign_chatter,
    warn_straight_segments,
)
from .limits import ActuatorLimits
from .plant import PlantMismatch, unicycle_rk4
from .result import (
    Failure,
    SimulationError,
    SimulationResult,
    Status,
    describe,
    status_array,
)
from .settings import Settings, make_settings

__all__ = ["simulate"]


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
    rng: Any = None,
    record_every: int = 1,
    divergence_bound: float = 1e3,
    ignore_errors: bool = False,
    memory_limit: float | None = None,
) -> SimulationResult:
    """Simulate a unicycle tracking `reference` under `controller`.

    The pose is integrated by RK4 with step `dt`; the controller is called as
    ``controller(t_k, q_measured, reference(t_k + lead))`` every
    `control_period` (``lead``: the reference lead it declares, 0 by default) and
    its output is held in between (zero-order hold). For the unicycle with a
    held input the RK4 stages have a closed form (the heading advances exactly),
    which the simulator uses; it equals :func:`rk4_step` on
    :func:`~tsfmpc.models.unicycle` to round-off (tested).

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
    t_final : float
        Duration in s, positive and a multiple of `dt`.
    dt : float
        RK4 step in s, positive.
    control_period : float, optional
        Sample period of the controller in s, a multiple of `dt`. Default: the
        controller's declared period, else `dt`. A controller that declares a
        period refuses any other (``ValueError`` naming both).
    measurement_noise : float or array_like, shape (3,), optional
        Standard deviation (m, m, rad; at most 1000) of white Gaussian noise
        added to the pose the controller sees, drawn once per control sample.
        0 disables it.
    plant : PlantMismatch, optional
        Actuation of the simulated robot (default: the ideal model).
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
        Either way a diverged robot is stopped where that is detected (its
        rows are NaN after it) and the others of the batch run to the end.
    memory_limit : float, optional
        Bytes the run may take (default: half of this machine's memory). The
        memory follows what is kept (records of every robot every
        `record_every` steps; the reference is evaluated in blocks); a run
        whose estimate exceeds the limit is refused before any work.

    Returns
    -------
    SimulationResult
        The record (true pose, reference, error, inputs, metadata).

    Raises
    ------
    ValueError
        For invalid arguments (each named in the message).
    MemoryError
        Before any work, when the record would exceed `memory_limit`; the
        message gives the estimate and a `record_every` that fits.
    SimulationError
        A ``RuntimeError``: some robot's state or input became non-finite, or
        its error exceeded `divergence_bound` (unless `ignore_errors`). The
        message names the robots with time and reason; ``error.result`` is
        the whole record.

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
    settings = make_settings(
        controller,
        reference,
        q0,
        t_final=t_final,
        dt=dt,
        control_period=control_period,
        measurement_noise=measurement_noise,
        plant=plant,
        measurement_delay=measurement_delay,
        limits=limits,
        rng=rng,
        record_every=record_every,
        divergence_bound=divergence_bound,
        memory_limit=memory_limit,
    )
    n_steps, every = settings.n_steps, settings.every
    caps = settings.capabilities
    blocks = _ReferenceBlocks(reference, settings.dt, n_steps, caps.reference_lead)
    # the stability check reads the reference over the run: all of it when it
    # fits one block (the usual case), else a survey of one block's size
    survey = blocks.survey()
    warn_beyond_stable_period(
        stable_period_of(controller, survey), settings.period, survey
    )
    loop = _Loop(controller, settings, blocks, caps.omega_deadband)
    n_done = loop.run()
    failures = tuple(sorted(loop.failures, key=lambda f: f.robot))

    rows = slice(0, n_done // every + 1)
    q_rec, u_rec, seen_rec = (
        loop.q[rows],
        loop.u[: rows.stop - 1],
        loop.q_measured[: rows.stop - 1],
    )
    q_ref = loop.q_ref[rows]
    t_rec = np.arange(rows.stop, dtype=np.float64) * (every * settings.dt)
    if settings.batch and failures:
        for f in failures:  # a stopped robot has no record after its stop
            stop = loop.stopped_at[f.robot]
            q_rec[stop // every + 1 :, f.robot] = np.nan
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
    metadata = {
        "version": __version__,
        "controller": describe(controller),
        "reference": describe(reference),
        "q0": settings.q0.tolist(),
        "t_final": settings.t_final,
        "dt": settings.dt,
        "control_period": settings.period,
        "measurement_noise": settings.sigma.tolist(),
        "plant": {k: np.asarray(v).tolist() for k, v in asdict(settings.plant).items()},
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
    failed = {f.robot for f in failures}
    if settings.batch:
        n = len(settings.q0)
        success: Any = np.array([i not in failed for i in range(n)])
        status: Any = status_array(
            [Status.DIVERGED if i in failed else Status.SUCCESS for i in range(n)]
        )
    else:
        success = not failures
        status = Status.DIVERGED if failures else Status.SUCCESS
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
    )
    if failures and not ignore_errors:
        raise SimulationError(result.message, result)
    warn_saturation(saturated)
    if not caps.controls_lateral_on_straights:
        warn_straight_segments(result, caps.omega_deadband)
        warn_sign_chatter(loop.sign_flips, settings.t_final)
    return result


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
    ) -> None:
        self.rng, self.sigma, self.shape = rng, sigma, shape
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
            self.index = 0
        self.index += 1
        row: FloatArray = self.buffer[self.index - 1]
        return row


def _diverged(t: float, what: str) -> str:
    return f"simulation diverged at t={t:.6g} s: {what}"


class _Loop:
    """One simulation loop: the state it advances and what it records.

    A robot that fails a check is stopped: its command is zero from then on and
    its state is parked (finite) at the reference pose, so that the others of
    the batch run on; ``simulate`` masks its rows afterwards.
    """

    def __init__(
        self,
        controller: Controller,
        settings: Settings,
        blocks: _ReferenceBlocks,
        deadband: float,
    ) -> None:
        self.controller, self.s, self.blocks, self.deadband = (
            controller,
            settings,
            blocks,
            deadband,
        )
        self.saturated = self.commands = 0  # robot-samples limited / commanded
        batch = settings.q0.shape[:-1]
        n_rec = settings.n_steps // settings.every
        self.q = np.empty((n_rec + 1, *batch, 3))
        self.u = np.empty((n_rec, *batch, 2))
        self.q_measured = np.empty((n_rec, *batch, 3))
        self.q[0] = settings.q0
        self.q_ref = np.empty((n_rec + 1, 3))
        self.v_ref = np.empty(n_rec + 1)
        self.omega_ref = np.empty(n_rec + 1)
        self.failures: list[Failure] = []
        n = len(settings.q0) if settings.batch else 1
        self.alive = np.ones(n, dtype=bool)
        self.stopped_at = np.full(n, settings.n_steps)
        self.hits = np.zeros(n)  # per robot: samples a limit changed, and all
        self.samples = np.zeros(n)
        self.sign_flips = 0  # of sgn(omega_ref) outside the deadband, all steps
        self._last_sign = 0.0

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

    def _stop(self, robots: Any, k: int, what: Any) -> None:
        """Stop `robots` at step `k`; `what` is a reason, or one per robot."""
        t = float(k * self.s.dt)
        for i in np.flatnonzero(robots).tolist():
            reason = what if isinstance(what, str) else what[i]
            self.failures.append(Failure(int(i), t, _diverged(t, reason)))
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

    def run(self) -> int:
        """Run the steps; return the number done (up to the last robot's stop)."""
        s = self.s
        single = not s.batch
        ops: Ops = SCALAR if single else ARRAY
        if single:
            x, y, th = s.q0.tolist()
        else:
            x, y, th = (s.q0[:, i].copy() for i in range(3))
        cos_th, sin_th = ops.cos(th), ops.sin(th)
        block_stop = 0
        sigma = np.broadcast_to(s.sigma, (3,))
        noise = _NoiseStream(s.rng, sigma, s.q0.shape) if s.rng is not None else None
        dt, every, hold, bound = s.dt, s.every, s.hold, s.bound
        p = s.plant
        shape_u = (*s.q0.shape[:-1], 2)
        v: Any = 0.0
        w: Any = 0.0
        v_applied: Any = 0.0
        w_applied: Any = 0.0
        u: FloatArray = np.zeros(2)
        q_seen: Any = None
        history: collections.deque[Any] = collections.deque(maxlen=s.delay + 1)
        limited_before: FloatArray | None = None
        all_alive = True
        for k in range(s.n_steps):
            if k == block_stop:  # the next block of the reference
                true, seen = self.blocks.block(k)
                self._take(true, k)
                block_start, block_stop = k, k + len(true.v)
                ref_q = true.q
            if k % hold == 0:
                i = k - block_start
                x_r, y_r = ref_q[i, 0], ref_q[i, 1]
                if single:
                    worst = max(abs(x - x_r), abs(y - y_r))
                    if not worst <= bound:  # also catches NaN
                        self._stop(True, k, _position(worst, bound))
                        return k
                else:
                    worst_a = np.maximum(np.abs(x - x_r), np.abs(y - y_r))
                    bad = self._stop_far(worst_a, k)
                    if bad.any():
                        if not self.alive.any():
                            return k
                        # park the stopped robots (finite) where the reference is
                        x[bad], y[bad], th[bad] = x_r, y_r, ref_q[i, 2]
                        cos_th, sin_th = np.cos(th), np.sin(th)
                        all_alive = False
                q_seen = np.array((x, y, th)) if single else np.stack((x, y, th), -1)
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
                    self.controller(float(true.t[i]), q_seen, sample), dtype=np.float64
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
                else:
                    finite = np.isfinite(u).all(axis=-1)
                    if not all_alive or not finite.all():
                        bad = ~finite & self.alive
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
                if not single:
                    v, w = u[:, 0], u[:, 1]
                elif s.limits is not None:
                    v, w = u.tolist()
                v_applied = p.k_v * v + p.v_per_omega * w
                w_applied = p.k_omega * w + p.omega_per_v * v
            if k % every == 0:
                self.u[k // every] = u
                self.q_measured[k // every] = q_seen
            x, y, th, cos_th, sin_th = unicycle_rk4(
                x, y, th, cos_th, sin_th, v_applied, w_applied, dt, ops
            )
            if (k + 1) % every == 0:
                row = self.q[(k + 1) // every]
                if single:
                    row[:] = (x, y, th)
                else:
                    row[:, 0], row[:, 1], row[:, 2] = x, y, th
        # the state at t_final is checked like any sample's; its row is kept
        if s.n_steps == block_stop:  # t_final starts a block of its own
            true, _ = self.blocks.block(s.n_steps)
            self._take(true, s.n_steps)
            block_start, ref_q = s.n_steps, true.q
        x_r, y_r = ref_q[s.n_steps - block_start, 0], ref_q[s.n_steps - block_start, 1]
        if single:
            last = max(abs(x - x_r), abs(y - y_r))
            if not last <= bound:
                self._stop(True, s.n_steps, _position(last, bound))
        else:
            self._stop_far(np.maximum(np.abs(x - x_r), np.abs(y - y_r)), s.n_steps)
        return s.n_steps


_NON_FINITE = "the controller returned a non-finite input"


def _position(worst: float, bound: float) -> str:
    return f"position error {worst:.3g} m exceeds {bound:g} m (or is not finite)"
