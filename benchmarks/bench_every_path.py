"""TS-FMPC on the paths robots drive: every item the issue asks it to show.

Run: ``python benchmarks/bench_every_path.py`` (about a minute; the full
table over paths, rates and conditions is ``tsfmpc study paths``). Prints:

1. The new user's first script: a 1 m square (``feasible_path``, waypoints
   every 10 cm, TurtleBot3 Burger, 0.5 m/s^2) at 20 Hz (``dt = 5 ms``),
   h = 0.2 s, from rest 5 cm left of the path, with the TurtleBot3's limits:
   position RMSE and worst error after 5 s, saturated fraction, the least
   ``v`` in the first second, for each controller.
2. Maneuvers 1 and 2 (paper poses, h = 0.1 s) at 20 Hz: steady RMSE and
   whether ``simulate`` warned, for the look-ahead designs with the default
   schedule of ``b`` and with a fixed ``b = 0.2 m``.
3. The 0.6 m U-turn at 20 Hz under the TurtleBot3's limits: worst
   cross-track error (distance to the path) after 5 s.
4. 20 % actuator mismatch (the four gain pairs) at 50 Hz on the square and the
   U-turn, from the path's start: steady RMSE (after 5 s) with and without
   the compensator, and the ratio.
5. A reversing path (0.6 m straight and a quarter circle, driven backwards):
   RMSE after 5 s, worst cross-track error, and whether the robot ever drove
   forwards.
6. Cost (CPU time of this process): one call for one robot converged and far
   from the path (best of 7), and a batch of 1,000 robots, against
   ``TSFMPC(h=0.2, period=0.05)`` measured in the same run.
"""

from __future__ import annotations

import time
import timeit
import warnings

import numpy as np

import tsfmpc as T
from tsfmpc.studies.path_table import paths, run_cell

PERIOD = 0.05
GAINS = [(0.8, 0.8), (0.8, 1.2), (1.2, 0.8), (1.2, 1.2)]


def controllers(period: float) -> dict[str, T.Controller]:
    return {
        "TSFMPC(h=0.2, lookahead=0.2)": T.TSFMPC(h=0.2, lookahead=0.2, period=period),
        "LookaheadTaylorMPC(h=0.2)": T.LookaheadTaylorMPC(h=0.2, period=period),
        "TSFMPC(h=0.2) (paper)": T.TSFMPC(h=0.2, period=period),
        "TaylorMPC(h=0.2) (paper)": T.TaylorMPC(h=0.2, period=period),
        "Kanayama()": T.Kanayama(period=period),
    }


def square_first_script() -> None:
    ref = paths()["square"]
    q0 = ref(0.0).q + [0.0, 0.05, 0.0]
    print("\n1. The 1 m square at 20 Hz, from rest 5 cm left, TurtleBot3 limits")
    print(
        "\n| controller | RMSE after 5 s [m] | worst [m] | saturated "
        "| least v in 1 s [m/s] |"
    )
    print("|---|---|---|---|---|")
    # the paper's outputs with a deadband above the spline's |omega_r| ~ 1e-5 rad/s
    # on the straight legs: y1 = e_x there, no reverse burst (the offset stays)
    deadband = T.TSFMPC(h=0.2, omega_deadband=1e-3, period=PERIOD)
    every = {**controllers(PERIOD), "TSFMPC(h=0.2, omega_deadband=1e-3)": deadband}
    for name, ctrl in every.items():
        res, _ = run_cell(ctrl, ref, q0[None], rate=20.0, condition="limits", seed=0)
        late = res.t >= 5.0
        d = np.hypot(res.e[late, 0, 0], res.e[late, 0, 1])
        least = res.u[res.t[:-1] < 1.0, 0, 0].min()
        print(
            f"| `{name}` | {np.sqrt(np.mean(d**2)):.2g} | {d.max():.2g} | "
            f"{res.saturated_fraction:.1%} | {least:.3f} |"
        )


def maneuvers() -> None:
    from tsfmpc.paper import MANEUVERS

    print("\n2. Maneuvers 1 and 2 at 20 Hz (paper poses, h = 0.1 s, plant 5 ms)")
    print("\n| maneuver | controller | steady RMSE [m] | warned |")
    print("|---|---|---|---|")
    for m in MANEUVERS:
        for name, ctrl in {
            "TSFMPC(h=0.1, lookahead=0.2)": T.TSFMPC(
                h=0.1, lookahead=0.2, period=PERIOD
            ),
            "LookaheadTaylorMPC(h=0.1)": T.LookaheadTaylorMPC(h=0.1, period=PERIOD),
            "LookaheadTaylorMPC(h=0.1, lookahead_time=0) (fixed b)": (
                T.LookaheadTaylorMPC(h=0.1, lookahead_time=0.0, period=PERIOD)
            ),
        }.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = T.simulate(
                    ctrl,
                    m.reference(),
                    m.q0,
                    t_final=m.t_final,
                    dt=0.005,
                    ignore_errors=True,
                )
            rmse = float(T.summarize(res, t_start=m.t_steady).rmse_position)
            warned = any("largest stable period" in str(w.message) for w in caught)
            print(f"| {m.name} | `{name}` | {rmse:.2g} | {'yes' if warned else 'no'} |")


def u_turn() -> None:
    ref = paths()["U-turn"]
    print("\n3. The 0.6 m U-turn at 20 Hz, TurtleBot3 limits, from rest 5 cm left")
    print("\n| controller | worst cross-track after 5 s [m] | saturated |")
    print("|---|---|---|")
    for name, ctrl in controllers(PERIOD).items():
        _, m = run_cell(
            ctrl, ref, ref(0.0).q[None], rate=20.0, condition="limits", seed=0
        )
        print(f"| `{name}` | {m.worst_cross_track[0]:.2g} | {m.saturated:.1%} |")


def mismatch() -> None:
    print("\n4. 20 % actuator mismatch at 50 Hz, steady RMSE after 5 s [m]")
    print("\n| path | k_v, k_omega | with compensator | without | ratio |")
    print("|---|---|---|---|---|")
    for name in ("square", "U-turn"):
        ref = paths()[name]
        q0 = np.repeat(ref(0.0).q[None], 4, 0)  # robot i: gain pair i
        runs = [
            run_cell(c, ref, q0, rate=50.0, condition="mismatch", seed=0)[1].rmse
            for c in (
                T.TSFMPC(h=0.2, lookahead=0.2, period=0.02),
                T.TSFMPC(h=0.2, lookahead=0.2, period=0.02, compensator=None),
            )
        ]
        for i, (kv, kw) in enumerate(GAINS):
            a, b = runs[0][i], runs[1][i]
            print(f"| {name} | {kv}, {kw} | {a:.2g} | {b:.2g} | {b / a:.2f} |")


def reversing() -> None:
    ref = paths()["reversing"]
    print(
        "\n5. A path driven backwards (v_ref < 0) at 20 Hz, 5 cm off, TurtleBot3 limits"
    )
    print(
        "\n| controller | RMSE after 5 s [m] | worst cross-track [m] | drove forwards |"
    )
    print("|---|---|---|---|")
    q0 = ref(0.0).q + [0.0, 0.05, 0.0]
    for name, ctrl in controllers(PERIOD).items():
        res, m = run_cell(ctrl, ref, q0[None], rate=20.0, condition="limits", seed=0)
        forwards = bool((res.u[:, 0, 0] > 1e-3).any())
        print(
            f"| `{name}` | {m.rmse[0]:.2g} | {m.worst_cross_track[0]:.2g} | "
            f"{'yes' if forwards else 'no'} |"
        )


def cost() -> None:
    ref_of = paths()["U-turn"]
    one = ref_of(8.0 + 0.5 * PERIOD)  # in the bend; the reference at mid-sample
    near = ref_of(8.0).q  # converged: inside the dead zones
    far = near + [0.1, -0.2, 0.3]  # outside them: every fuzzy channel runs
    rng = np.random.default_rng(0)
    batch = ref_of(np.linspace(0.0, 16.0, 1000))
    qs = batch.q + rng.normal(scale=0.1, size=(1000, 3))
    print(
        "\n6. Cost, CPU time of this process (best of 7; other processes' load "
        "inflates it, ratios to the anchor hold)"
    )
    print(
        "\n| controller | one robot, converged [us] | one robot, far [us] "
        "| 1,000 robots [ms] | batch / anchor |"
    )
    print("|---|---|---|---|---|")
    anchor = None
    for name, ctrl in {
        "TSFMPC(h=0.2) (anchor)": T.TSFMPC(h=0.2, period=PERIOD),
        "TSFMPC(h=0.2, lookahead=0.2)": T.TSFMPC(h=0.2, lookahead=0.2, period=PERIOD),
        "LookaheadTaylorMPC(h=0.2)": T.LookaheadTaylorMPC(h=0.2, period=PERIOD),
    }.items():
        times = [
            min(
                timeit.repeat(
                    lambda c=ctrl, x=x, r=r: c(0.0, x, r),
                    number=number,
                    repeat=7,
                    timer=time.process_time,
                )
            )
            / number
            for x, r, number in ((near, one, 2000), (far, one, 2000), (qs, batch, 20))
        ]
        anchor = anchor or times[2]
        print(
            f"| `{name}` | {times[0] * 1e6:.1f} | {times[1] * 1e6:.1f} | "
            f"{times[2] * 1e3:.2f} | {times[2] / anchor:.2f} |"
        )


def main() -> None:
    square_first_script()
    maneuvers()
    u_turn()
    mismatch()
    reversing()
    cost()


if __name__ == "__main__":
    main()
