"""A numerical nonlinear MPC (CasADi + IPOPT) on the contract ``u = ctrl(t, q, ref)``.

The "MPC" most readers mean: at every sample, an optimal-control problem over
``horizon`` periods is solved by IPOPT and its first input applied. It is here
to be compared with the closed-form Taylor-series law on the same loop
(``tsfmpc study compare``, docs/comparison.md), so it is built the way such a
controller is usually built:

* **multiple shooting**: the states at every node are decision variables,
  tied by one RK4 step of the unicycle per period (``rk4_steps`` sub-steps);
* the **cost** is the scheduled LQR's (:class:`~tsfmpc.LQRTracker`):
  ``Ts sum_k e_k' Q e_k + u_k' R u_k`` over the horizon, with the
  robot-frame error ``e`` of Eq. (3) and the input deviations
  ``u = (v - v_r cos e_theta, omega - omega_r)``, plus the LQR's
  continuous-time cost-to-go ``e_N' P e_N`` at the last node (the Riccati
  solution at the reference's ``(v_r, omega_r)`` at the horizon's end). Without
  constraints and with small errors it therefore does what the LQR does; it
  differs by its nonlinear prediction, the reference preview and the bounds;
* **bounds** on ``v``, ``omega`` and the wheel speeds from
  :class:`~tsfmpc.ActuatorLimits`, and an optional terminal box around the
  reference (``terminal_bound``);
* the NLP is built once (``casadi.nlpsol`` with the measured pose and the
  reference as parameters) and reused; every solve is **warm-started** from
  the previous solution shifted by one period;
* a solve that IPOPT does not report solved (infeasible, iteration cap,
  ``deadline`` exceeded, ...) is never applied: the controller returns the
  **fallback** command (the next input of the last solved plan while one is
  left, else the reference's feed-forward within the bounds) and flags it in
  its :attr:`NMPC.log`, with the solver's status, its iterations and the
  call's compute time.

CasADi is an optional extra (``pip install 'tsfmpc[nmpc]'``), imported when
an :class:`NMPC` is built, never by ``import tsfmpc``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._kernels import arc
from .._ops import ARRAY
from .._optional import import_optional
from .._typing import FloatArray
from .._validation import as_components, check_positive, check_positive_int
from ..models import POSE
from ..protocols import Capabilities, Reference, ReferenceSample
from ..simulation.limits import ActuatorLimits
from .baselines import lqr_cost_to_go

__all__ = ["NMPC", "SolveLog", "SolveRecord"]

#: IPOPT's return statuses that count as solved.
SOLVED = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


@dataclass(frozen=True)
class SolveRecord:
    """One solve of one robot's problem.

    Parameters
    ----------
    t : float
        The sample's time in s.
    robot : int
        The robot's index in the batch (0 for one robot).
    status : str
        IPOPT's return status (``Solve_Succeeded``, ``Infeasible_Problem_Detected``,
        ``Maximum_Iterations_Exceeded``, ``Maximum_CpuTime_Exceeded``, ...).
    iterations : int
        IPOPT iterations.
    seconds : float
        Wall-clock time of the robot's share of the call (parameters, solve,
        warm start), s.
    fallback : bool
        True when the command applied is the fallback, not the solution.
    """

    t: float
    robot: int
    status: str
    iterations: int
    seconds: float
    fallback: bool


class SolveLog:
    """The records of an :class:`NMPC`'s solves, in call order."""

    def __init__(self) -> None:
        self.records: list[SolveRecord] = []

    def __len__(self) -> int:
        """Return the number of solves recorded."""
        return len(self.records)

    def clear(self) -> None:
        """Forget every record."""
        self.records.clear()

    @property
    def seconds(self) -> FloatArray:
        """Compute time of every solve in s, shape (n,)."""
        return np.array([r.seconds for r in self.records], dtype=np.float64)

    @property
    def fallbacks(self) -> int:
        """How many solves gave the fallback command."""
        return sum(r.fallback for r in self.records)

    def statuses(self) -> dict[str, int]:
        """Return how often each solver status occurred.

        Returns
        -------
        dict of str to int
            Status to count, most frequent first.
        """
        counts: dict[str, int] = {}
        for r in self.records:
            counts[r.status] = counts.get(r.status, 0) + 1
        return dict(sorted(counts.items(), key=lambda item: -item[1]))


class NMPC:
    """Nonlinear MPC solved by IPOPT at every sample, ``u = ctrl(t, q, ref)``.

    Parameters
    ----------
    period : float
        Control period ``Ts`` in s: the length of every shooting interval, and
        the only rate the controller runs at (declared to the simulator).
    horizon : int, optional
        Shooting intervals ``N`` (the prediction spans ``N Ts``).
    reference : callable, optional
        The reference trajectory, for the preview ``reference(t + k Ts)`` over
        the horizon. None: the reference is extrapolated from the sample the
        loop passes, at constant ``(v_r, omega_r)`` (what the other
        controllers see).
    limits : ActuatorLimits, optional
        Bounds on ``v``, ``omega`` and the wheel speeds, imposed on every
        predicted input (its rate limits and mode are not used).
    q_weights, r_weights : tuple of float, optional
        Diagonals of ``Q`` for ``(e_x, e_y, e_theta)`` and ``R`` for the input
        deviations; the defaults are :class:`~tsfmpc.LQRTracker`'s.
    terminal_bound : float, optional
        If given, ``|x_N - x_r|`` and ``|y_N - y_r|`` at the last node must be at
        most this (m): a terminal region. A robot too far to reach it makes the
        problem infeasible (and the command the fallback).
    rk4_steps : int, optional
        RK4 sub-steps per shooting interval.
    max_iter : int, optional
        IPOPT's iteration cap.
    deadline : float, optional
        IPOPT's wall-clock limit per solve in s (``max_wall_time``); a solve
        that exceeds it gives the fallback. None (default): no limit, so that a
        run's commands do not depend on the machine's load.
    min_speed : float, optional
        The terminal cost is the LQR's at ``|v_r| >= min_speed`` (m/s).

    Notes
    -----
    A batch ``q (N, 3)`` is solved robot by robot, each with its own warm
    start: the cost of a call grows linearly with the robots (about 1-3 ms
    each at ``horizon = 10``, ``benchmarks/bench_nmpc.py``). The controller
    keeps state between calls (the warm starts and :attr:`log`); a call with
    another batch size, or at a time before the last call's, starts cold.

    Examples
    --------
    >>> from tsfmpc import figure_eight, simulate
    >>> ref = figure_eight()
    >>> nmpc = NMPC(period=0.05, horizon=10, reference=ref)
    >>> res = simulate(nmpc, ref, ref(0.0).q + [0.1, 0.0, 0.0], t_final=2.0, dt=1e-3)
    >>> bool(abs(res.e[-1, :2]).max() < 1e-2), nmpc.log.fallbacks
    (True, 0)
    """

    def __init__(
        self,
        period: float,
        horizon: int = 10,
        *,
        reference: Reference | None = None,
        limits: ActuatorLimits | None = None,
        q_weights: tuple[float, float, float] = (100.0, 100.0, 100.0),
        r_weights: tuple[float, float] = (1.0, 1.0),
        terminal_bound: float | None = None,
        rk4_steps: int = 1,
        max_iter: int = 100,
        deadline: float | None = None,
        min_speed: float = 0.05,
    ) -> None:
        self.period = check_positive(period, "period")
        self.horizon = check_positive_int(horizon, "horizon")
        if reference is not None and not callable(reference):
            raise TypeError(
                f"`reference` must be a reference trajectory, got {reference!r}"
            )
        self.reference = reference
        if limits is not None and not isinstance(limits, ActuatorLimits):
            raise TypeError(f"`limits` must be an ActuatorLimits, got {limits!r}")
        self.limits = limits
        self.q_weights = _positive_tuple(q_weights, "q_weights", 3)
        self.r_weights = _positive_tuple(r_weights, "r_weights", 2)
        self.terminal_bound = (
            None
            if terminal_bound is None
            else check_positive(terminal_bound, "terminal_bound")
        )
        self.rk4_steps = check_positive_int(rk4_steps, "rk4_steps")
        self.max_iter = check_positive_int(max_iter, "max_iter")
        self.deadline = (
            None if deadline is None else check_positive(deadline, "deadline")
        )
        self.min_speed = check_positive(min_speed, "min_speed")
        self.log = SolveLog()
        self._solver, self._lbg, self._ubg = self._build()
        self._warm: list[_Warm] = []
        self._last_t = -math.inf

    def __repr__(self) -> str:
        """Show the parameters that define the problem."""
        return (
            f"NMPC(period={self.period!r}, horizon={self.horizon!r}, "
            f"preview={self.reference is not None}, limits={self.limits!r}, "
            f"q_weights={self.q_weights!r}, r_weights={self.r_weights!r}, "
            f"terminal_bound={self.terminal_bound!r}, rk4_steps={self.rk4_steps!r}, "
            f"max_iter={self.max_iter!r}, deadline={self.deadline!r})"
        )

    def __getstate__(self) -> dict[str, Any]:
        """Pickle the parameters only: the solver is rebuilt where it is loaded."""
        state = dict(self.__dict__)
        for name in ("_solver", "_lbg", "_ubg", "_warm", "log", "_last_t"):
            state.pop(name)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the solver and start cold."""
        self.__dict__.update(state)
        self.log = SolveLog()
        self._solver, self._lbg, self._ubg = self._build()
        self._warm = []
        self._last_t = -math.inf

    def capabilities(self) -> Capabilities:
        """Return the declared period (the shooting interval); no reference lead."""
        return Capabilities(period=self.period)

    def largest_stable_period(self, reference: ReferenceSample) -> float | None:
        """Return None: no sampled stability bound is known for the NMPC."""
        return None

    def last_plan(self, robot: int = 0) -> tuple[FloatArray, FloatArray] | None:
        """Return robot `robot`'s last solved plan, or None before its first solve.

        Parameters
        ----------
        robot : int, optional
            The robot's index in the batch.

        Returns
        -------
        tuple of ndarray or None
            The predicted states ``(horizon + 1, 3)`` and inputs ``(horizon, 2)``.
        """
        if not 0 <= robot < len(self._warm):
            return None
        warm = self._warm[robot]
        if warm.states is None or warm.inputs is None:
            return None
        return warm.states.copy(), warm.inputs.copy()

    # -- the problem -------------------------------------------------------

    def _bounds(self) -> tuple[float, float]:
        lim = self.limits
        v_max = math.inf if lim is None or lim.v_max is None else lim.v_max
        w_max = math.inf if lim is None or lim.omega_max is None else lim.omega_max
        return v_max, w_max

    def _build(self) -> tuple[Any, FloatArray, FloatArray]:
        ca = import_optional("casadi", "nmpc", "NMPC")
        n, ts = self.horizon, self.period
        x = ca.SX.sym("x", 3, n + 1)
        u = ca.SX.sym("u", 2, n)
        # parameters: measured pose, reference poses at the nodes, reference
        # inputs over the intervals, the terminal cost matrix P (row-major)
        p_q0 = ca.SX.sym("q0", 3)
        p_qr = ca.SX.sym("qr", 3, n + 1)
        p_ur = ca.SX.sym("ur", 2, n)
        p_terminal = ca.SX.sym("P", 9)
        q_w, r_w = ca.DM(self.q_weights), ca.DM(self.r_weights)

        def error(xk: Any, rk: Any) -> Any:
            c, s = ca.cos(xk[2]), ca.sin(xk[2])
            dx, dy = rk[0] - xk[0], rk[1] - xk[1]
            return ca.vertcat(c * dx + s * dy, c * dy - s * dx, rk[2] - xk[2])

        step = _rk4_map(ca, ts / self.rk4_steps, self.rk4_steps)
        cost: Any = 0
        shooting = [x[:, 0] - p_q0]
        for k in range(n):
            e = error(x[:, k], p_qr[:, k])
            du = ca.vertcat(u[0, k] - p_ur[0, k] * ca.cos(e[2]), u[1, k] - p_ur[1, k])
            cost += ts * (ca.sum1(q_w * e**2) + ca.sum1(r_w * du**2))
            shooting.append(x[:, k + 1] - step(x[:, k], u[:, k]))
        e_n = error(x[:, n], p_qr[:, n])
        cost += ca.dot(e_n, ca.reshape(p_terminal, 3, 3).T @ e_n)
        g = [ca.vertcat(*shooting)]
        lbg = [np.zeros(3 * (n + 1))]
        ubg = [np.zeros(3 * (n + 1))]
        lim = self.limits
        if lim is not None and lim.wheel_speed_max is not None:
            # validated together by ActuatorLimits: all three are set
            radius, track, cap = lim.wheel_radius, lim.track, lim.wheel_speed_max
            assert radius is not None
            assert track is not None
            half = 0.5 * track
            for k in range(n):
                right = (u[0, k] + half * u[1, k]) / radius
                left = (u[0, k] - half * u[1, k]) / radius
                g.append(ca.vertcat(right, left))
                lbg.append(np.full(2, -cap))
                ubg.append(np.full(2, cap))
        if self.terminal_bound is not None:
            g.append(x[:2, n] - p_qr[:2, n])
            lbg.append(np.full(2, -self.terminal_bound))
            ubg.append(np.full(2, self.terminal_bound))
        options: dict[str, Any] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.max_iter,
        }
        if self.deadline is not None:
            options["ipopt.max_wall_time"] = self.deadline
        problem = {
            "x": ca.vertcat(ca.vec(x), ca.vec(u)),
            "p": ca.vertcat(p_q0, ca.vec(p_qr), ca.vec(p_ur), p_terminal),
            "f": cost,
            "g": ca.vertcat(*g),
        }
        solver = ca.nlpsol("nmpc", "ipopt", problem, options)
        return solver, np.concatenate(lbg), np.concatenate(ubg)

    # -- one call ----------------------------------------------------------

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q`: the first input of the solved plan.

        Parameters
        ----------
        t : float
            Time of the measurement in s (the preview starts there).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference at `t`: ``q (3,)`` or ``(N, 3)``, ``v``, ``omega``.

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)``; the fallback where a solve failed (flagged in
            :attr:`log`).
        """
        q = as_components(q, "q", 3, POSE)
        single = q.ndim == 1
        poses = q[None, :] if single else q
        t = float(t)
        if len(self._warm) != len(poses) or t <= self._last_t:
            self._warm = [_Warm() for _ in poses]  # a new run: start cold
        self._last_t = t
        preview = self._preview(t, ref, len(poses))
        u = np.empty((len(poses), 2))
        for i, pose in enumerate(poses):
            u[i] = self._solve_one(t, i, pose, preview(i))
        return u[0] if single else u

    def _preview(
        self, t: float, ref: ReferenceSample, robots: int
    ) -> Callable[[int], tuple[FloatArray, FloatArray]]:
        """Return the reference over the horizon, per robot: poses, inputs."""
        n, ts = self.horizon, self.period
        if self.reference is not None:
            times = t + ts * np.arange(n + 1)
            t_max = getattr(self.reference, "t_max", None)
            if t_max is not None:  # a reference that ends: held at its end
                times = np.minimum(times, float(t_max))
            ahead = self.reference(times)
            q_r = ahead.q
            u_r = np.stack((ahead.v[:-1], ahead.omega[:-1]), -1)
            return lambda i: (q_r, u_r)
        q_all = np.broadcast_to(ref.q, (robots, 3))
        v_all = np.broadcast_to(ref.v, (robots,))
        w_all = np.broadcast_to(ref.omega, (robots,))

        def extrapolated(i: int) -> tuple[FloatArray, FloatArray]:
            return _arc(q_all[i], float(v_all[i]), float(w_all[i]), ts, n)

        return extrapolated

    def _solve_one(
        self, t: float, robot: int, pose: FloatArray, preview: tuple[Any, Any]
    ) -> FloatArray:
        start = time.perf_counter()
        q_r, u_r = preview
        n = self.horizon
        q_r = q_r.copy()
        # the reference's heading, continuous along the horizon and within pi
        # of the robot's, so that the cost sees the wrapped heading error
        q_r[:, 2] = np.unwrap(q_r[:, 2])
        q_r[:, 2] -= 2.0 * np.pi * np.round((q_r[0, 2] - pose[2]) / (2.0 * np.pi))
        terminal = self._terminal_cost(float(u_r[-1, 0]), float(u_r[-1, 1]))
        params = np.concatenate((pose, q_r.ravel(), u_r.ravel(), terminal.ravel()))
        warm = self._warm[robot]
        guess = warm.guess(pose, q_r, u_r, n)
        v_max, w_max = self._bounds()
        lbx = np.concatenate(
            (np.full(3 * (n + 1), -np.inf), np.tile([-v_max, -w_max], n))
        )
        ubx = np.concatenate((np.full(3 * (n + 1), np.inf), np.tile([v_max, w_max], n)))
        solution = self._solver(
            x0=guess, p=params, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg
        )
        stats = self._solver.stats()
        status = str(stats["return_status"])
        z = np.asarray(solution["x"]).ravel()
        solved = status in SOLVED and bool(np.isfinite(z).all())
        if solved:
            plan = z[3 * (n + 1) :].reshape(n, 2)
            warm.keep(z, n)
            command = plan[0]
            if self.limits is not None:
                # IPOPT meets the bounds to its tolerance (~1e-8): exactly, here
                command = self.limits.apply(command)[0]
        else:
            command = warm.fallback(u_r[0], v_max, w_max, self.limits)
        self.log.records.append(
            SolveRecord(
                t=t,
                robot=robot,
                status=status,
                iterations=int(stats.get("iter_count", 0)),
                seconds=time.perf_counter() - start,
                fallback=not solved,
            )
        )
        return np.asarray(command, dtype=np.float64)

    def _terminal_cost(self, v_r: float, w_r: float) -> FloatArray:
        """Return the LQR's cost-to-go ``P`` of the error model at the reference."""
        if abs(v_r) < self.min_speed:
            v_r = self.min_speed if v_r >= 0.0 else -self.min_speed
        return lqr_cost_to_go(v_r, w_r, self.q_weights, self.r_weights)


class _Warm:
    """One robot's last solved plan: the warm start and the fallback's source."""

    def __init__(self) -> None:
        self.states: FloatArray | None = None  # (N + 1, 3)
        self.inputs: FloatArray | None = None  # (N, 2)
        self.used = 0  # inputs of the plan already applied

    def keep(self, z: FloatArray, n: int) -> None:
        self.states = z[: 3 * (n + 1)].reshape(n + 1, 3)
        self.inputs = z[3 * (n + 1) :].reshape(n, 2)
        self.used = 1

    def guess(
        self, pose: FloatArray, q_r: FloatArray, u_r: FloatArray, n: int
    ) -> FloatArray:
        """Return the previous plan shifted by one period, or the reference."""
        if self.states is None or self.inputs is None:
            states, inputs = q_r.copy(), u_r.copy()
        else:
            states = np.concatenate((self.states[1:], self.states[-1:]))
            inputs = np.concatenate((self.inputs[1:], self.inputs[-1:]))
            # the plan's headings follow the robot's (unwrapped) heading
            states[:, 2] += (
                2.0 * np.pi * np.round((pose[2] - states[0, 2]) / (2.0 * np.pi))
            )
        states[0] = pose
        return np.concatenate((states.ravel(), inputs.ravel()))

    def fallback(
        self,
        feed_forward: FloatArray,
        v_max: float,
        w_max: float,
        limits: ActuatorLimits | None,
    ) -> FloatArray:
        """Return the last plan's next input while one is left, else the reference's."""
        if self.inputs is not None and self.used < len(self.inputs):
            command: FloatArray = self.inputs[self.used]
            self.used += 1
            return command
        v, w = feed_forward.tolist()
        command = np.array((min(max(v, -v_max), v_max), min(max(w, -w_max), w_max)))
        if limits is None:
            return command
        limited: FloatArray = limits.apply(command)[0]  # the wheel bounds
        return limited


def _arc(
    q_r: FloatArray, v_r: float, w_r: float, ts: float, n: int
) -> tuple[FloatArray, FloatArray]:
    """Return the reference extrapolated at constant ``(v_r, omega_r)`` (an arc)."""
    tau = ts * np.arange(n + 1)
    poses = np.stack(arc(q_r[0], q_r[1], q_r[2], v_r, w_r, tau, ARRAY), -1)
    return poses, np.tile([v_r, w_r], (n, 1))


def _rk4_map(ca: Any, dt: float, steps: int) -> Any:
    """Return a CasADi function: `steps` RK4 steps of the unicycle, input held."""
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 2)

    def f(s: Any) -> Any:
        return ca.vertcat(u[0] * ca.cos(s[2]), u[0] * ca.sin(s[2]), u[1])

    s = x
    for _ in range(steps):
        k1 = f(s)
        k2 = f(s + 0.5 * dt * k1)
        k3 = f(s + 0.5 * dt * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4", [x, u], [s])


def _positive_tuple(value: Any, name: str, size: int) -> tuple[float, ...]:
    if np.ndim(value) != 1 or len(value) != size:
        raise ValueError(f"`{name}` must be {size} positive numbers, got {value!r}")
    return tuple(check_positive(v, name) for v in value)
