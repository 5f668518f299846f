"""The controller contract measured: sampled accuracy, compensation, cost, failures.

Run: ``python benchmarks/bench_contract.py`` (about 2 minutes). Prints four
Markdown tables:

1. Maneuver 1 (figure-eight, paper pose, h = 0.1 s) held 50 ms (20 Hz) and
   20 ms (50 Hz), plant RK4 at 1 ms: steady position RMSE over [10, 20] s of
   every built-in controller at the sample's start and with ``period=``
   (mid-sample), and whether ``simulate`` warned.
2. 50 Hz under 20 % actuator mismatch (the four gain pairs of
   ``bench_compensator.py``), both maneuvers: ``TSFMPC(period=0.02)`` against
   ``TaylorMPC(period=0.02)``.
3. Cost of one call, one robot, with and without ``period=`` (best of 7).
4. A batch of 1,000 robots on a circle of which 10 have a reversed speed
   (``k_v = -1``): run time, the robots named, and the largest difference of
   the 990 others from their single runs.
"""

from __future__ import annotations

import time
import timeit
import warnings

import numpy as np

import tsfmpc as T

PAPER_POSE = [0.0, 2.0, np.pi / 4]
MANEUVERS = [
    ("maneuver1", T.figure_eight(), PAPER_POSE, 20.0, 10.0),
    ("maneuver2", T.limacon(), [-20.0, -5.0, np.pi / 3], 80.0, 50.0),
]
GAINS = [(0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2)]


def steady(ctrl, ref, q0, t_final, t_steady, control_period=None, plant=None):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = T.simulate(
            ctrl,
            ref,
            q0,
            t_final=t_final,
            dt=1e-3,
            control_period=control_period,
            plant=plant,
            record_every=10,
            ignore_errors=True,
        )
    rmse = float(T.summarize(res, t_start=t_steady).rmse_position)
    warned = any("largest stable period" in str(w.message) for w in caught)
    return (rmse if res.all_succeeded else float("inf")), warned


def table_rate(period: float) -> None:
    print(f"\n| controller | at sample start [m] | period={period:g} [m] | ratio |")
    print("|---|---|---|---|")
    _, ref, q0, t_final, t_steady = MANEUVERS[0]
    builds = {
        "TaylorMPC(h=0.1)": lambda **kw: T.TaylorMPC(h=0.1, **kw),
        "TSFMPC(h=0.1)": lambda **kw: T.TSFMPC(h=0.1, **kw),
        "LookaheadTaylorMPC(h=0.1)": lambda **kw: T.LookaheadTaylorMPC(h=0.1, **kw),
        "Kanayama()": lambda **kw: T.Kanayama(**kw),
        "LQRTracker()": lambda **kw: T.LQRTracker(**kw),
    }
    for name, build in builds.items():
        plain, w1 = steady(build(), ref, q0, t_final, t_steady, control_period=period)
        mid, w2 = steady(build(period=period), ref, q0, t_final, t_steady)
        mark = lambda w: " (warned)" if w else ""  # noqa: E731
        print(
            f"| {name} | {plain:.3g}{mark(w1)} | {mid:.3g}{mark(w2)} "
            f"| {plain / mid:.3g} |",
            flush=True,
        )


def table_50_hz_mismatch() -> None:
    print("\n| maneuver | k_v, k_omega | TaylorMPC [m] | TS-FMPC [m] | ratio |")
    print("|---|---|---|---|---|")
    for name, ref, q0, t_final, t_steady in MANEUVERS:
        for gains in GAINS:
            plant = T.PlantMismatch(*gains)
            plain, _ = steady(
                T.TaylorMPC(h=0.1, period=0.02), ref, q0, t_final, t_steady, None, plant
            )
            comp, _ = steady(
                T.TSFMPC(h=0.1, period=0.02), ref, q0, t_final, t_steady, None, plant
            )
            print(
                f"| {name} | {gains} | {plain:.3g} | {comp:.3g} | {plain / comp:.2f} |",
                flush=True,
            )


def best(stmt, number: int, repeat: int = 7) -> float:
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def table_cost() -> None:
    print("\n| controller | no period [us] | period=0.02 [us] | ratio |")
    print("|---|---|---|---|")
    ref = T.figure_eight()
    sample = ref(1.01)
    q = sample.q + np.array([0.1, -0.2, 0.3])
    for name, build in (
        ("TaylorMPC", lambda **kw: T.TaylorMPC(h=0.1, **kw)),
        ("TSFMPC", lambda **kw: T.TSFMPC(h=0.1, **kw)),
        ("LookaheadTaylorMPC", lambda **kw: T.LookaheadTaylorMPC(h=0.1, **kw)),
        ("Kanayama", lambda **kw: T.Kanayama(**kw)),
        ("LQRTracker", lambda **kw: T.LQRTracker(**kw)),
    ):
        plain, mid = build(), build(period=0.02)
        a = best(lambda c=plain: c(1.0, q, sample), 5000)
        b = best(lambda c=mid: c(1.0, q, sample), 5000)
        print(f"| {name} | {a * 1e6:.2f} | {b * 1e6:.2f} | {b / a:.2f} |", flush=True)


def table_failures() -> None:
    rng = np.random.default_rng(3)
    ref = T.circle(radius=2.0, speed=1.0)
    q0 = ref(0.0).q + rng.normal(scale=0.05, size=(1000, 3))
    bad = np.sort(rng.choice(1000, 10, replace=False))
    k_v = np.ones(1000)
    k_v[bad] = -1.0
    settings = {"t_final": 4.0, "dt": 0.01, "divergence_bound": 5.0}
    ctrl = T.TaylorMPC(h=0.5)
    start = time.perf_counter()
    res = T.simulate(
        ctrl, ref, q0, plant=T.PlantMismatch(k_v=k_v), ignore_errors=True, **settings
    )
    elapsed = time.perf_counter() - start
    worst = 0.0
    for i in np.setdiff1d(np.arange(1000), bad):
        single = T.simulate(ctrl, ref, q0[i], **settings)
        worst = max(worst, float(np.abs(res.q[:, i] - single.q).max()))
    print("\n| what | measured |")
    print("|---|---|")
    print(f"| batch of 1,000, 4 s at 10 ms | {elapsed:.3f} s |")
    print(f"| robots stopped | {res.failed_robots} (planted: {bad.tolist()}) |")
    print(
        f"| first failure | robot {res.failures[0].robot}: {res.failures[0].reason} |"
    )
    print(f"| 990 others against their single runs, max abs | {worst:.2g} m |")


def main() -> None:
    table_rate(0.05)
    table_rate(0.02)
    table_50_hz_mismatch()
    table_cost()
    table_failures()


if __name__ == "__main__":
    main()
