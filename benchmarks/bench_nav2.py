"""Step time of Nav2's followers (RPP, MPPI) against TS-FMPC, one robot, 20 Hz.

Run: ``python benchmarks/bench_nav2.py`` (a few minutes; MPPI at Nav2's batch
is the slow part). One robot drives the study's U-turn (``tsfmpc study
nav2``) at 20 Hz under each controller; every call is timed (RPP's and MPPI's
include their projection on the path). The trackers: the paper's TS-FMPC as
the study runs it (``TSFMPC(h=0.1, period=0.05)``) and the library's
recommended controller, the look-ahead TS-FMPC ``TSFMPC(h=0.2,
lookahead=0.2, period=0.05)``. MPPI (the study's critics) runs at Nav2's
TurtleBot configuration (``batch_size = 2000``), at its code's default
(1000, the study's), and at the largest batch of a halving sequence from
2000 whose median call fits in the 50 ms of a 20 Hz period on this machine.
Printed: median and 99th percentile per call, and each one's ratio to the
two TS-FMPCs' medians. Ratios survive a loaded machine better than the times
do. Then MPPI (1000 samples) in two processes at once, as a study's two
workers run it: with OpenBLAS's default threads (one per core, in each
process) and with the one thread the library's workers set
(``tsfmpc._blas``), beside one process alone.
"""

from __future__ import annotations

import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import tsfmpc as T
from tsfmpc.controllers import MPPI, RegulatedPurePursuit
from tsfmpc.controllers.mppi import Critics
from tsfmpc.studies.compare import Timed
from tsfmpc.studies.nav2 import (
    PATH_ALIGN_OFFSET,
    PATH_ALIGN_ORIENTATIONS,
    SCENARIOS,
    SPEED,
    HeldAtEnd,
    t_final_of,
)

RATE = 20
PERIOD = 1.0 / RATE


def run(inner: object, seconds: float | None = None) -> np.ndarray:
    """Return the call times (s) of one robot driving the U-turn."""
    ref = SCENARIOS["u-turn"].build()
    held = HeldAtEnd(ref)
    if hasattr(inner, "reset"):
        inner.reset(held)
    timed = Timed(inner)
    t_final = seconds if seconds is not None else t_final_of(ref)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        T.simulate(
            timed,
            held,
            ref(0.0).q,
            t_final=t_final,
            dt=0.01,
            control_period=PERIOD,
        )
    return np.asarray(timed.seconds)


def mppi(batch: int) -> MPPI:
    """Return the study's MPPI with `batch` samples."""
    critics = Critics(
        path_align_offset=PATH_ALIGN_OFFSET,
        path_align_orientations=PATH_ALIGN_ORIENTATIONS,
    )
    return MPPI(PERIOD, batch_size=batch, vx_max=SPEED, critics=critics)


def main() -> None:
    rows: list[tuple[str, np.ndarray]] = []
    rows.append(("TS-FMPC(h=0.1, period)", run(T.TSFMPC(h=0.1, period=PERIOD))))
    rows.append(
        (
            "TS-FMPC look-ahead (h=0.2, lookahead=0.2, period)",
            run(T.TSFMPC(h=0.2, lookahead=0.2, period=PERIOD)),
        )
    )
    rows.append(("RPP", run(RegulatedPurePursuit(PERIOD, max_linear_vel=SPEED))))
    # MPPI: 10 s of the U-turn (200 calls) is plenty for a median
    by_batch = {b: run(mppi(b), seconds=10.0) for b in (2000, 1000)}
    rows.append(("MPPI(batch_size=2000, Nav2's TurtleBot config)", by_batch[2000]))
    rows.append(("MPPI(batch_size=1000, Nav2's default, the study's)", by_batch[1000]))
    batch = 2000
    while float(np.median(by_batch[batch])) > PERIOD and batch > 25:
        batch //= 2
        if batch not in by_batch:
            by_batch[batch] = run(mppi(batch), seconds=10.0)
    rows.append((f"MPPI(batch_size={batch}, fits {RATE} Hz here)", by_batch[batch]))
    paper = float(np.median(rows[0][1]))
    lookahead = float(np.median(rows[1][1]))
    print(f"one robot, {RATE} Hz, the U-turn of tsfmpc study nav2")
    print(
        "| controller | calls | median [us] | p99 [us] | median / TS-FMPC's "
        "| median / look-ahead TS-FMPC's |"
    )
    print("|---|---|---|---|---|---|")
    for name, t in rows:
        med, p99 = float(np.median(t)), float(np.percentile(t, 99))
        print(
            f"| {name} | {len(t)} | {med * 1e6:.3g} | {p99 * 1e6:.3g} "
            f"| {med / paper:.3g} | {med / lookahead:.3g} |"
        )


def mppi_median(one_thread: bool) -> float:
    """Return MPPI's (1000 samples) median call in s over 10 s of the U-turn."""
    if one_thread:
        from tsfmpc._blas import single_threaded_blas

        single_threaded_blas()
    return float(np.median(run(mppi(1000), seconds=10.0)))


def two_processes() -> None:
    """Print MPPI's median call alone and in two processes at once."""
    from tsfmpc._blas import blas_threads

    alone = mppi_median(False)
    print(f"\nMPPI(batch_size=1000), BLAS threads {blas_threads()} in this process")
    print("| processes at once | BLAS threads each | median [ms] | / alone |")
    print("|---|---|---|---|")
    print(f"| 1 | default | {alone * 1e3:.3g} | 1 |")
    for one_thread in (False, True):
        # a plain pool: its forked workers keep the default threads unless told
        with ProcessPoolExecutor(2) as pool:
            medians = list(pool.map(mppi_median, [one_thread] * 2))
        label = "1" if one_thread else "default"
        for m in medians:
            print(f"| 2 | {label} | {m * 1e3:.3g} | {m / alone:.3g} |")


if __name__ == "__main__":
    main()
    two_processes()
