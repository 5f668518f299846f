"""
Maneuver 1: the figure-eight
============================

The paper's first maneuver (Eq. 27) from its initial pose, tracked by the
Taylor-series MPC at h = 0.1 s with a 1 kHz control loop. Prints the
steady-state RMSE and, given a folder, saves the path and error figures.

Run: ``python examples/plot_maneuver1.py [OUTDIR]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import tsfmpc


def main(out: Path | None = None) -> float:
    reference = tsfmpc.figure_eight()
    controller = tsfmpc.TaylorMPC(h=0.1)
    result = tsfmpc.simulate(
        controller, reference, [0.0, 2.0, np.pi / 4], t_final=20.0, dt=1e-3
    )
    rmse = float(tsfmpc.summarize(result, t_start=10.0).rmse_position)
    print(f"steady-state position RMSE: {rmse:.2e} m")
    if out is not None:
        from tsfmpc import plotting

        out.mkdir(parents=True, exist_ok=True)
        plotting.plot_path(result).figure.savefig(out / "maneuver1_path.png", dpi=110)
        plotting.plot_errors(result)[0].figure.savefig(
            out / "maneuver1_errors.png", dpi=110
        )
    return rmse


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
