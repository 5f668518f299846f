"""A study that outgrows one process: serial, a process pool, a dask LocalCluster.

Run: ``python benchmarks/bench_distributed.py [N_ROBOTS]`` (about 6 minutes for
the default 100,000 robots). One ``monte_carlo`` of TaylorMPC (h = 0.1) on the
figure-eight, 20 s at 1 kHz, chunks of 10,000 robots, pose noise 1e-3 (seed 1),
run three ways on this machine: in this process; a ``ProcessPoolExecutor`` with
one worker per core (what ``tsfmpc study`` uses by default); a
``distributed.LocalCluster`` with one worker process per core. Prints the
robot-steps per second, the speed-up over serial, each worker's peak resident
memory, and whether the three tables are identical.
"""

from __future__ import annotations

import os
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import tsfmpc as T
from tsfmpc.montecarlo import monte_carlo, random_initial_errors

T_FINAL, DT, CHUNK = 20.0, 1e-3, 10_000


def peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(executor, e0):
    start = time.perf_counter()
    table = monte_carlo(
        T.TaylorMPC(h=0.1),
        T.figure_eight(),
        e0,
        t_final=T_FINAL,
        dt=DT,
        measurement_noise=1e-3,
        seed=1,
        chunk_size=CHUNK,
        executor=executor,
    )
    return table, time.perf_counter() - start


def main() -> None:
    import distributed

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    cores = os.cpu_count() or 1
    e0 = random_initial_errors(n, 2022, (0.5, 0.5, 1.0))
    steps = n * round(T_FINAL / DT)
    rows = []
    serial, t_serial = run(None, e0)
    rows.append(("serial (one process)", t_serial, f"{peak_mib():.0f} (this process)"))
    with ProcessPoolExecutor(cores) as pool:
        pooled, t_pool = run(pool, e0)
        peaks = pool.map(_worker_peak, range(cores))
        rows.append((f"process pool, {cores} workers", t_pool, _peaks(peaks)))
    with (
        distributed.LocalCluster(
            n_workers=cores,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            memory_limit="4GiB",
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        clustered, t_cluster = run(client.get_executor(), e0)
        peaks = client.run(peak_mib).values()
        rows.append((f"dask LocalCluster, {cores} workers", t_cluster, _peaks(peaks)))
    print(
        f"{n} robots, {T_FINAL:g} s at {1 / DT:g} Hz, chunks of {CHUNK}, {cores} cores"
    )
    print(
        "| run | time [s] | robot-steps/s | speed-up | peak memory per worker [MiB] |"
    )
    print("|---|---|---|---|---|")
    for name, seconds, peak in rows:
        print(
            f"| {name} | {seconds:.1f} | {steps / seconds:.3g} | "
            f"{t_serial / seconds:.2f}x | {peak} |"
        )
    same = all(
        np.array_equal(serial[c], other[c], equal_nan=True)
        for other in (pooled, clustered)
        for c in serial.columns
    )
    print(f"\nthe three tables are identical: {same}")


def _worker_peak(_: int) -> float:
    time.sleep(0.2)  # let every worker take one
    return peak_mib()


def _peaks(values) -> str:
    return ", ".join(f"{v:.0f}" for v in values)


if __name__ == "__main__":
    main()
