"""MPPI: the update's limit on a linear-quadratic problem, its parts, the controller."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from tsfmpc import TURTLEBOT3_BURGER, feasible_path, simulate
from tsfmpc.controllers import MPPI
from tsfmpc.controllers.mppi import (
    Critics,
    mppi_update,
    rollout_unicycle,
    savitzky_golay,
)
from tsfmpc.polyline import polyline_from_reference
from tsfmpc.studies.nav2 import HeldAtEnd

# A discretized double integrator (Ts = 0.1 s), its LQR, and a horizon of T
# steps whose terminal cost is the Riccati solution: the finite-horizon
# optimum's first input is then the infinite-horizon LQR input -K x0 exactly.
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q = np.diag([1.0, 0.1])
R = np.array([[0.01]])
T = 3
P = solve_discrete_are(A, B, Q, R)
K_LQR = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
X0 = np.array([1.0, -0.5])


def _lq_matrices() -> tuple[np.ndarray, np.ndarray, float]:
    """Return H, g, c with J(z) = z' H z + 2 g' z + c for z = vec(U), (T,)."""
    n = 2
    phi = np.zeros((n * (T + 1), n))
    gamma = np.zeros((n * (T + 1), T))
    x_a = np.eye(n)
    for k in range(T + 1):
        phi[n * k : n * (k + 1)] = x_a
        x_a = A @ x_a
        for j in range(k):
            gamma[n * k : n * (k + 1), j] = (np.linalg.matrix_power(A, k - 1 - j) @ B)[
                :, 0
            ]
    weights = np.zeros((n * (T + 1), n * (T + 1)))
    for k in range(T):
        weights[n * k : n * (k + 1), n * k : n * (k + 1)] = Q
    weights[n * T :, n * T :] = P
    h = gamma.T @ weights @ gamma + R[0, 0] * np.eye(T)
    g = gamma.T @ weights @ phi @ X0
    c = float(X0 @ phi.T @ weights @ phi @ X0)
    return h, g, c


def _costs(z: np.ndarray) -> np.ndarray:
    """Return the LQ cost of every sample `z` (K, T, 1) by rolling the system out."""
    x = np.broadcast_to(X0, (len(z), 2)).copy()
    cost = np.zeros(len(z))
    for k in range(T):
        cost += np.einsum("ki,ij,kj->k", x, Q, x) + R[0, 0] * z[:, k, 0] ** 2
        x = x @ A.T + z[:, k, :] @ B.T
    return cost + np.einsum("ki,ij,kj->k", x, P, x)


def _tilted(u: np.ndarray, lam: float, gamma: float, sigma: float) -> np.ndarray:
    """Return the exact K -> infinity update (N(u, sigma^2) tilted by exp(-S/lam)).

    With S(z) = J(z) + gamma u' Sigma^-1 (z - u), the tilted density is Gaussian
    with precision Sigma^-1 + 2H/lam and mean solving
    (Sigma^-1 + 2H/lam) z = Sigma^-1 u - 2g/lam - gamma Sigma^-1 u / lam.
    """
    h, g, _ = _lq_matrices()
    s_inv = np.eye(T) / sigma**2
    precision = s_inv + 2.0 * h / lam
    rhs = s_inv @ u - 2.0 * g / lam - gamma * s_inv @ u / lam
    return np.linalg.solve(precision, rhs)


def _tolerance(costs: np.ndarray, lam: float, sigma: float, extra: float) -> float:
    """Five standard errors of the self-normalized estimate of the tilted mean.

    Its variance is about Var_tilted / K_eff, K_eff = 1 / sum w^2 of the
    weights the samples actually got; Var_tilted is the largest variance of
    the tilted Gaussian. `extra` multiplies the variance (the iteration's
    accumulation of noise, below).
    """
    h, _, _ = _lq_matrices()
    post = np.linalg.inv(np.eye(T) / sigma**2 + 2.0 * h / lam)
    w = np.exp(-(costs - costs.min()) / lam)
    w /= w.sum()
    k_eff = 1.0 / np.sum(w**2)
    return 5.0 * float(np.sqrt(np.max(np.diag(post)) * extra / k_eff))


@pytest.mark.parametrize("gamma", [0.0, 0.5])
def test_one_update_is_the_tilted_mean(gamma: float) -> None:
    """With K samples the update is the exact tilted Gaussian mean to ~1/sqrt(K_eff)."""
    rng = np.random.default_rng(3)
    lam, sigma, k = 1.0, 1.0, 40_000
    u = np.array([[0.3], [-0.2], [0.1]])
    eps = sigma * rng.standard_normal((k, T, 1))
    costs = _costs(u + eps)
    new = mppi_update(u, eps, costs, temperature=lam, gamma=gamma, std=sigma)
    # mppi_update adds the control cost itself; the tolerance uses the costs
    # the weights saw
    seen = costs + gamma * np.einsum("ktm,tm->k", eps / sigma**2, u)
    expected = _tilted(u[:, 0], lam, gamma, sigma)
    tol = _tolerance(seen, lam, sigma, 1.0)
    np.testing.assert_allclose(new[:, 0], expected, atol=tol)
    assert tol < 0.05  # the check is sharp: K_eff is in the thousands


def test_iterated_updates_reach_the_lqr_input() -> None:
    """Many samples, iterated from U = 0, bring U_0 to the LQR input -K x0.

    Without the control cost the iteration's fixed point is the minimizer of
    J, whose first element is the LQR input (terminal cost = Riccati P). The
    error contracts by a = rho((I + 2 Sigma H / lam)^-1) per update and the
    noise of each adds up to Var / (1 - a^2): the tolerance is derived from
    the sample count through K_eff, with that factor.
    """
    rng = np.random.default_rng(11)
    lam, sigma, k = 0.05, 0.6, 20_000
    h, _, _ = _lq_matrices()
    a = np.max(
        np.abs(np.linalg.eigvals(np.linalg.inv(np.eye(T) + 2 * sigma**2 * h / lam)))
    )
    assert a < 0.88  # 0.870 for these weights
    u = np.zeros((T, 1))
    # a^80 < 2e-5: the start's error (5.3, the LQR input) contracts to 1e-4,
    # a small fraction of the tolerance below
    for _ in range(80):
        eps = sigma * rng.standard_normal((k, T, 1))
        costs = _costs(u + eps)
        u = mppi_update(u, eps, costs, temperature=lam, std=sigma)
    u_lqr = float(-(K_LQR @ X0)[0])
    tol = _tolerance(costs, lam, sigma, 1.0 / (1.0 - a**2))
    assert abs(u[0, 0] - u_lqr) < tol, (u[0, 0], u_lqr, tol)
    assert tol < 0.02 * abs(u_lqr)  # sharp enough to mean something


def test_rollout_is_nav2s_euler_loop() -> None:
    """The cumulative-sum rollout equals Nav2's step-by-step Euler integration."""
    rng = np.random.default_rng(0)
    q0 = np.array([0.3, -0.2, 0.7])
    u = rng.normal(size=(5, 12, 2))
    dt = 0.05
    got = rollout_unicycle(q0, u, dt)
    for b in range(5):
        x, y, th = q0
        for k in range(12):
            th_before = th
            th = th + u[b, k, 1] * dt  # integrateStateVelocities: yaw first
            x += u[b, k, 0] * np.cos(th_before) * dt
            y += u[b, k, 0] * np.sin(th_before) * dt
            np.testing.assert_allclose(got[b, k], [x, y, th], rtol=0, atol=1e-12)


@pytest.mark.parametrize("steps", [56, 300])
def test_the_running_sums_are_cumsum(steps: int) -> None:
    """Matrix-product sums (Nav2's 56 steps) and cumsum (a long horizon) agree."""
    from tsfmpc.controllers.mppi import MAX_PRODUCT_STEPS, prefix_sums

    rng = np.random.default_rng(4)
    a = rng.normal(size=(7, steps))
    if steps <= MAX_PRODUCT_STEPS:
        inclusive, exclusive = prefix_sums(steps, a.dtype)
        np.testing.assert_allclose(a @ inclusive, np.cumsum(a, -1), atol=1e-12)
        np.testing.assert_allclose(
            (a @ exclusive)[:, 1:], np.cumsum(a, -1)[:, :-1], atol=1e-12
        )
        np.testing.assert_array_equal((a @ exclusive)[:, 0], 0.0)
    # the rollout either way is Nav2's loop (test above for 12 steps)
    u = rng.normal(size=(3, steps, 2)) * [0.2, 0.5]
    got = rollout_unicycle([0.1, 0.2, 0.3], u, 0.05)
    th = 0.3 + 0.05 * np.cumsum(u[..., 1], -1)
    before = np.concatenate((np.full((3, 1), 0.3), th[:, :-1]), -1)
    x = 0.1 + np.cumsum(0.05 * u[..., 0] * np.cos(before), -1)
    np.testing.assert_allclose(got[..., 0], x, atol=1e-12)
    np.testing.assert_allclose(got[..., 2], th, atol=1e-12)


def test_noise_refuses_more_robots_than_its_streams() -> None:
    ctrl = MPPI(0.05, batch_size=8, rng=1)
    ctrl.reset(_straight())
    with pytest.raises(ValueError, match="`n` must be at most the 0 robots"):
        ctrl.noise(1)
    ctrl(0.0, np.zeros(3), None)  # type: ignore[arg-type]
    assert ctrl.noise(1).shape == (1, 8, 56, 2)


def test_savitzky_golay_keeps_quadratics() -> None:
    """A quadratic sequence (history included) passes the 9-point filter unchanged."""
    k = np.arange(-4, 30, dtype=float)
    quad = 0.01 * k**2 - 0.2 * k + 1.0
    seq = np.stack((quad, -quad), -1)
    out = savitzky_golay(seq[4:], seq[:4])
    # the last four points see the repeated end, not the quadratic; the last
    # is kept as it is
    np.testing.assert_allclose(out[:-5], seq[4:-5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[-1], seq[-1], rtol=0, atol=0)


def _straight() -> object:
    return feasible_path(
        [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], TURTLEBOT3_BURGER, accel_max=0.5
    )


def test_batch_robot_zero_is_the_single_robot() -> None:
    """Robot 0 of a batch draws the seed's child 0: its commands are one robot's."""
    ref = _straight()
    q = np.array([[0.1, 0.05, 0.1], [0.3, -0.1, -0.2]])
    single, batch = MPPI(0.05, batch_size=64, rng=5), MPPI(0.05, batch_size=64, rng=5)
    single.reset(ref)
    batch.reset(ref)
    for _ in range(3):
        u1 = single(0.0, q[0], None)  # type: ignore[arg-type]
        u2 = batch(0.0, q, None)  # type: ignore[arg-type]
        # float32 batches: the same operations on the same numbers
        np.testing.assert_allclose(u2[0], u1, rtol=0, atol=1e-6)


def test_reset_restarts_the_noise_and_the_warm_start() -> None:
    """Two runs separated by reset give the same commands."""
    ref = _straight()
    ctrl = MPPI(0.05, batch_size=32, rng=1)
    runs = []
    for _ in range(2):
        ctrl.reset(ref)
        runs.append([ctrl(0.0, np.array([0.0, 0.1, 0.0]), None) for _ in range(3)])  # type: ignore[arg-type]
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


def test_refusals() -> None:
    """No path, a period above model_dt, a Generator as rng: refused by name."""
    with pytest.raises(ValueError, match="reset"):
        MPPI(0.05)(0.0, np.zeros(3), None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`period` must be <= `model_dt`"):
        MPPI(0.1)
    with pytest.raises(TypeError, match="`rng` must be an int seed"):
        MPPI(0.05, rng=np.random.default_rng(0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`goal_weight`"):
        Critics(goal_weight=-1.0)


def test_path_align_orientations_count_the_heading_error() -> None:
    """Nav2's ``use_path_orientations``: on the path, a wrong heading costs."""
    n_pts, steps = 41, 34
    s = 0.05 * np.arange(n_pts)
    plan = np.stack((s, np.zeros(n_pts), np.zeros(n_pts)), -1)[None]  # along x
    # 1 m/s: every 4th rollout point (the critic's step) lands on a plan point
    v = np.full((1, 2, steps), 1.0)
    x = np.cumsum(0.05 * v, axis=-1)  # both rollouts drive the path itself
    th = np.zeros_like(x)
    th[0, 1] = 0.5  # the second one crabbing: on the path, heading 0.5 rad off
    args = (np.zeros(1), plan, np.array([2.0]), 0.0, 0.05, (-0.35, 0.2))
    only = {"path_follow_weight": 0.0, "path_angle_weight": 0.0}
    plain = Critics(path_align_offset=8, prefer_forward_weight=0.0, **only)
    turned = Critics(
        path_align_offset=8,
        path_align_orientations=True,
        prefer_forward_weight=0.0,
        **only,
    )
    c_plain = plain.score((x, np.zeros_like(x), th), v, *args)
    c_turned = turned.score((x, np.zeros_like(x), th), v, *args)
    np.testing.assert_allclose(c_plain[0, 0], c_plain[0, 1])  # positions only
    np.testing.assert_allclose(c_turned[0, 0], c_plain[0, 0], atol=1e-9)
    # every point 0.5 rad off: the critic's mean distance is 0.5, times 14
    np.testing.assert_allclose(c_turned[0, 1] - c_turned[0, 0], 14.0 * 0.5)
    with pytest.raises(TypeError, match="`path_align_orientations` must be a bool"):
        Critics(path_align_orientations=1)  # type: ignore[arg-type]


@pytest.mark.slow
def test_reaches_the_goal_of_a_straight_from_an_offset() -> None:
    """A small batch still drives a 2 m straight from 0.2 m aside to its goal."""
    ref = _straight()
    ctrl = MPPI(0.05, batch_size=128, vx_max=0.2, rng=2)
    ctrl.reset(ref)
    q0 = np.array([0.0, 0.2, 0.0])

    held = HeldAtEnd(ref)  # type: ignore[arg-type]
    res = simulate(ctrl, held, q0, t_final=18.0, dt=0.01)
    path = polyline_from_reference(ref)
    assert np.hypot(*(res.q[-1, :2] - path.goal)) <= 0.25  # the goal checker's
    late = path.project(res.q[res.t > 10.0, :2]).lateral
    assert np.abs(late).max() < 0.05, np.abs(late).max()
