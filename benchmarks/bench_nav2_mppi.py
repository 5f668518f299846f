"""Why MPPI stopped short of the acute corners, and the setting the study runs.

Run: ``python benchmarks/bench_nav2_mppi.py [--robots 4] [--batches 50,1000]
[--scenarios corner-60,...] [--settings "offset 8,..."]`` (about 15 minutes
with the defaults on a 2-core machine). Each row is one
batched run of ``--robots`` robots of ``tsfmpc study nav2``'s nominal 20 Hz
cell (the study's start offsets, run length and success rule: within
``SUCCESS_TOLERANCE`` of the goal with less than 1 m of path left by the end)
under MPPI with one path-align setting and one batch size:

* ``offset 8``: the path-align critic from 8 plan points ahead (Nav2's 20
  scaled to 0.2 m/s), positions only (Nav2's default
  ``use_path_orientations: false``);
* ``offset 20``: Nav2's defaults (at 0.2 m/s the rollouts never reach 20
  points ahead: the critic never acts);
* ``offset 8 + orientations``: the study's setting, Nav2's
  ``use_path_orientations: true`` (each point's distance counts the heading
  error to the plan's tangent).

Printed per row: the fraction of robots that reached the goal, the mean worst
cross-track error and time to complete of those that did, and where the
others stopped (fraction of the path driven).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import tsfmpc as T
from tsfmpc.controllers import MPPI
from tsfmpc.controllers.mppi import Critics
from tsfmpc.metrics import path_errors, path_metrics
from tsfmpc.polyline import polyline_from_reference
from tsfmpc.studies.nav2 import (
    PATH_ALIGN_OFFSET,
    PLANT_DT,
    SCENARIOS,
    SPEED,
    START_STD,
    SUCCESS_TOLERANCE,
    HeldAtEnd,
    t_final_of,
)

SETTINGS = {
    "offset 8": Critics(path_align_offset=PATH_ALIGN_OFFSET),
    "offset 20 (Nav2)": Critics(),
    "offset 8 + orientations": Critics(
        path_align_offset=PATH_ALIGN_OFFSET, path_align_orientations=True
    ),
}


def run(
    scenario: str, critics: Critics, batch: int, n: int, seed: int = 2022
) -> tuple[str, str]:
    """Return a row's columns and its success: MPPI on `scenario`, 20 Hz."""
    sc = SCENARIOS[scenario]
    ref = sc.build()
    held = HeldAtEnd(ref)
    period = 0.05
    ctrl = MPPI(
        period,
        batch_size=batch,
        vx_max=SPEED,
        critics=critics,
        rng=np.random.SeedSequence([seed, 2]),
    )
    ctrl.reset(held)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0]))
    q0 = ref(0.0).q + np.asarray(sc.offset) + rng.normal(size=(n, 3)) * START_STD
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = T.simulate(
            ctrl,
            held,
            q0,
            t_final=t_final_of(ref),
            dt=PLANT_DT,
            control_period=period,
            record_every=round(period / PLANT_DT),
            ignore_errors=True,
        )
    wall = time.perf_counter() - start
    path = polyline_from_reference(ref)
    m = path_metrics(res, path, goal_tolerance=SUCCESS_TOLERANCE)
    ok = np.asarray(m.success, dtype=bool)
    driven = path_errors(res.q, path).s[-1] / path.length
    worst = f"{1e3 * m.max_cross_track[ok].mean():.0f}" if ok.any() else "-"
    ttc = f"{m.time_to_complete[ok].mean():.1f}" if ok.any() else "-"
    stopped = ", ".join(f"{d:.0%}" for d in driven[~ok]) if (~ok).any() else "none"
    return f"| {worst} | {ttc} | {stopped} | {wall:.0f} |", f"{ok.mean():.0%}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--batches", default="50,1000")
    parser.add_argument("--scenarios", default="corner-60,corner-30,u-turn")
    parser.add_argument(
        "--settings", default=",".join(SETTINGS), help="comma-separated names"
    )
    args = parser.parse_args()
    settings = {k: SETTINGS[k] for k in args.settings.split(",")}
    batches = [int(b) for b in args.batches.split(",")]
    print(f"MPPI, 20 Hz, nominal, {args.robots} robots per row")
    print(
        "| scenario | path align | batch | reached the goal | worst cross-track "
        "[mm] | time to complete [s] | where the others stopped (path driven) "
        "| wall [s] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for scenario in args.scenarios.split(","):
        for name, critics in settings.items():
            for batch in batches:
                rest, success = run(scenario, critics, batch, args.robots)
                print(f"| {scenario} | {name} | {batch} | {success} {rest}", flush=True)


if __name__ == "__main__":
    main()
