"""Speed and memory of Monte Carlo studies (issue: robustness studies).

Run: ``python benchmarks/bench_study.py`` (about 2 minutes). Prints the wall time
of 1,000-robot, 20 s, 1 kHz studies (TS-FMPC, and the plain law for scale) and
the peak memory of a 100,000-robot study run in chunks.
"""

from __future__ import annotations

import resource
import time

import tsfmpc as T
from tsfmpc.montecarlo import monte_carlo, random_initial_errors


def timed(ctrl, n: int, t_final: float, chunk_size: int = 1000) -> float:
    e0 = random_initial_errors(n, 0, (0.5, 0.5, 1.0))
    start = time.perf_counter()
    monte_carlo(
        ctrl,
        T.figure_eight(),
        e0,
        t_final=t_final,
        dt=1e-3,
        chunk_size=chunk_size,
        seed=1,
    )
    return time.perf_counter() - start


def main() -> None:
    t_plain = timed(T.TaylorMPC(h=0.1), 1000, 20.0)
    print(f"1,000 robots, 20 s @ 1 kHz, TaylorMPC: {t_plain:8.2f} s")
    t_fuzzy = timed(T.TSFMPC(h=0.1), 1000, 20.0)
    print(f"1,000 robots, 20 s @ 1 kHz, TS-FMPC:   {t_fuzzy:8.2f} s  (target <= 5 s)")
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t_big = timed(T.TaylorMPC(h=0.1), 100_000, 2.0, chunk_size=10_000)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"100,000 robots, 2 s @ 1 kHz, TaylorMPC, chunks of 10,000: {t_big:6.1f} s, "
        f"peak RSS {peak:.0f} MiB (before: {before:.0f} MiB; target <= 4096 MiB)"
    )
    rate = 100_000 * 2000 / t_big
    print(f"  = {rate:.3g} robot-steps/s")


if __name__ == "__main__":
    main()
