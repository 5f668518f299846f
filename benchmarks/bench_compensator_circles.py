"""The compensator's benefit where it is small: circles under 20 % mismatch.

Run: ``python benchmarks/bench_compensator_circles.py`` (about a minute).
TaylorMPC and TS-FMPC (h = 0.1 s, 1 kHz) on circles of radius 1, 2 and 5 m at
1 m/s, from the reference's start, with actuator gains k_v = k_omega = 0.8 and
1e-3 pose noise; 20 noise seeds (2023-2042) in one batched run per controller.
Steady-state position RMSE over t >= 10 s of 20 s; the ratio TaylorMPC /
TS-FMPC is paired (same seed) and given with its Student-t 95 % interval.
"""

from __future__ import annotations

import warnings

import numpy as np

import tsfmpc as T
from tsfmpc.montecarlo import mean_interval

SEEDS = [2023 + i for i in range(20)]


def steady_rmse(controller: object, reference: object) -> np.ndarray:
    q0 = np.tile(reference(0.0).q, (len(SEEDS), 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = T.simulate(
            controller,
            reference,
            q0,
            t_final=20.0,
            dt=1e-3,
            measurement_noise=1e-3,
            rng=SEEDS,
            plant=T.PlantMismatch(0.8, 0.8),
            record_every=10,
        )
    return np.asarray(T.summarize(res, t_start=10.0).rmse_position)


def main() -> None:
    print(
        "| circle radius [m] | TaylorMPC RMSE [m] (95 % interval) "
        "| TS-FMPC RMSE [m] (95 % interval) | ratio, paired (95 % interval) |"
    )
    print("|---|---|---|---|")
    for radius in (1.0, 2.0, 5.0):
        ref = T.circle(radius=radius, speed=1.0)
        plain = steady_rmse(T.TaylorMPC(h=0.1), ref)
        fuzzy = steady_rmse(T.TSFMPC(h=0.1), ref)
        cells = [mean_interval(x) for x in (plain, fuzzy, plain / fuzzy)]
        print(
            f"| {radius:g} | "
            + " | ".join(f"{m:.3g} [{lo:.3g}, {hi:.3g}]" for m, lo, hi in cells)
            + " |"
        )


if __name__ == "__main__":
    main()
