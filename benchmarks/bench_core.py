"""Speed of the closed-form law and the simulator (issue: core library).

Run: ``python benchmarks/bench_core.py``. Prints the best of several repeats,
so the figures are the machine's capability rather than its noise.
"""

from __future__ import annotations

import time
import timeit

import numpy as np

import tsfmpc as T


def best(stmt, number: int, repeat: int = 7) -> float:
    """Return the best time per call in seconds."""
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def main() -> None:
    ref = T.figure_eight()
    sample = ref(1.0)
    ctrl = T.TaylorMPC(h=0.1)
    e = np.array([0.1, -0.2, 0.3])
    q = sample.q + e

    t_law = best(lambda: T.tsmpc_input(e, 1.5, 0.3, h=0.1), 20000)
    t_ctrl = best(lambda: ctrl(0.0, q, sample), 20000)
    print(f"tsmpc_input, one state:           {t_law * 1e6:8.2f} us  (target <= 3 us)")
    print(
        f"TaylorMPC call, one robot:        {t_ctrl * 1e6:8.2f} us  (target <= 10 us)"
    )
    for name, baseline in (("Kanayama", T.Kanayama()), ("LQRTracker", T.LQRTracker())):
        t_base = best(lambda c=baseline: c(0.0, q, sample), 5000)
        print(f"{name + ' call, one robot:':34s}{t_base * 1e6:8.2f} us  (baseline)")

    q0 = [0.0, 2.0, np.pi / 4]
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        T.simulate(ctrl, ref, q0, t_final=20.0, dt=1e-3)
        runs.append(time.perf_counter() - start)
    print(f"simulate, 1 robot, 20 s @ 1 ms:   {min(runs):8.3f} s   (target <= 0.2 s)")

    n_robots, t_final = 10_000, 2.0
    rng = np.random.default_rng(0)
    q0s = ref(0.0).q + rng.uniform(-1, 1, size=(n_robots, 3))
    runs = []
    for _ in range(3):
        start = time.perf_counter()
        res = T.simulate(ctrl, ref, q0s, t_final=t_final, dt=1e-3, record_every=100)
        runs.append(time.perf_counter() - start)
    steps = n_robots * round(t_final / 1e-3)
    rate = steps / min(runs)
    kept = sum(getattr(res, n).nbytes for n in T.SimulationResult._ARRAYS)
    print(
        f"simulate, {n_robots} robots @ 1 ms:  {rate:10.3g} robot-steps/s "
        f"(target >= 1e7); recorded every 100 steps: {kept / 2**20:.1f} MiB kept"
    )


if __name__ == "__main__":
    main()
