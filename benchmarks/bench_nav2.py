"""Step time of Nav2's followers (RPP, MPPI) against TS-FMPC, one robot, 20 Hz.

Run: ``python benchmarks/bench_nav2.py`` (a few minutes; MPPI at Nav2's batch
is the slow part). One robot drives the study's U-turn (``tsfmpc study
nav2``) at 20 Hz under each controller; every call is timed (RPP's and MPPI's
include their projection on the path). MPPI runs at Nav2's defaults
(``batch_size = 2000``, 56 steps of 0.05 s) and at the largest batch of a
halving sequence whose median call fits in the 50 ms of a 20 Hz period on
this machine. Printed: median and 99th percentile per call, and each one's
ratio to TS-FMPC's median. Ratios survive a loaded machine better than the
times do.
"""

from __future__ import annotations

import warnings

import numpy as np

import tsfmpc as T
from tsfmpc.controllers import MPPI, RegulatedPurePursuit
from tsfmpc.studies.compare import Timed
from tsfmpc.studies.nav2 import SCENARIOS, SPEED, HeldAtEnd, t_final_of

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


def main() -> None:
    rows: list[tuple[str, np.ndarray]] = []
    rows.append(("TS-FMPC(h=0.1, period)", run(T.TSFMPC(h=0.1, period=PERIOD))))
    rows.append(("RPP", run(RegulatedPurePursuit(PERIOD, max_linear_vel=SPEED))))
    # MPPI at Nav2's batch: 10 s of the U-turn (200 calls) is plenty for a median
    nav2 = run(MPPI(PERIOD, vx_max=SPEED), seconds=10.0)
    rows.append(("MPPI(batch_size=2000, Nav2)", nav2))
    batch = 2000
    median = float(np.median(nav2))
    while median > PERIOD and batch > 25:
        batch //= 2
        times = run(MPPI(PERIOD, batch_size=batch, vx_max=SPEED), seconds=10.0)
        median = float(np.median(times))
    rows.append(
        (
            f"MPPI(batch_size={batch}, fits {RATE} Hz here)",
            times if batch < 2000 else nav2,
        )
    )
    anchor = float(np.median(rows[0][1]))
    print(f"one robot, {RATE} Hz, the U-turn of tsfmpc study nav2")
    print("| controller | calls | median [us] | p99 [us] | median / TS-FMPC's |")
    print("|---|---|---|---|---|")
    for name, t in rows:
        med, p99 = np.median(t) * 1e6, np.percentile(t, 99) * 1e6
        print(
            f"| {name} | {len(t)} | {med:.3g} | {p99:.3g} "
            f"| {med / (anchor * 1e6):.3g} |"
        )


if __name__ == "__main__":
    main()
