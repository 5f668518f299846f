"""Measured benefit of the fuzzy compensator: TaylorMPC against TS-FMPC.

Run: ``python benchmarks/bench_compensator.py`` (about 8 minutes). Both paper
maneuvers from the paper's initial poses, h = 0.1 s, dt = control period = 1 ms;
nominal plant, actuator gains (k_v, k_omega) in {0.8, 1.2}^2, and white pose
noise (std 1e-3 m, 1e-3 m, 1e-3 rad added to the measured pose each sample, seed
2022). Steady-state RMSE of the position error over t >= 10 s (maneuver 1, 20 s
runs) and t >= 50 s (maneuver 2, 80 s runs); tube time: first time after which
the position error stays below 5 cm. Three controllers: the paper's law, TS-FMPC
with its output channels only (``lateral_gain=0``), and TS-FMPC as shipped.
"""

from __future__ import annotations

import numpy as np

import tsfmpc as T
from tsfmpc.controllers import TSFMPC, FuzzyCompensator

CASES = [
    ("nominal", None, 0.0),
    ("kv=0.8 kw=0.8", (0.8, 0.8), 0.0),
    ("kv=0.8 kw=1.2", (0.8, 1.2), 0.0),
    ("kv=1.2 kw=0.8", (1.2, 0.8), 0.0),
    ("kv=1.2 kw=1.2", (1.2, 1.2), 0.0),
    ("noise 1e-3", None, 1e-3),
]
MANEUVERS = [
    ("maneuver1", T.figure_eight(), [0.0, 2.0, np.pi / 4], 20.0, 10.0),
    ("maneuver2", T.limacon(), [-20.0, -5.0, np.pi / 3], 80.0, 50.0),
]


def main() -> None:
    print(
        "| maneuver | case | TaylorMPC RMSE [m] | outputs only [m] | TS-FMPC [m] "
        "| ratio | tube time plain / outputs only / TS-FMPC [s] |"
    )
    print("|---|---|---|---|---|---|---|")
    controllers = (
        T.TaylorMPC(h=0.1),
        TSFMPC(h=0.1, compensator=FuzzyCompensator(lateral_gain=0.0)),
        TSFMPC(h=0.1),
    )
    for name, ref, q0, t_final, t_steady in MANEUVERS:
        for label, gains, noise in CASES:
            plant = T.PlantMismatch(*gains) if gains else None
            out = []
            for ctrl in controllers:
                res = T.simulate(
                    ctrl,
                    ref,
                    q0,
                    t_final=t_final,
                    dt=1e-3,
                    plant=plant,
                    measurement_noise=noise,
                    rng=2022,
                    record_every=10,
                )
                rmse = float(T.summarize(res, t_start=t_steady).rmse_position)
                out.append((rmse, float(T.time_to_tube(res, radius=0.05))))
            (a, ta), (b, tb), (c, tc) = out
            print(
                f"| {name} | {label} | {a:.3g} | {b:.3g} | {c:.3g} | {a / c:.2f} | "
                f"{ta:.3g} / {tb:.3g} / {tc:.3g} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
