"""
The paper's maneuvers on a TurtleBot3 Burger
============================================

The paper's references move at up to 6.7 m/s; a TurtleBot3 Burger drives at
0.22 m/s and 2.84 rad/s (wheels of 33 mm at 160 mm). Both maneuvers are scaled
down in size and slowed in time until they are feasible (figure-eight: 1 m
amplitude, 90 s period; limacon: radius 2 m, modulation 1.5 m, 0.05 rad/s), the
robot starts at the paper's initial pose scaled the same way, and a 20 Hz loop
runs the mid-sample Taylor-series law (``TaylorMPC(h=1.0, period=0.05)``) without
limits and with the robot's limits, scaled (curvature kept) or clipped per axis
and per wheel. Prints RMSE after the approach, the saturated fraction and the
largest wheel speed; given a folder, saves the paths.

Run: ``python examples/turtlebot3.py [OUTDIR]``
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

import tsfmpc

PERIOD = 0.05  # 20 Hz
CASES = {
    "maneuver1 (scaled)": (
        tsfmpc.figure_eight(amplitude=1.0, period=90.0),
        (0.0, 2.0 / 3.0, np.pi / 4),
        180.0,
    ),
    "maneuver2 (scaled)": (
        tsfmpc.limacon(radius=2.0, modulation=1.5, rate=0.05),
        (-2.0, -0.5, np.pi / 3),
        250.0,
    ),
}
LIMITS = {
    "none": None,
    "TurtleBot3, scale": tsfmpc.TURTLEBOT3_BURGER,
    "TurtleBot3, clip": dataclasses.replace(tsfmpc.TURTLEBOT3_BURGER, mode="clip"),
}


def main(out: Path | None = None) -> dict[tuple[str, str], float]:
    burger = tsfmpc.TURTLEBOT3_BURGER
    rmse = {}
    print(
        f"{'case':20s} {'limits':18s} {'RMSE [m]':>10s} {'saturated':>10s} "
        f"{'max wheel [rad/s]':>18s}"
    )
    for name, (reference, q0, t_final) in CASES.items():
        results = {}
        for label, limits in LIMITS.items():
            ctrl = tsfmpc.TaylorMPC(h=1.0, period=PERIOD)
            res = tsfmpc.simulate(
                ctrl,
                reference,
                q0,
                t_final=t_final,
                dt=5e-3,
                control_period=PERIOD,
                limits=limits,
                record_every=10,
            )
            results[label] = res
            v, w = res.u[..., 0], res.u[..., 1]
            wheel = float(((np.abs(v) + 0.08 * np.abs(w)) / 0.033).max())
            rmse[name, label] = float(
                tsfmpc.summarize(res, t_start=t_final / 2).rmse_position
            )
            print(
                f"{name:20s} {label:18s} {rmse[name, label]:10.2e} "
                f"{res.saturated_fraction:10.1%} {wheel:18.2f}"
            )
        if out is not None:
            import matplotlib.pyplot as plt

            from tsfmpc import plotting

            fig, ax = plt.subplots(figsize=(6, 5.5), layout="constrained")
            for label, res in results.items():  # one legend, below the axes
                plotting.plot_path(res, ax=ax, label=f"limits: {label}")
            ax.set_title(
                f"{name}, TurtleBot3 Burger\n({burger.v_max} m/s, "
                f"{burger.omega_max} rad/s, 20 Hz, TaylorMPC(h=1.0, period=0.05))"
            )
            Path(out).mkdir(parents=True, exist_ok=True)
            fig.savefig(Path(out) / f"turtlebot3_{name.split()[0]}.png", dpi=110)
            plt.close(fig)
    return rmse


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
