"""Step time of the NMPC against the closed-form laws, one robot, 20 and 50 Hz.

Run: ``python benchmarks/bench_nmpc.py`` (about a minute). Maneuver 1 (the
figure-eight from the paper's pose, no noise), plant at 1 ms, 20 s, |v| and
|omega| <= 10 (the NMPC imposes them in its problem; the plant applies them to
everyone). Every controller call of one robot is timed (the NMPC's includes
its reference preview and its problem's parameters); the steady RMSE is over
t >= 10 s. The accuracy over seeds and scenarios is ``tsfmpc study compare``'s.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

import tsfmpc as T
from tsfmpc.studies.compare import Timed

LIMITS = T.ActuatorLimits(v_max=10.0, omega_max=10.0)


def controllers(period: float, reference: object) -> dict[str, object]:
    return {
        "TaylorMPC(h=0.1)": T.TaylorMPC(h=0.1),
        "TaylorMPC(h=0.1, period)": T.TaylorMPC(h=0.1, period=period),
        "TSFMPC(h=0.1, period)": T.TSFMPC(h=0.1, period=period),
        "Kanayama(period)": T.Kanayama(period=period),
        "LQRTracker(period)": T.LQRTracker(period=period),
        "NMPC(horizon=10)": T.NMPC(
            period=period, horizon=10, reference=reference, limits=LIMITS
        ),
    }


def main() -> None:
    ref = T.figure_eight()
    start = time.perf_counter()
    for _ in range(2000):
        ref(1.234)
    reference_us = (time.perf_counter() - start) / 2000 * 1e6
    print(f"one reference evaluation (scalar t): {reference_us:.1f} us")
    print(
        "| rate | controller | median [us] | p99 [us] | max [us] | steady RMSE [m] "
        "| NMPC fallbacks |"
    )
    print("|---|---|---|---|---|---|---|")
    for rate in (20, 50):
        period = 1.0 / rate
        for name, inner in controllers(period, ref).items():
            timed = Timed(inner)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                res = T.simulate(
                    timed,
                    ref,
                    [0.0, 2.0, np.pi / 4],
                    t_final=20.0,
                    dt=1e-3,
                    control_period=period,
                    limits=LIMITS,
                )
            us = np.asarray(timed.seconds) * 1e6
            rmse = float(T.summarize(res, t_start=10.0).rmse_position)
            fallbacks = (
                f"{inner.log.fallbacks} of {len(inner.log)}"
                if isinstance(inner, T.NMPC)
                else ""
            )
            print(
                f"| {rate} Hz | {name} | {np.median(us):.3g} "
                f"| {np.percentile(us, 99):.3g} | {us.max():.3g} | {rmse:.3g} "
                f"| {fallbacks} |"
            )


if __name__ == "__main__":
    main()
