"""
python-control: the loop as interconnected systems, and its poles
=================================================================

Needs the ``control`` extra (``pip install 'tsfmpc[control]'``). The unicycle
and ``TaylorMPC`` with its reference become ``control.nlsys`` systems joined
by ``control.interconnect``; python-control's ``input_output_response``
simulates the loop, and agrees with ``tsfmpc.simulate`` to first order in
its step (the held input). Linearized about a point of the figure-eight, the
closed-loop tracking error has the poles the theory gives: ``-1/h`` twice
(the two outputs) and ``-|omega_r|`` (the lateral mode). A controller with a
period gives a discrete-time loop. Prints both; given a folder, saves the
responses.

Run: ``python examples/python_control.py [OUTDIR]``
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np

try:
    import control
except ImportError:  # the control extra missing: one line that says so
    sys.exit(
        "examples/python_control.py needs python-control: pip install '.[control]'"
    )

import tsfmpc
from tsfmpc.control_systems import closed_loop, linearized_error_dynamics

H = 0.1


def main(out: Path | None = None) -> dict[str, float]:
    """Simulate the loop in python-control, print the poles; save a figure to `out`."""
    reference = tsfmpc.figure_eight()
    controller = tsfmpc.TaylorMPC(h=H)
    q0 = [0.0, 2.0, np.pi / 4]  # the paper's initial pose
    loop = closed_loop(controller, reference)
    t = np.linspace(0.0, 5.0, 501)
    response = control.input_output_response(
        loop, t, initial_state=q0, solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12}
    )
    sim = tsfmpc.simulate(controller, reference, q0, t_final=5.0, dt=1e-3)
    gap = float(np.abs(sim.q[::10].T - response.states).max())
    print(f"{loop.name}: {loop.nstates} states, outputs {loop.output_labels}")
    print(f"python-control against simulate at dt = 1 ms: {gap:.1e} m apart")

    t_op = 1.3
    linear = linearized_error_dynamics(controller, reference, t_op)
    poles = np.sort(linear.poles().real)
    omega_r = float(reference(t_op).omega)
    print(
        f"poles at t = {t_op} s: {np.round(poles, 6).tolist()} "
        f"(theory: -1/h = {-1 / H:g} twice, -|omega_r| = {-abs(omega_r):.6f})"
    )
    # the held-input order: simulate's gap to the continuous loop halves with dt
    short = control.input_output_response(
        loop, t[:201], initial_state=q0, solve_ivp_kwargs={"rtol": 1e-11, "atol": 1e-12}
    )
    gaps = []
    for dt in (5e-3, 2.5e-3, 1.25e-3, 6.25e-4):
        run = tsfmpc.simulate(controller, reference, q0, t_final=2.0, dt=dt)
        gaps.append(np.abs(run.q[:: round(0.01 / dt)].T - short.states).max())
    ratios = ", ".join(f"{a / b:.2f}" for a, b in itertools.pairwise(gaps))
    print(
        f"gap over 2 s, dt halved from 5 ms three times: ratios {ratios} (order 1: 2)"
    )
    ts = 0.05
    sampled_ctrl = tsfmpc.TaylorMPC(h=H, period=ts)
    sampled = closed_loop(sampled_ctrl, reference)
    discrete = control.input_output_response(
        sampled, np.arange(41) * ts, initial_state=q0
    )
    held = tsfmpc.simulate(
        sampled_ctrl, reference, q0, t_final=2.0, dt=ts / 50, control_period=ts
    )
    print(
        f"with period={ts}: a discrete-time loop (dt = {sampled.dt} s), "
        f"{np.abs(discrete.states - held.q[::50].T).max():.1e} m from simulate"
    )
    if out is not None:
        import matplotlib.pyplot as plt

        Path(out).mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for i, name in enumerate(("x", "y")):
            ax.plot(t, response.states[i], label=f"{name}, python-control")
            ax.plot(sim.t[::100], sim.q[::100, i], "k.", ms=3)
        ax.plot([], [], "k.", label="tsfmpc.simulate")
        ax.set(
            xlabel="t [s]", ylabel="position [m]", title="The loop in python-control"
        )
        ax.legend()
        fig.savefig(Path(out) / "python_control.png", dpi=110)
        plt.close(fig)
    return {"gap_m": gap, "pole_lateral": float(poles[-1]), "omega_r": omega_r}


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
