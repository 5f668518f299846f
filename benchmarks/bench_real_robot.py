"""The real-robot extensions, measured.

Sampled control, straight lines, sign switches, wheel mismatch and delay.

Run: ``python benchmarks/bench_real_robot.py [OUTDIR]`` (about 10 s). Prints
the tables quoted in ``docs/real_robot.md``; with OUTDIR, saves its figures.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

import tsfmpc as T
from tsfmpc.controllers import LookaheadTaylorMPC

Q0_M1 = (0.0, 2.0, np.pi / 4)
Q0_M2 = (-20.0, -5.0, np.pi / 3)


def steady_rmse(ctrl, ref, q0, t_final, t_start, period, **kwargs) -> float:
    dt = min(period, 1e-3)
    res = T.simulate(
        ctrl,
        ref,
        q0,
        t_final=t_final,
        dt=dt,
        control_period=period,
        record_every=round(period / dt),
        **kwargs,
    )
    return float(T.summarize(res, t_start=t_start).rmse_position)


def sampled_accuracy() -> dict[str, list[float]]:
    print("## Maneuver 1, h = 0.1 s, steady-state RMSE [m] against the control rate")
    print("| rate [Hz] | TaylorMPC | TaylorMPC(period=Ts) | ratio |")
    print("|---|---|---|---|")
    rates = [1000, 200, 100, 50, 20]
    out: dict[str, list[float]] = {"rate": rates, "plain": [], "mid": []}
    for rate in rates:
        period = 1.0 / rate
        plain = steady_rmse(
            T.TaylorMPC(h=0.1), T.figure_eight(), Q0_M1, 20.0, 10.0, period
        )
        mid = steady_rmse(
            T.TaylorMPC(h=0.1, period=period),
            T.figure_eight(),
            Q0_M1,
            20.0,
            10.0,
            period,
        )
        out["plain"].append(plain)
        out["mid"].append(mid)
        print(f"| {rate} | {plain:.3g} | {mid:.3g} | {plain / mid:.1f} |")
    return out


def stability_bounds() -> dict[str, list[float]]:
    print("\n## Largest stable Ts/h against |omega_r| h (linearized sampled loop)")
    print("| \\|omega_r\\| h | TaylorMPC | TaylorMPC(period=Ts) |")
    print("|---|---|---|")
    grid = [0.0, 0.01, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0]
    out: dict[str, list[float]] = {"omega_h": grid, "plain": [], "mid": []}
    for wh in grid:
        plain = T.max_stable_ratio(wh)
        mid = T.max_stable_ratio(wh, passes=1)
        out["plain"].append(plain)
        out["mid"].append(mid)
        print(f"| {wh} | {plain:.3f} | {mid:.3f} |")
    return out


def straight_line() -> dict[str, T.SimulationResult]:
    print("\n## 1 m lateral offset on a straight line (1 m/s), |e_y| after 10 s [m]")
    print("| controller | \\|e_y(10 s)\\| |")
    print("|---|---|")
    ref = T.line(speed=1.0)
    q0 = ref(0.0).q + [0.0, 1.0, 0.0]
    results = {}
    for name, ctrl in (
        ("TaylorMPC (paper)", T.TaylorMPC(h=0.2)),
        ("LookaheadTaylorMPC b = 0.2 m", LookaheadTaylorMPC(h=0.2, lookahead=0.2)),
        ("Kanayama", T.Kanayama()),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the paper's law warns
            res = T.simulate(ctrl, ref, q0, t_final=10.0, dt=1e-3, record_every=10)
        results[name] = res
        print(f"| {name} | {abs(res.e[-1, 1]):.3g} |")
    return results


def lookahead_on_the_maneuvers() -> None:
    print("\n## The look-ahead output against the paper's law on its maneuvers")
    print("(h = 0.1 s, 1 kHz, pose noise 1e-3, seed 2022; steady-state RMSE [m])")
    print("| maneuver | TaylorMPC | LookaheadTaylorMPC b = 0.2 m |")
    print("|---|---|---|")
    for name, ref, q0, t_final, t_start in (
        ("maneuver1", T.figure_eight(), Q0_M1, 20.0, 10.0),
        ("maneuver2", T.limacon(), Q0_M2, 80.0, 50.0),
    ):
        row = [
            steady_rmse(
                ctrl, ref, q0, t_final, t_start, 1e-3, measurement_noise=1e-3, rng=2022
            )
            for ctrl in (T.TaylorMPC(h=0.1), LookaheadTaylorMPC(h=0.1, lookahead=0.2))
        ]
        print(f"| {name} | {row[0]:.3g} | {row[1]:.3g} |")


def turning_on_the_spot() -> None:
    print("\n## Turning on the spot (v_r = 0, omega_r = 0.5 rad/s), |e_theta| [rad]")
    print("| controller | t = 40 s | t = 400 s | axle error at 400 s [m] |")
    print("|---|---|---|---|")
    ref = T.spin(center=(1.0, 2.0), heading=0.3, rate=0.5)
    q0 = ref(0.0).q + [0.2, -0.3, 0.4]
    for name, ctrl in (
        ("TaylorMPC (paper)", T.TaylorMPC(h=0.2)),
        ("LookaheadTaylorMPC b = 0.2 m", LookaheadTaylorMPC(h=0.2, lookahead=0.2)),
    ):
        res = T.simulate(ctrl, ref, q0, t_final=400.0, dt=1e-2, record_every=1000)
        k40 = int(np.searchsorted(res.t, 40.0))
        axle = float(np.hypot(res.e[-1, 0], res.e[-1, 1]))
        print(
            f"| {name} | {abs(res.e[k40, 2]):.3g} | {abs(res.e[-1, 2]):.3g} "
            f"| {axle:.3g} |"
        )


def sign_switches() -> dict[str, np.ndarray]:
    """Measure v through a flip of sgn(omega_r) and under round-off, per option."""
    print("\n## Sign switches (e_y = 0.1 m, h = 0.2 s, v_r = 0.5 m/s)")
    print(
        "| option | v jump across omega_r = +-1e-9 [m/s] "
        "| ptp(v), round-off omega_r [m/s] |"
    )
    print("|---|---|---|")
    e = np.array([0.0, 0.1, 0.0])
    sweep = np.linspace(-0.05, 0.05, 401)
    noise = np.random.default_rng(0).choice([-1.0, 1.0], 200) * 1e-15
    curves = {"omega": sweep}
    for name, opts in (
        ("sgn (paper)", {}),
        ("omega_deadband = 1e-9", {"omega_deadband": 1e-9}),
        ("sign_smoothing = 0.01", {"sign_smoothing": 0.01}),
    ):
        jump = (
            T.tsmpc_input(e, 0.5, 1e-9, h=0.2, **opts)[0]
            - T.tsmpc_input(e, 0.5, -1e-9, h=0.2, **opts)[0]
        )
        chatter = np.ptp(T.tsmpc_input(e, 0.5, noise, h=0.2, **opts)[:, 0])
        curves[name] = T.tsmpc_input(e, 0.5, sweep, h=0.2, **opts)[:, 0]
        print(f"| {name} | {jump:.3g} | {chatter:.3g} |")
    return curves


def mismatch_and_delay() -> dict[str, T.SimulationResult]:
    """Run unequal wheels (+-1 %) on a line and a circle; the loop with delay."""
    print(
        "\n## Unequal wheel radii (+-1 %, h = 0.5 s, 0.5 m/s): e_y at 30 s and 60 s [m]"
    )
    print("| reference | e_y(30 s) | e_y(60 s) |")
    print("|---|---|---|")
    plant = T.PlantMismatch.from_wheels(
        0.0495, 0.0505, 0.3, nominal_radius=0.05, nominal_track=0.3
    )
    runs = {}
    for name, ref in (
        ("line", T.line(speed=0.5)),
        ("circle", T.circle(radius=1.0, speed=0.5)),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the straight-line warning
            res = T.simulate(
                T.TaylorMPC(h=0.5),
                ref,
                ref(0.0).q,
                t_final=60.0,
                dt=1e-2,
                plant=plant,
                record_every=10,
            )
        runs[f"wheels, {name}"] = res
        k30, k60 = np.searchsorted(res.t, [30.0, 60.0])
        print(f"| {name} | {res.e[k30, 1]:.4g} | {res.e[k60, 1]:.4g} |")
    print(
        "\n## One-sample measurement delay: |e_theta| after 100 samples (start 0.1 rad)"
    )
    print("| Ts / h | d = 0 | d = 1 |")
    print("|---|---|---|")
    ref = T.line(speed=1.0)
    for ratio in (0.95, 1.05):
        row = []
        for delay in (0, 1):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                res = T.simulate(
                    T.TaylorMPC(h=0.2),
                    ref,
                    ref(0.0).q + [0, 0, 0.1],
                    t_final=100 * ratio * 0.2,
                    dt=ratio * 0.2,
                    measurement_delay=delay,
                    divergence_bound=1e6,
                    ignore_errors=True,
                )
            runs[f"delay {delay}, Ts/h = {ratio}"] = res
            row.append(abs(res.e[-1, 2]))
        print(f"| {ratio} | {row[0]:.3g} | {row[1]:.3g} |")
    return runs


def figures(out: Path, accuracy, bounds, lines, signs, mismatch) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    periods = 1.0 / np.array(accuracy["rate"])
    ax_a.loglog(periods, accuracy["plain"], "o-", label="TaylorMPC (paper)")
    ax_a.loglog(periods, accuracy["mid"], "s-", label="TaylorMPC(period=Ts)")
    ax_a.loglog(
        periods,
        accuracy["plain"][0] * periods / periods[0],
        "k:",
        lw=0.8,
        label="slope 1",
    )
    ax_a.loglog(
        periods,
        accuracy["mid"][0] * (periods / periods[0]) ** 2,
        "k--",
        lw=0.8,
        label="slope 2",
    )
    ax_a.set_xlabel("control period Ts [s]")
    ax_a.set_ylabel("steady-state position RMSE [m]")
    ax_a.set_title("maneuver 1, h = 0.1 s")
    ax_b.plot(bounds["omega_h"], bounds["plain"], "o-", label="TaylorMPC (paper)")
    ax_b.plot(bounds["omega_h"], bounds["mid"], "s-", label="TaylorMPC(period=Ts)")
    ax_b.axhline(2.0, color="k", lw=0.6, ls=":")
    ax_b.axhline(1.0, color="k", lw=0.6, ls="--")
    ax_b.set_xlabel(r"$|\omega_r| h$")
    ax_b.set_ylabel("largest stable Ts / h")
    ax_b.set_title("linearized sampled loop (circle)")
    for ax in (ax_a, ax_b):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.savefig(out / "sampled_control.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    for name, res in lines.items():
        ax.plot(res.t, res.e[:, 1], label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("$e_y$ [m]")
    ax.set_title("1 m lateral offset on a straight line at 1 m/s")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(out / "straight_line.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    for name, v in signs.items():
        if name != "omega":
            ax.plot(signs["omega"], v, label=name)
    ax.set_xlabel(r"$\omega_r$ [rad/s]")
    ax.set_ylabel("v [m/s]")
    ax.set_title(r"the law's $v$ through a sign switch ($e_y$ = 0.1 m, h = 0.2 s)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(out / "sign_switches.png", dpi=110)
    plt.close(fig)
    fig, (ax_w, ax_d) = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
    for name, res in mismatch.items():
        if name.startswith("wheels"):
            ax_w.plot(res.t, res.e[:, 1], label=name)
        else:
            samples = np.arange(len(res.t))
            ax_d.semilogy(samples, np.abs(res.e[:, 2]) + 1e-16, label=name)
    ax_w.set_xlabel("t [s]")
    ax_w.set_ylabel("$e_y$ [m]")
    ax_w.set_title("wheel radii +-1 %: drift on a line, offset on a circle")
    ax_d.set_xlabel("control sample")
    ax_d.set_ylabel(r"$|e_\theta|$ [rad]")
    ax_d.set_title("heading loop with a measurement delay of d samples")
    ax_d.set_ylim(1e-8, 10.0)  # d = 0 reaches round-off within 15 samples
    for ax in (ax_w, ax_d):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(out / "mismatch_delay.png", dpi=110)
    plt.close(fig)


def main(out: Path | None = None) -> None:
    accuracy = sampled_accuracy()
    bounds = stability_bounds()
    lines = straight_line()
    lookahead_on_the_maneuvers()
    turning_on_the_spot()
    signs = sign_switches()
    mismatch = mismatch_and_delay()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        figures(out, accuracy, bounds, lines, signs, mismatch)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
