"""MPPI's update against pytorch-mppi's: the same noise samples, the same update.

Run in an environment of its own (torch is too heavy for the project's):

    python -m venv /tmp/torchvenv
    /tmp/torchvenv/bin/pip install torch==2.13.0 pytorch_mppi numpy scipy matplotlib
    /tmp/torchvenv/bin/pip install --no-deps -e .   # tsfmpc itself
    /tmp/torchvenv/bin/python benchmarks/crosscheck_pytorch_mppi.py

pytorch-mppi (UM-ARM-Lab/pytorch_mppi, ``src/pytorch_mppi/mppi.py``, Williams
et al. 2017's Algorithm 2) and :func:`tsfmpc.controllers.mppi.mppi_update`
are given the same unicycle (the explicit Euler rollout of Nav2, written here
for torch), the same running cost and the same K noise samples (torch's
sampler is replaced by one returning them). pytorch-mppi's ``lambda_`` is both
the temperature and the weight of the control cost ``lambda U' Sigma^-1
eps``, so ``gamma = temperature`` here. Unbounded controls (no ``u_min``,
``u_max``) and no shift between the calls. Printed: the largest difference of
the updated sequences over five successive updates, float64 throughout.
"""

from __future__ import annotations

import numpy as np
import torch
from pytorch_mppi import MPPI as TorchMPPI

from tsfmpc.controllers.mppi import mppi_update, rollout_unicycle

K, T, DT = 1000, 56, 0.05
LAMBDA = 0.3
STD = np.array([0.2, 0.4])
GOAL = np.array([1.0, 0.5])


def running_cost_numpy(traj: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Return the summed running cost of rollouts (K, T, 3) under u (K, T, 2)."""
    d2 = (traj[..., 0] - GOAL[0]) ** 2 + (traj[..., 1] - GOAL[1]) ** 2
    return (d2 + 0.1 * u[..., 0] ** 2 + 0.01 * u[..., 1] ** 2).sum(axis=-1)


def dynamics_torch(state: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Nav2's Euler step: the heading first, the position on the heading before."""
    x, y, th = state[:, 0], state[:, 1], state[:, 2]
    v, w = u[:, 0], u[:, 1]
    return torch.stack(
        (x + v * torch.cos(th) * DT, y + v * torch.sin(th) * DT, th + w * DT), dim=1
    )


def running_cost_torch(state: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Return the running cost at one step, on the state after it."""
    d2 = (state[:, 0] - GOAL[0]) ** 2 + (state[:, 1] - GOAL[1]) ** 2
    return d2 + 0.1 * u[:, 0] ** 2 + 0.01 * u[:, 1] ** 2


def main() -> None:
    rng = np.random.default_rng(2022)
    q0 = np.array([0.0, 0.0, 0.3])
    u = np.tile([0.2, 0.0], (T, 1))
    sigma = torch.diag(torch.tensor(STD**2, dtype=torch.float64))
    ctrl = TorchMPPI(
        dynamics_torch,
        running_cost_torch,
        3,
        sigma,
        num_samples=K,
        horizon=T,
        lambda_=LAMBDA,
        U_init=torch.tensor(u, dtype=torch.float64),
    )
    worst = 0.0
    for step in range(5):
        eps = STD * rng.standard_normal((K, T, 2))
        ctrl._sample_noise = lambda shape, e=eps: torch.tensor(e, dtype=torch.float64)
        ctrl.command(
            torch.tensor(q0, dtype=torch.float64), shift_nominal_trajectory=False
        )
        theirs = ctrl.U.numpy().copy()
        before = u.copy()
        controls = u + eps
        costs = running_cost_numpy(rollout_unicycle(q0, controls, DT), controls)
        u = mppi_update(u, eps, costs, temperature=LAMBDA, gamma=LAMBDA, std=STD)
        diff = float(np.abs(u - theirs).max())
        worst = max(worst, diff)
        print(
            f"update {step + 1}: max |U_tsfmpc - U_pytorch_mppi| = {diff:.3g} "
            f"(the update moved U by up to {float(np.abs(theirs - before).max()):.3g})"
        )
        # both go on from pytorch-mppi's sequence: the differences do not add up
        u = theirs.copy()
    print(f"K = {K}, T = {T}, lambda = {LAMBDA}: largest difference {worst:.3g}")


if __name__ == "__main__":
    main()
