"""MPPI (Model Predictive Path Integral) as Nav2 runs it, on ``u = ctrl(t, q, ref)``.

Nav2's ``nav2_mppi_controller`` (ros-navigation/navigation2: ``src/optimizer.cpp``,
``src/critics/*.cpp``, ``include/nav2_mppi_controller/tools/utils.hpp``; its
defaults from ``README.md`` and the TurtleBot configuration
``nav2_bringup/params/nav2_params.yaml``). At every control period, for each
robot:

1. **sample**: ``K = batch_size`` control sequences ``U + eps`` over
   ``time_steps`` steps of ``model_dt``, ``eps ~ N(0, diag(vx_std^2,
   wz_std^2))`` from the controller's own seeded stream; the samples are not
   bounded (a bound would bias the noise's mean near ``vx_max`` and hold the
   robot below it): the constraint critic penalizes a speed beyond
   ``[vx_min, vx_max]``, and the updated sequence is bounded, as in Nav2;
2. **roll out** the unicycle under every sequence: explicit Euler as Nav2's
   ``integrateStateVelocities`` (the heading first, the position with the
   heading at the step's start), running sums over the horizon, one array
   operation for the whole batch (:func:`rollout_unicycle`);
3. **score** every rollout with the path-tracking critics (below) plus the
   control cost ``gamma sum_t U_t' Sigma^-1 eps_t`` (Nav2's
   ``updateControlSequence``);
4. **update**: ``U <- U + sum_k w_k eps_k`` with the softmax weights
   ``w_k ∝ exp(-(S_k - min S) / temperature)`` (:func:`mppi_update`), then the
   optional 9-point Savitzky-Golay smoothing of Nav2 (order 2, the four last
   applied commands before the sequence) and the bounds;
5. apply ``U_0``; when the control period equals ``model_dt`` the sequence is
   shifted by one step for the next call (Nav2's
   ``shift_control_sequence``), else it is reused as it is. A period longer
   than ``model_dt`` is refused, as Nav2 does.

The critics, with the weights and thresholds of Nav2's TurtleBot
configuration (``threshold`` is on the length of plan left, within
``prune_distance``):

* **constraint** (4.0): ``sum (max(v - vx_max, 0) + max(vx_min - v, 0)) model_dt``;
* **path follow** (5.0, plan left >= 1.4 m): distance from the rollout's end
  to the plan point ``offset_from_furthest = 5`` points beyond the furthest
  one any rollout reaches;
* **path align** (14.0, >= 0.5 m, once the furthest reached point is at
  least 20 points along): mean distance of every 4th rollout point to the
  plan point at the same travelled distance (with ``use_path_orientations``,
  off by default, the heading error to the plan's tangent there counts too);
* **path angle** (2.0, >= 0.5 m, when the plan point 4 beyond the furthest is
  more than 1.0 rad off the robot's heading): the rollout's final heading
  error to that point;
* **goal** (5.0, plan left <= 1.4 m): mean distance of the rollout to the goal;
* **goal angle** (3.0, <= 0.5 m): mean heading error to the goal's heading;
* **prefer forward** (5.0, >= 0.5 m): ``sum max(-v, 0) model_dt``.

What differs from Nav2: no costmap (the cost and obstacle critics are not
modelled), the sampled
velocities are not acceleration-limited within the rollout (``ax_max``,
``az_max``), the first element of the sequence is applied (Nav2, shifting,
sends the second, the first standing for the command already in effect; the
kinematic robot has no latency), and the goal checker (0.25 m, 0.25 rad, as
:class:`~tsfmpc.controllers.pure_pursuit.RegulatedPurePursuit`) stops the
robot at the goal, as Nav2's controller server does.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt

from .._typing import FloatArray
from .._validation import (
    as_components,
    check_not_negative,
    check_positive,
    check_positive_int,
)
from ..models import POSE
from ..protocols import Capabilities, ReferenceSample
from ._nav2 import Progress

__all__ = ["MPPI", "Critics", "mppi_update", "rollout_unicycle", "savitzky_golay"]

#: Nav2's 9-point quadratic Savitzky-Golay coefficients (``utils.hpp``).
SG_COEFFICIENTS = (
    np.array([-21.0, 14.0, 39.0, 54.0, 59.0, 54.0, 39.0, 14.0, -21.0]) / 231.0
)


def rollout_unicycle(q0: npt.ArrayLike, u: npt.ArrayLike, dt: float) -> FloatArray:
    """Return the unicycle's poses under control sequences (explicit Euler).

    ``theta_k = theta_0 + dt sum_{j<=k} omega_j`` and the position advances
    by ``v_k dt (cos, sin)(theta_{k-1})``: Nav2's
    ``integrateStateVelocities``, as cumulative sums over the horizon.

    Parameters
    ----------
    q0 : array_like, shape (..., 3)
        Start poses; broadcast against the leading axes of `u`.
    u : array_like, shape (..., T, 2)
        Control sequences ``(v, omega)`` in m/s, rad/s.
    dt : float
        Step in s.

    Returns
    -------
    ndarray, shape (..., T, 3)
        The poses after each step.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    x, y, theta = rollout_components(
        q0[..., None, 0], q0[..., None, 1], q0[..., None, 2], u[..., 0], u[..., 1], dt
    )
    return np.stack((x, y, theta), -1)


def rollout_components(
    x0: Any, y0: Any, th0: Any, v: Any, w: Any, dt: float
) -> tuple[Any, Any, Any]:
    """Return :func:`rollout_unicycle`'s ``x, y, theta`` (..., T) on components.

    `x0`, `y0`, `th0` broadcast against `v`, `w` (..., T) without their last
    axis (a trailing axis of length 1); the dtype of `v` is kept (float32
    for the controller's batches).
    """
    step = dt * v
    theta = th0 + dt * running_sum(w)
    # the heading at each step's start
    if v.shape[-1] > MAX_PRODUCT_STEPS:
        before = np.concatenate(
            (np.broadcast_to(th0, theta[..., :1].shape), theta[..., :-1]), axis=-1
        ).astype(theta.dtype)
    else:
        before = th0 + dt * (w @ prefix_sums(v.shape[-1], v.dtype)[1])
    x = x0 + running_sum(step * np.cos(before))
    y = y0 + running_sum(step * np.sin(before))
    return x, y, theta


def running_sum(a: Any, every: int = 1) -> Any:
    """Return ``cumsum(a, axis=-1)[..., every - 1 :: every]``.

    Up to :data:`MAX_PRODUCT_STEPS` steps, as a product with the triangular
    matrix of :func:`prefix_sums` (its columns every `every`); beyond, where
    the matrix would grow as T^2, by ``cumsum``.
    """
    steps = a.shape[-1]
    if steps > MAX_PRODUCT_STEPS:
        return np.cumsum(a, axis=-1)[..., every - 1 :: every]
    inclusive, _ = prefix_sums(steps, a.dtype)
    return a @ (inclusive if every == 1 else inclusive[:, every - 1 :: every])


#: Horizons up to this many steps sum by matrix products (Nav2's is 56).
MAX_PRODUCT_STEPS = 256


@lru_cache(maxsize=16)
def prefix_sums(steps: int, dtype: Any) -> tuple[Any, Any]:
    """Return the matrices whose product with a sequence is its running sum.

    ``a @ inclusive`` is ``cumsum(a, axis=-1)`` and ``a @ exclusive`` the sum
    of the elements before each (the same terms, plus zeros, summed in
    BLAS's order: equal to round-off). A matrix product runs a batch of
    sequences at BLAS's speed, where ``cumsum`` along the last axis runs
    element by element: 3-4x slower for the controller's 1000 x 56 batches
    on one core. Read-only, memoized per size and dtype.
    """
    inclusive = np.triu(np.ones((steps, steps), dtype=dtype))
    exclusive = np.triu(np.ones((steps, steps), dtype=dtype), 1)
    inclusive.flags.writeable = False
    exclusive.flags.writeable = False
    return inclusive, exclusive


def mppi_update(
    u: npt.ArrayLike,
    noise: npt.ArrayLike,
    costs: npt.ArrayLike,
    *,
    temperature: float,
    gamma: float = 0.0,
    std: npt.ArrayLike = 1.0,
) -> FloatArray:
    """Return MPPI's softmax-weighted update of a control sequence.

    ``S_k = costs_k + gamma sum_t U_t' Sigma^-1 eps_k,t`` (the control cost of
    the information-theoretic MPPI, Nav2's ``gamma``; pytorch-mppi's
    ``lambda_`` plays both roles), ``w = softmax(-(S - min S) / temperature)``
    and ``U + sum_k w_k eps_k``.

    Parameters
    ----------
    u : array_like, shape (..., T, m)
        The current sequence(s).
    noise : array_like, shape (..., K, T, m)
        The perturbations of the K samples.
    costs : array_like, shape (..., K)
        The samples' rollout costs.
    temperature : float
        Softmax temperature, positive.
    gamma : float, optional
        Weight of the control cost, >= 0.
    std : float or array_like, shape (m,), optional
        Sampling standard deviation per input (``Sigma = diag(std^2)``).

    Returns
    -------
    ndarray, shape (..., T, m)
        The updated sequence(s).
    """
    u = np.asarray(u, dtype=np.float64)
    eps = np.asarray(noise, dtype=np.float64)
    s = np.asarray(costs, dtype=np.float64)
    lam = check_positive(temperature, "temperature")
    g = check_not_negative(gamma, "gamma")
    inv_var = 1.0 / np.asarray(std, dtype=np.float64) ** 2
    out: FloatArray = softmax_update(u, eps, s, lam, g, inv_var)
    return out


def softmax_update(
    u: Any, eps: Any, costs: Any, temperature: float, gamma: float, inv_var: Any
) -> Any:
    """Return :func:`mppi_update` on checked arrays (their dtype kept)."""
    flat = eps.reshape(*eps.shape[:-2], -1)  # (..., K, T m)
    if gamma > 0.0:
        weighted = (u * inv_var).reshape(*u.shape[:-2], -1, 1)  # (..., T m, 1)
        costs = costs + gamma * (flat @ weighted.astype(flat.dtype))[..., 0]
    w = np.exp(-(costs - costs.min(axis=-1, keepdims=True)) / temperature)
    w /= w.sum(axis=-1, keepdims=True)
    step = w[..., None, :].astype(flat.dtype) @ flat  # (..., 1, T m)
    return u + step.reshape(*step.shape[:-2], *u.shape[-2:]).astype(u.dtype)


def savitzky_golay(u: npt.ArrayLike, history: npt.ArrayLike) -> FloatArray:
    """Return Nav2's 9-point Savitzky-Golay smoothing of control sequences.

    Each element but the last becomes the filter over the four before it (the
    last four applied commands before the first) and the four after it (the
    last element repeated past the end); the last is kept (``utils.hpp``).

    Parameters
    ----------
    u : array_like, shape (..., T, m)
        Sequences, ``T >= 21`` (shorter ones are returned as they are, as in
        Nav2).
    history : array_like, shape (..., 4, m)
        The last four applied commands, oldest first.

    Returns
    -------
    ndarray, shape (..., T, m)
        The smoothed sequences.
    """
    u = np.asarray(u, dtype=np.float64)
    n = u.shape[-2] - 1
    if n < 20:
        return np.array(u)
    hist = np.broadcast_to(
        np.asarray(history, dtype=np.float64), (*u.shape[:-2], 4, u.shape[-1])
    )
    tail = np.repeat(u[..., -1:, :], 4, axis=-2)
    padded = np.concatenate((hist, u, tail), axis=-2)  # (..., T + 8, m)
    out: FloatArray = u.copy()
    out[..., :n, :] = _sg_matrix(n) @ padded
    return out


@lru_cache(maxsize=8)
def _sg_matrix(n: int) -> FloatArray:
    """Return the (n, n + 9) matrix of the 9-point filter on a padded sequence."""
    matrix = np.zeros((n, n + 9))
    for i in range(n):
        matrix[i, i : i + 9] = SG_COEFFICIENTS
    matrix.flags.writeable = False
    return matrix


@dataclass(frozen=True, kw_only=True)
class Critics:
    """The path-tracking critics' weights and parameters (Nav2's TurtleBot values).

    Parameters
    ----------
    constraint_weight : float, optional
        ConstraintCritic ``cost_weight`` (4.0).
    path_follow_weight : float, optional
        PathFollowCritic ``cost_weight`` (5.0).
    path_follow_offset : int, optional
        Its ``offset_from_furthest`` in plan points (5).
    path_follow_threshold : float, optional
        Plan left (m) above which it acts (1.4).
    path_align_weight : float, optional
        PathAlignCritic ``cost_weight`` (14.0).
    path_align_offset : int, optional
        Furthest reached plan point below which it does not act (20).
    path_align_step : int, optional
        Its ``trajectory_point_step`` (4).
    path_align_threshold : float, optional
        Plan left (m) above which it acts (0.5).
    path_align_orientations : bool, optional
        Its ``use_path_orientations`` (False): the distance of a rollout
        point to its plan point also counts the heading error to the plan's
        tangent there, ``sqrt(dx^2 + dy^2 + dyaw^2)`` (Nav2's option for
        plans the robot can follow exactly).
    path_angle_weight : float, optional
        PathAngleCritic ``cost_weight`` (2.0).
    path_angle_offset : int, optional
        Its ``offset_from_furthest`` (4).
    path_angle_threshold : float, optional
        Plan left (m) above which it acts (0.5).
    path_angle_max_angle : float, optional
        Its ``max_angle_to_furthest`` in rad (1.0).
    goal_weight : float, optional
        GoalCritic ``cost_weight`` (5.0).
    goal_threshold : float, optional
        Plan left (m) below which it acts (1.4).
    goal_angle_weight : float, optional
        GoalAngleCritic ``cost_weight`` (3.0).
    goal_angle_threshold : float, optional
        Plan left (m) below which it acts (0.5).
    prefer_forward_weight : float, optional
        PreferForwardCritic ``cost_weight`` (5.0).
    prefer_forward_threshold : float, optional
        Plan left (m) above which it acts (0.5).
    """

    constraint_weight: float = 4.0
    path_follow_weight: float = 5.0
    path_follow_offset: int = 5
    path_follow_threshold: float = 1.4
    path_align_weight: float = 14.0
    path_align_offset: int = 20
    path_align_step: int = 4
    path_align_threshold: float = 0.5
    path_align_orientations: bool = False
    path_angle_weight: float = 2.0
    path_angle_offset: int = 4
    path_angle_threshold: float = 0.5
    path_angle_max_angle: float = 1.0
    goal_weight: float = 5.0
    goal_threshold: float = 1.4
    goal_angle_weight: float = 3.0
    goal_angle_threshold: float = 0.5
    prefer_forward_weight: float = 5.0
    prefer_forward_threshold: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "path_align_orientations":
                if not isinstance(value, bool):
                    raise TypeError(f"`{f.name}` must be a bool, got {value!r}")
                continue
            if f.name.endswith(("_offset", "_step")):
                checked: float | int = check_positive_int(value, f.name)
            else:
                checked = check_not_negative(value, f.name)
            object.__setattr__(self, f.name, checked)

    def score(
        self,
        rollout: tuple[Any, Any, Any],
        v: Any,
        heading: FloatArray,
        plan: Any,
        plan_left: FloatArray,
        goal_heading: float,
        dt: float,
        v_bounds: tuple[float, float],
    ) -> Any:
        """Return the critics' cost of every rollout.

        Positions are relative to each robot (its position at the origin).

        Parameters
        ----------
        rollout : tuple of ndarray, each shape (N, K, T)
            The rollouts' ``x``, ``y``, ``theta``.
        v : ndarray, shape (N, K, T)
            Their linear speeds (the critics read no other input).
        heading : ndarray, shape (N,)
            The robots' headings, rad.
        plan : ndarray, shape (N, M, 2) or (N, M, 3)
            Each robot's plan ahead from its closest point, at the plan's
            resolution (the goal repeated past the end); a third column, the
            tangent's heading in rad, is read by the path-align critic when
            ``path_align_orientations``.
        plan_left : ndarray, shape (N,)
            Length of the plan ahead (m, at most the prune distance).
        goal_heading : float
            The heading at the plan's end, rad.
        dt : float
            The rollouts' step, s.
        v_bounds : tuple of float
            ``(vx_min, vx_max)`` for the constraint critic, m/s.

        Returns
        -------
        ndarray, shape (N, K)
            The cost of every rollout.
        """
        x, y, th = rollout
        n = x.shape[0]
        m = plan.shape[1]
        rows = np.arange(n)
        # max(v - vx_max, 0) + max(vx_min - v, 0), one of them zero
        mid, half = 0.5 * (v_bounds[1] + v_bounds[0]), 0.5 * (v_bounds[1] - v_bounds[0])
        beyond = np.maximum(np.abs(v - mid) - half, 0.0)
        costs = self.constraint_weight * dt * beyond.sum(-1)
        px, py = plan[..., 0], plan[..., 1]  # (N, M)
        ex, ey = x[..., -1], y[..., -1]  # (N, K)
        seg = np.hypot(np.diff(px, axis=1), np.diff(py, axis=1))
        plan_s = np.concatenate((np.zeros((n, 1), seg.dtype), np.cumsum(seg, 1)), 1)
        # the furthest plan point any rollout reaches (findPathFurthestReachedPoint):
        # for each, the closest point among those its travelled length can reach
        travelled = np.abs(v) * dt  # explicit Euler: each step moves |v| dt
        reach = np.minimum(_rowwise_searchsorted(plan_s, travelled.sum(-1)), m - 1)
        top = int(reach.max()) + 1  # no rollout reaches a point beyond
        dx = ex[..., None] - px[:, None, :top]
        dy = ey[..., None] - py[:, None, :top]
        d2 = np.where(np.arange(top) <= reach[..., None], dx * dx + dy * dy, np.inf)
        furthest = np.argmin(d2, axis=-1).max(axis=1)  # (N,)

        follow = plan_left >= self.path_follow_threshold
        if follow.any() and self.path_follow_weight > 0.0:
            j = np.minimum(furthest + self.path_follow_offset, m - 1)
            d = np.hypot(ex - px[rows, j][:, None], ey - py[rows, j][:, None])
            costs += np.where(follow[:, None], self.path_follow_weight * d, 0.0)

        align = (plan_left >= self.path_align_threshold) & (
            furthest >= self.path_align_offset
        )
        if align.any() and self.path_align_weight > 0.0:
            step = self.path_align_step
            cum = running_sum(travelled, every=step)  # (N, K, P)
            j = _rowwise_nearest(plan_s, cum)
            j = np.minimum(j, np.maximum(furthest - 1, 0)[:, None, None])
            r = rows[:, None, None]
            sq = (x[..., step - 1 :: step] - px[r, j]) ** 2 + (
                y[..., step - 1 :: step] - py[r, j]
            ) ** 2
            if self.path_align_orientations:
                sq = sq + _angle_off(th[..., step - 1 :: step] - plan[r, j, 2]) ** 2
            d = np.sqrt(sq).mean(-1)
            costs += np.where(align[:, None], self.path_align_weight * d, 0.0)

        angle_on = plan_left >= self.path_angle_threshold
        if angle_on.any() and self.path_angle_weight > 0.0:
            j = np.minimum(furthest + self.path_angle_offset, m - 1)
            tx, ty = px[rows, j], py[rows, j]
            off = np.abs(_angle_off(np.arctan2(ty, tx) - heading))
            on = angle_on & (off >= self.path_angle_max_angle)
            to_target = np.arctan2(ty[:, None] - ey, tx[:, None] - ex)
            err = np.abs(_angle_off(to_target - th[..., -1]))
            costs += np.where(on[:, None], self.path_angle_weight * err, 0.0)

        goal_on = plan_left <= self.goal_threshold
        if goal_on.any() and self.goal_weight > 0.0:
            gx, gy = px[:, -1, None, None], py[:, -1, None, None]
            d = np.hypot(x - gx, y - gy).mean(-1)
            costs += np.where(goal_on[:, None], self.goal_weight * d, 0.0)

        goal_angle_on = plan_left <= self.goal_angle_threshold
        if goal_angle_on.any() and self.goal_angle_weight > 0.0:
            err = np.abs(_angle_off(th - goal_heading)).mean(-1)
            costs += np.where(goal_angle_on[:, None], self.goal_angle_weight * err, 0.0)

        forward_on = plan_left >= self.prefer_forward_threshold
        if forward_on.any() and self.prefer_forward_weight > 0.0:
            back = dt * np.maximum(-v, 0.0).sum(-1)
            costs += np.where(
                forward_on[:, None], self.prefer_forward_weight * back, 0.0
            )
        return costs


def _angle_off(a: Any) -> Any:
    """Return `a` wrapped to [-pi, pi] in its own dtype (the critics' errors).

    The critics read its magnitude or square, the same at either end of the
    interval, so the nearest multiple of 2 pi is taken away without the
    checks and float64 of :func:`~tsfmpc.angles.wrap_angle`.
    """
    return a - (2.0 * np.pi) * np.rint(a * (0.5 / np.pi))


class MPPI:
    """Nav2's MPPI path follower, ``u = ctrl(t, q, ref)``.

    Parameters
    ----------
    period : float
        Control period in s, at most `model_dt` (20 Hz: 0.05 s, Nav2's
        default ``controller_frequency``); declared to the simulator.
    time_steps : int, optional
        Steps of the horizon (56).
    model_dt : float, optional
        Step of the rollouts in s (0.05).
    batch_size : int, optional
        Samples per robot and call (2000 in Nav2's TurtleBot configuration;
        its code's default is 1000).
    iteration_count : int, optional
        Updates per call (1).
    temperature : float, optional
        Softmax temperature (0.3).
    gamma : float, optional
        Weight of the control cost (0.015).
    vx_std, wz_std : float, optional
        Sampling standard deviations, m/s and rad/s (0.2, 0.4).
    vx_max, vx_min : float, optional
        Speed bounds in m/s (0.5, -0.35).
    wz_max : float, optional
        Turn-rate bound in rad/s (1.9).
    smoothing : bool, optional
        Nav2's Savitzky-Golay smoothing of the sequence (True).
    critics : Critics, optional
        The critics' weights (Nav2's TurtleBot configuration by default).
    prune_distance : float, optional
        Length of the plan ahead of the robot the critics see, m (2.0).
    xy_goal_tolerance, yaw_goal_tolerance : float, optional
        The goal checker's tolerances, m and rad (0.25, 0.25).
    path_length_tolerance : float, optional
        The goal checker counts the goal only with at most this much path
        left, m (1.0, ``nav2_bringup/params/nav2_params.yaml``).
    max_robot_pose_search_dist : float, optional
        Window ahead of the last closest point for the next one, m (1.5).
    path_resolution : float, optional
        Spacing of the plan's points, m (0.05).
    rng : int or numpy.random.SeedSequence, optional
        Seed of the sampling noise. Every :meth:`reset` restarts the stream,
        and robot ``i`` of a batch draws from child ``i`` of the seed, so its
        run is that of a single robot whatever the batch.

    Notes
    -----
    One call for N robots costs ``N K T`` rollout steps (one robot's MPPI is
    K samples; N robots N x K). Its sums over the horizon are matrix products
    (numpy's BLAS): in a process that shares the cores with others, give BLAS
    one thread (``OPENBLAS_NUM_THREADS=1`` before Python starts; the
    library's worker processes set it themselves), or the threads of the
    processes contend. The controller keeps state between calls (the
    warm-started sequences, the noise streams, the progress along the path);
    :meth:`reset` reads the path and clears it; a call with another number of
    robots restarts them.
    """

    def __init__(
        self,
        period: float,
        *,
        time_steps: int = 56,
        model_dt: float = 0.05,
        batch_size: int = 2000,
        iteration_count: int = 1,
        temperature: float = 0.3,
        gamma: float = 0.015,
        vx_std: float = 0.2,
        wz_std: float = 0.4,
        vx_max: float = 0.5,
        vx_min: float = -0.35,
        wz_max: float = 1.9,
        smoothing: bool = True,
        critics: Critics | None = None,
        prune_distance: float = 2.0,
        xy_goal_tolerance: float = 0.25,
        yaw_goal_tolerance: float = 0.25,
        path_length_tolerance: float = 1.0,
        max_robot_pose_search_dist: float = 1.5,
        path_resolution: float = 0.05,
        rng: int | np.random.SeedSequence = 0,
    ) -> None:
        self.period = check_positive(period, "period")
        self.model_dt = check_positive(model_dt, "model_dt")
        if self.period > self.model_dt * (1.0 + 1e-9):
            raise ValueError(
                f"`period` must be <= `model_dt` = {self.model_dt} s (Nav2 refuses a "
                f"controller period longer than the model's step), got {self.period}"
            )
        self.time_steps = check_positive_int(time_steps, "time_steps")
        self.batch_size = check_positive_int(batch_size, "batch_size")
        self.iteration_count = check_positive_int(iteration_count, "iteration_count")
        self.temperature = check_positive(temperature, "temperature")
        self.gamma = check_not_negative(gamma, "gamma")
        self.vx_std = check_positive(vx_std, "vx_std")
        self.wz_std = check_positive(wz_std, "wz_std")
        self.vx_max = check_positive(vx_max, "vx_max")
        self.vx_min = float(vx_min)
        if not (np.isfinite(self.vx_min) and self.vx_min < self.vx_max):
            raise ValueError(f"`vx_min` must be finite and < `vx_max`, got {vx_min!r}")
        self.wz_max = check_positive(wz_max, "wz_max")
        if not isinstance(smoothing, bool):
            raise TypeError(f"`smoothing` must be a bool, got {smoothing!r}")
        self.smoothing = smoothing
        if critics is not None and not isinstance(critics, Critics):
            raise TypeError(f"`critics` must be a Critics, got {critics!r}")
        self.critics = Critics() if critics is None else critics
        self.prune_distance = check_positive(prune_distance, "prune_distance")
        self.path_resolution = check_positive(path_resolution, "path_resolution")
        if isinstance(rng, (bool, np.random.Generator)) or not isinstance(
            rng, (int, np.integer, np.random.SeedSequence)
        ):
            raise TypeError(
                "`rng` must be an int seed or a SeedSequence (the stream restarts "
                f"at every reset), got {rng!r}"
            )
        self.rng = rng
        self._shift = abs(self.period - self.model_dt) <= 1e-9 * self.model_dt
        self._progress = Progress(
            self.path_resolution,
            check_positive(max_robot_pose_search_dist, "max_robot_pose_search_dist"),
            check_positive(xy_goal_tolerance, "xy_goal_tolerance"),
            check_positive(yaw_goal_tolerance, "yaw_goal_tolerance"),
            check_positive(path_length_tolerance, "path_length_tolerance"),
        )
        self._clear()

    def __repr__(self) -> str:
        """Show the sampling and horizon."""
        return (
            f"MPPI(period={self.period!r}, time_steps={self.time_steps!r}, "
            f"model_dt={self.model_dt!r}, batch_size={self.batch_size!r}, "
            f"temperature={self.temperature!r}, gamma={self.gamma!r}, "
            f"vx_max={self.vx_max!r}, wz_max={self.wz_max!r})"
        )

    def _clear(self) -> None:
        self._u = np.zeros((0, self.time_steps, 2))
        self._history = np.zeros((0, 4, 2))
        self._streams: list[np.random.Generator] = []
        self._eps = np.zeros((0, self.batch_size, self.time_steps, 2), np.float32)

    def capabilities(self) -> Capabilities:
        """Return the declared period."""
        return Capabilities(period=self.period)

    def reset(self, reference: Any) -> None:
        """Read the path from `reference`; restart the sequences and the noise.

        Parameters
        ----------
        reference : callable
            The reference whose path (``reference(t)`` over ``[0, t_max]``) is
            followed; its timing is not used.
        """
        self._progress.reset(reference)
        self._clear()

    @property
    def sequence(self) -> FloatArray:
        """The warm-start sequences, shape (N, time_steps, 2) (a copy)."""
        return self._u.astype(np.float64)

    def __call__(self, t: float, q: npt.ArrayLike, ref: ReferenceSample) -> FloatArray:
        """Return the input for pose(s) `q` following the path.

        Parameters
        ----------
        t : float
            Time in s (unused: a path follower has no clock).
        q : array_like, shape (3,) or (N, 3)
            Measured pose(s).
        ref : ReferenceSample
            The reference sample (unused: the path was read by :meth:`reset`).

        Returns
        -------
        ndarray, shape (2,) or (N, 2)
            Input ``(v, omega)``.
        """
        q = as_components(q, "q", 3, POSE)
        one = q.ndim == 1
        u = self._command(q.reshape(-1, 3))
        return u[0] if one else u

    def noise(self, n: int) -> FloatArray:
        """Draw the next standard-normal samples, shape (n, K, T, 2).

        Parameters
        ----------
        n : int
            Robots (the streams of robots ``0..n-1``).

        Returns
        -------
        ndarray, shape (n, batch_size, time_steps, 2)
            Unscaled ``N(0, 1)`` draws, float32 (the controller's batches are
            float32, as Nav2's).
        """
        if not 0 <= n <= len(self._streams):
            raise ValueError(
                f"`n` must be at most the {len(self._streams)} robots whose streams "
                f"the last call started, got {n}"
            )
        out: FloatArray = self._draw(
            np.empty((n, self.batch_size, self.time_steps, 2), dtype=np.float32)
        )
        return out

    def _draw(self, out: Any) -> Any:
        """Fill `out` (n, K, T, 2) with the next draws of robots ``0..n-1``."""
        for g, robot in zip(self._streams[: len(out)], out, strict=True):
            g.standard_normal(dtype=np.float32, out=robot)
        return out

    def _command(self, q: FloatArray) -> FloatArray:
        n = len(q)
        progress = self._progress
        if not progress.started(n) or len(self._u) != n:
            seed = (
                self.rng
                if isinstance(self.rng, np.random.SeedSequence)
                else np.random.SeedSequence(int(self.rng))
            )
            self._streams = [np.random.default_rng(s) for s in seed.spawn(n)]
            self._u = np.zeros((n, self.time_steps, 2), dtype=np.float32)
            self._history = np.zeros((n, 4, 2), dtype=np.float32)
            # the draws of one call, reused by the next
            self._eps = np.empty(
                (n, self.batch_size, self.time_steps, 2), dtype=np.float32
            )
        path = progress.path
        proj = progress.update(q)
        m = round(self.prune_distance / self.path_resolution) + 1
        ahead = proj.s[:, None] + self.path_resolution * np.arange(m)
        points, tangent = path.point_at(ahead)  # the goal repeated past the end
        points = points - q[:, None, :2]  # relative to the robot
        if self.critics.path_align_orientations:
            plan = np.concatenate((points, tangent[..., None]), -1).astype(np.float32)
        else:
            plan = points.astype(np.float32)
        plan_left = np.minimum(path.length - proj.s, self.prune_distance)
        f32 = np.float32
        std = np.array([self.vx_std, self.wz_std], dtype=f32)
        low = np.array([self.vx_min, -self.wz_max], dtype=f32)
        high = np.array([self.vx_max, self.wz_max], dtype=f32)
        zero = np.zeros((n, 1, 1), dtype=f32)
        th0 = q[:, 2].astype(f32)[:, None, None]
        u = self._u
        for _ in range(self.iteration_count):
            z = self._draw(self._eps)  # N(0, 1); eps = std z
            # each input's samples contiguous: the rollout and critics read them
            v = u[:, None, :, 0] + std[0] * z[..., 0]
            w = u[:, None, :, 1] + std[1] * z[..., 1]
            rollout = rollout_components(zero, zero, th0, v, w, self.model_dt)
            costs = self.critics.score(
                rollout,
                v,
                q[:, 2],
                plan,
                plan_left,
                path.goal_heading,
                self.model_dt,
                (self.vx_min, self.vx_max),
            )
            # the update in units of std: U + sum w eps = std (U/std + sum w z),
            # and the control cost U' Sigma^-1 eps = (U/std)' z
            u = std * softmax_update(
                u / std, z, costs, self.temperature, self.gamma, 1.0
            )
            if self.smoothing:
                u = savitzky_golay(u, self._history).astype(f32)
            u = np.clip(u, low, high)
        command = u[:, 0].astype(np.float64)
        _, done = progress.check_goal(q)
        command[done] = 0.0
        self._history = np.concatenate(
            (self._history[:, 1:], command[:, None].astype(np.float32)), axis=1
        )
        if self._shift:
            u = np.concatenate((u[:, 1:], u[:, -1:]), axis=1)
        self._u = u
        return command


def _rowwise_searchsorted(grid: Any, values: Any) -> Any:
    """Return ``searchsorted(grid[i], values[i])`` for every row ``i``.

    `grid` (N, M) has sorted rows; `values` (N, ...).
    """
    return np.stack([np.searchsorted(g, v) for g, v in zip(grid, values, strict=True)])


def _rowwise_nearest(grid: Any, values: Any) -> Any:
    """Return the index of the nearest value of each row of `grid` to `values`."""
    m = grid.shape[1]
    nearest = []
    for g, v in zip(grid, values, strict=True):
        j = np.clip(np.searchsorted(g, v), 1, m - 1)
        nearest.append(np.where(v - g[j - 1] <= g[j] - v, j - 1, j))
    return np.stack(nearest)
