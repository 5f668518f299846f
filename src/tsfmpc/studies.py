"""The robustness studies behind ``tsfmpc study NAME`` (RELIABILITY section 3).

Each study runs :func:`~tsfmpc.montecarlo.monte_carlo` over its grid, saves a tidy
CSV (with its JSON metadata) and a figure, and returns the table.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ._typing import FloatArray
from .compensator import TSFMPC
from .limits import ActuatorLimits
from .montecarlo import StudyTable, monte_carlo, random_initial_errors
from .simulate import PlantMismatch, simulate
from .trajectories import ReferenceTrajectory, circle, figure_eight, line
from .tsmpc import TaylorMPC

__all__ = ["STUDIES", "basin", "mismatch", "noise", "sampling", "saturation"]

H = 0.1


def _basin_references() -> dict[str, ReferenceTrajectory]:
    """R1's references at h = 0.1 s: circles at |omega_r| h = 0.1 and 0.5."""
    return {
        "circle, omega_r h = 0.1": circle(radius=1.0, speed=1.0),
        "circle, omega_r h = 0.5": circle(radius=0.2, speed=1.0),
        "figure-eight": figure_eight(),
        "straight line": line(speed=1.0),
    }


def basin(
    out: Path,
    *,
    n: int = 1000,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """R1: the fraction of robots that converge from random initial errors.

    ``n`` initial errors uniform in ``|e_x|, |e_y| <= 1 m``, ``|e_theta| <= pi``,
    the same for every case; TaylorMPC and TS-FMPC (h = 0.1 s), each without
    and with saturation at twice the reference's largest ``|v_r|`` and
    ``|omega_r|`` (the latter at least 0.5 rad/s, for the straight line; scaled,
    curvature kept); 200 Hz, 20 s (``quick``: 100
    robots, 10 s). Converged: every error below 1e-3 over the last 10 %.

    Parameters
    ----------
    out : Path
        Folder for ``basin.csv``, ``basin.json`` and ``basin.png``.
    n : int, optional
        Robots per case.
    seed : int, optional
        Seed of the initial errors.
    quick : bool, optional
        A smoke run.
    executor : concurrent.futures.Executor, optional
        Runs the chunks.
    progress : callable, optional
        Called with a message per case.

    Returns
    -------
    StudyTable
        All cases stacked, with columns ``reference``, ``controller``,
        ``saturation``.
    """
    out.mkdir(parents=True, exist_ok=True)
    n = 100 if quick else n
    t_final = 10.0 if quick else 20.0
    e0 = random_initial_errors(n, seed, (1.0, 1.0, math.pi))
    tables = []
    for ref_name, ref in _basin_references().items():
        sample = ref(np.linspace(0.0, t_final, 2001))
        limits = ActuatorLimits(
            v_max=2.0 * float(np.abs(sample.v).max()),
            omega_max=2.0 * max(float(np.abs(sample.omega).max()), 0.5),
        )
        for ctrl_name, ctrl in (
            ("TaylorMPC", TaylorMPC(h=H)),
            ("TS-FMPC", TSFMPC(h=H)),
        ):
            for saturation, lim in (("none", None), ("2x feed-forward", limits)):
                if progress is not None:
                    progress(f"basin: {ref_name}, {ctrl_name}, saturation {saturation}")
                with warnings.catch_warnings():
                    # the straight-line and saturation warnings are the finding
                    warnings.simplefilter("ignore", UserWarning)
                    tables.append(
                        monte_carlo(
                            ctrl,
                            ref,
                            e0,
                            t_final=t_final,
                            dt=5e-3,
                            limits=lim,
                            seed=seed,
                            executor=executor,
                            labels={
                                "reference": ref_name,
                                "controller": ctrl_name,
                                "saturation": saturation,
                            },
                        )
                    )
    table = _stack(
        tables,
        {
            "study": "basin",
            "n": n,
            "seed": seed,
            "quick": quick,
            "h": H,
            "dt": 5e-3,
            "t_final": t_final,
        },
    )
    table.to_csv(out / "basin.csv")
    _basin_figure(table, out / "basin.png")
    (out / "basin.md").write_text(_basin_markdown(table))
    return table


def _basin_markdown(table: StudyTable) -> str:
    rows = table.summary("tail_max_error", by=("reference", "controller", "saturation"))
    lines = [
        f"R1 convergence basin: {rows[0]['n']} robots per case, seed "
        f"{table.metadata['seed']}, h = {table.metadata['h']} s, "
        f"{1 / table.metadata['dt']:.0f} Hz, {table.metadata['t_final']:g} s.",
        "",
        "| reference | controller | saturation | converged | Wilson 95 % "
        "| e_x, e_theta converged | median tail error [m] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['reference']} | {r['controller']} | {r['saturation']} "
            f"| {r['converged']:.1%} | [{r['converged_low']:.3f}, "
            f"{r['converged_high']:.3f}] | {r['converged_x_theta']:.1%} "
            f"| {r['median']:.2g} |"
        )
    return "\n".join(lines) + "\n"


def _stack(tables: list[StudyTable], metadata: dict[str, Any]) -> StudyTable:
    names = list(tables[0].columns)
    columns = {k: np.concatenate([t.columns[k] for t in tables]) for k in names}
    return StudyTable(columns, {**metadata, "cases": [t.metadata for t in tables]})


def _basin_figure(table: StudyTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table.summary("tail_max_error", by=("reference", "controller", "saturation"))
    refs = list(dict.fromkeys(r["reference"] for r in rows))
    variants = list(dict.fromkeys((r["controller"], r["saturation"]) for r in rows))
    fig, ax = plt.subplots(figsize=(10, 4.2), layout="constrained")
    width = 0.8 / len(variants)
    for j, (ctrl, sat) in enumerate(variants):
        mine = [
            next(
                r
                for r in rows
                if r["reference"] == ref
                and r["controller"] == ctrl
                and r["saturation"] == sat
            )
            for ref in refs
        ]
        x = np.arange(len(refs)) + (j - (len(variants) - 1) / 2) * width
        frac = np.array([r["converged"] for r in mine])
        # Wilson bounds can sit 1e-16 inside the estimate at 0 % or 100 %
        err = np.clip(
            [
                [r["converged"] - r["converged_low"] for r in mine],
                [r["converged_high"] - r["converged"] for r in mine],
            ],
            0.0,
            None,
        )
        ax.bar(x, frac, width, yerr=err, capsize=3, label=f"{ctrl}, saturation: {sat}")
    ax.set_xticks(np.arange(len(refs)), refs)
    ax.set_ylabel("fraction converged (Wilson 95 %)")
    ax.set_ylim(0, 1.05)
    ax.set_title(
        f"R1: convergence from {rows[0]['n']} random initial errors "
        r"($|e_x|, |e_y| \leq 1$ m, $|e_\theta| \leq \pi$), seed "
        f"{table.metadata['seed']}"
    )
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sampling(
    out: Path,
    *,
    n: int = 0,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """R4: the largest stable ``Ts/h`` against ``|omega_r| h``, theory and simulation.

    Theory: :func:`~tsfmpc.sampled.max_stable_period` for the paper's law, the
    mid-sample variant and the paper's law with ``k_omega`` in {0.8, 1.25}.
    Simulation: a bisection over ``Ts`` on the full nonlinear loop (1 cm lateral
    start on a circle; stable when it shrinks below 1 mm in 1000 samples,
    unstable when it does not or leaves 10 m). `n`, `seed` and `executor` are
    unused (deterministic).
    """
    from .sampled import SampledTaylorMPC, max_stable_period

    out.mkdir(parents=True, exist_ok=True)
    grid = np.linspace(0.0, 2.0, 9 if quick else 41)
    cases = (("plain", 1.0), ("midpoint", 1.0), ("plain", 0.8), ("plain", 1.25))
    rows: dict[str, list[Any]] = {
        "omega_h": [],
        "variant": [],
        "k_omega": [],
        "source": [],
        "bound": [],
    }

    def add(omega_h: float, variant: str, k: float, source: str, bound: float) -> None:
        for key, value in zip(rows, (omega_h, variant, k, source, bound), strict=True):
            rows[key].append(value)

    for variant, k in cases:
        if progress is not None:
            progress(f"sampling: theory, {variant}, k_omega = {k}")
        for omega_h in grid:
            add(
                float(omega_h),
                variant,
                k,
                "theory",
                max_stable_period(float(omega_h), variant, k_omega=k),
            )
    builders = {
        "plain": lambda period: TaylorMPC(h=0.5),
        "midpoint": lambda period: SampledTaylorMPC(h=0.5, period=period),
    }
    for variant, build in builders.items():
        for omega_h in (0.25, 1.0) if quick else (0.1, 0.25, 0.5, 1.0, 1.5):
            if progress is not None:
                progress(f"sampling: bisection, {variant}, |w|h = {omega_h}")
            add(
                omega_h,
                variant,
                1.0,
                "simulation",
                _bisect_stable_ratio(build, omega_h, 8 if quick else 12),
            )
    table = StudyTable(
        {key: np.asarray(values) for key, values in rows.items()},
        {"study": "sampling", "quick": quick, "h_simulation": 0.5},
    )
    table.to_csv(out / "sampling.csv")
    _sampling_figure(table, out / "sampling.png")
    sim = table["source"] == "simulation"
    lines = [
        "R4: largest stable Ts/h, linearized theory against a bisection on the "
        "nonlinear loop (h = 0.5 s, 1 cm lateral start on a circle, stable: "
        "below 1 mm after 1000 samples).",
        "",
        "| variant | \\|omega_r\\| h | theory | nonlinear bisection |",
        "|---|---|---|---|",
    ]
    for variant, omega_h, bound in zip(
        table["variant"][sim], table["omega_h"][sim], table["bound"][sim], strict=True
    ):
        theory = max_stable_period(float(omega_h), str(variant))
        lines.append(f"| {variant} | {omega_h:g} | {theory:.3f} | {bound:.3f} |")
    (out / "sampling.md").write_text("\n".join(lines) + "\n")
    return table


def _bisect_stable_ratio(
    build: Callable[[float], Any], omega_h: float, iterations: int
) -> float:
    """Largest ``Ts/h`` at which a 1 cm lateral error dies out (h = 0.5 s)."""
    h = 0.5
    ref = circle(radius=h / omega_h, speed=1.0)
    start = ref(0.0)
    q0 = start.q + 0.01 * np.array(
        [np.cos(start.q[2] + np.pi / 2), np.sin(start.q[2] + np.pi / 2), 0.0]
    )

    def stable(ratio: float) -> bool:
        # shrinking tenfold over 1000 samples: spectral radius below 0.9977, so
        # the bisection lands a little inside the true bound (slow decay near
        # it is not told apart from growth in a finite run)
        period = ratio * h
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the bound warning
            res = simulate(
                build(period),
                ref,
                q0,
                t_final=1000 * period,
                dt=period / 4,
                control_period=period,
                record_every=4,
                divergence_bound=10.0,
                ignore_errors=True,
            )
        return bool(res.success and np.abs(res.e[-1]).max() < 1e-3)

    lo, hi = 0.05, 2.5
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def _sampling_figure(table: StudyTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
    theory = table["source"] == "theory"
    for variant, k, style in (
        ("plain", 1.0, "-"),
        ("midpoint", 1.0, "-"),
        ("plain", 0.8, "--"),
        ("plain", 1.25, "--"),
    ):
        m = theory & (table["variant"] == variant) & (table["k_omega"] == k)
        name = "TaylorMPC" if variant == "plain" else "SampledTaylorMPC"
        label = name + ("" if k == 1.0 else f", k_omega = {k}")
        (line,) = ax.plot(table["omega_h"][m], table["bound"][m], style, label=label)
        sim = (table["source"] == "simulation") & (table["variant"] == variant)
        if k == 1.0:
            ax.plot(
                table["omega_h"][sim],
                table["bound"][sim],
                "o",
                color=line.get_color(),
                label=f"{name}, nonlinear bisection",
            )
    for value, text in (
        (2.0, "heading loop alone"),
        (1.0, "deadbeat / d = 1"),
        (0.618, "heading loop, d = 2"),
    ):
        ax.axhline(value, color="k", lw=0.6, ls=":")
        ax.text(2.0, value, text, ha="right", va="bottom", fontsize=7)
    ax.set_xlabel(r"$|\omega_r| h$")
    ax.set_ylabel("largest stable $T_s / h$")
    ax.set_title("R4: sampling-stability map (input held over each sample)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def noise(
    out: Path,
    *,
    n: int = 30,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """R2: tracking error against pose noise, with the heading theory overlaid.

    `n` robots (each its own noise) start on a circle (radius 5 m, 1 m/s) and
    run 40 s at 50 Hz (``quick``: 8 robots, 20 s) for each noise std ``sigma``
    (the same on x, y, theta) and each ``h``; the std of the true heading error
    after ``10 h`` is compared with ``sigma sqrt(a / (2 - a))``, ``a = Ts/h``
    (RELIABILITY N1), and the position RMSE is reported.
    """
    out.mkdir(parents=True, exist_ok=True)
    n = 8 if quick else n
    t_final = 20.0 if quick else 40.0
    period = 0.02
    ref = circle(radius=5.0, speed=1.0)
    q0 = np.repeat(ref(0.0).q[None, :], n, axis=0)
    rows: dict[str, list[Any]] = {
        "h": [],
        "sigma": [],
        "a": [],
        "heading_std": [],
        "heading_std_theory": [],
        "rmse_position": [],
        "converged": [],
    }
    for h in (0.1, 0.25, 0.5, 1.0):
        for k, sigma in enumerate((1e-3, 3e-3, 1e-2, 3e-2, 1e-1)):
            if progress is not None:
                progress(f"noise: h = {h}, sigma = {sigma}")
            res = simulate(
                TaylorMPC(h=h),
                ref,
                q0,
                t_final=t_final,
                dt=period,
                measurement_noise=sigma,
                rng=seed + 100 * k + int(10 * h),
            )
            late = res.t >= 10.0 * h
            a = period / h
            values = (
                h,
                sigma,
                a,
                float(np.std(res.e[late, :, 2])),
                sigma * math.sqrt(a / (2.0 - a)),
                float(
                    np.sqrt(np.mean(res.e[late, :, 0] ** 2 + res.e[late, :, 1] ** 2))
                ),
                True,
            )
            for key, value in zip(rows, values, strict=True):
                rows[key].append(value)
    table = StudyTable(
        {key: np.asarray(values) for key, values in rows.items()},
        {
            "study": "noise",
            "n": n,
            "seed": seed,
            "quick": quick,
            "period": period,
            "t_final": t_final,
            "reference": "circle r = 5 m, 1 m/s",
        },
    )
    table.to_csv(out / "noise.csv")
    _noise_figure(table, out / "noise.png")
    lines = [
        f"R2: {n} robots per cell on a circle (r = 5 m, 1 m/s), 50 Hz, "
        f"{t_final:g} s, seed {seed}; statistics after 10 h.",
        "",
        "| h [s] | sigma | std e_theta | theory | ratio | position RMSE [m] |",
        "|---|---|---|---|---|---|",
    ]
    for h, sigma, std, theory, rmse in zip(
        table["h"],
        table["sigma"],
        table["heading_std"],
        table["heading_std_theory"],
        table["rmse_position"],
        strict=True,
    ):
        lines.append(
            f"| {h:g} | {sigma:g} | {std:.3g} | {theory:.3g} | {std / theory:.3f} "
            f"| {rmse:.3g} |"
        )
    lines.append("")
    for h in dict.fromkeys(table["h"].tolist()):
        m = table["h"] == h
        slope = np.polyfit(
            np.log(table["sigma"][m]), np.log(table["rmse_position"][m]), 1
        )[0]
        lines.append(f"log-log slope of the position RMSE at h = {h:g} s: {slope:.3f}")
    (out / "noise.md").write_text("\n".join(lines) + "\n")
    return table


def _noise_figure(table: StudyTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_h, ax_p) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    for h in dict.fromkeys(table["h"].tolist()):
        m = table["h"] == h
        (line,) = ax_h.loglog(
            table["sigma"][m], table["heading_std"][m], "o", label=f"h = {h} s"
        )
        ax_h.loglog(
            table["sigma"][m],
            table["heading_std_theory"][m],
            "-",
            color=line.get_color(),
        )
        ax_p.loglog(
            table["sigma"][m],
            table["rmse_position"][m],
            "o-",
            color=line.get_color(),
            label=f"h = {h} s",
        )
    ax_h.set_title(r"heading error std: simulated (o), $\sigma\sqrt{a/(2-a)}$ (line)")
    ax_h.set_xlabel(r"pose noise std $\sigma$ [m, rad]")
    ax_h.set_ylabel(r"std of $e_\theta$ [rad]")
    ax_p.set_title("position RMSE (true error)")
    ax_p.set_xlabel(r"pose noise std $\sigma$ [m, rad]")
    ax_p.set_ylabel("RMSE [m]")
    for ax in (ax_h, ax_p):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def saturation(
    out: Path,
    *,
    n: int = 300,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """R9: convergence and tracking under actuator limits.

    Limits at ``ratio`` times the reference's largest ``|v_r|`` and ``|omega_r|``
    (the latter at least 0.5 rad/s; ratio in {1.1, 1.5, 2, 4, inf}), scaled or
    clipped, for TaylorMPC (h = 0.1 s)
    from `n` R1 initial errors on a circle (|omega_r| h = 0.1) and on the
    figure-eight, 200 Hz, 20 s (``quick``: 50 robots, 10 s).
    """
    out.mkdir(parents=True, exist_ok=True)
    n = 50 if quick else n
    t_final = 10.0 if quick else 20.0
    e0 = random_initial_errors(n, seed, (1.0, 1.0, math.pi))
    references = {
        "circle, omega_r h = 0.1": circle(radius=1.0, speed=1.0),
        "figure-eight": figure_eight(),
    }
    tables = []
    for ref_name, ref in references.items():
        sample = ref(np.linspace(0.0, t_final, 2001))
        v_max = float(np.abs(sample.v).max())
        w_max = max(float(np.abs(sample.omega).max()), 0.5)
        for ratio in (1.1, 1.5, 2.0, 4.0, math.inf):
            for mode in ("scale", "clip") if math.isfinite(ratio) else ("none",):
                if progress is not None:
                    progress(f"saturation: {ref_name}, {ratio}x, {mode}")
                limits = (
                    ActuatorLimits(
                        v_max=ratio * v_max, omega_max=ratio * w_max, mode=mode
                    )
                    if math.isfinite(ratio)
                    else None
                )
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", UserWarning)
                    tables.append(
                        monte_carlo(
                            TaylorMPC(h=H),
                            ref,
                            e0,
                            t_final=t_final,
                            dt=5e-3,
                            limits=limits,
                            seed=seed,
                            executor=executor,
                            labels={
                                "reference": ref_name,
                                "ratio": ratio,
                                "mode": mode,
                            },
                        )
                    )
    table = _stack(
        tables,
        {
            "study": "saturation",
            "n": n,
            "seed": seed,
            "quick": quick,
            "h": H,
            "dt": 5e-3,
            "t_final": t_final,
        },
    )
    table.to_csv(out / "saturation.csv")
    _saturation_figure(table, out / "saturation.png")
    lines = [
        f"R9: {n} robots per case (R1 initial errors), TaylorMPC h = {H} s, 200 Hz, "
        f"{t_final:g} s, seed {seed}.",
        "",
        "| reference | limit / feed-forward | mode | converged | Wilson 95 % "
        "| median tail RMSE [m] | saturated commands |",
        "|---|---|---|---|---|---|---|",
    ]
    sat = table["saturated_fraction"]
    for r in table.summary("tail_rmse_position", by=("reference", "ratio", "mode")):
        mask = (
            (table["reference"] == r["reference"])
            & (table["ratio"] == r["ratio"])
            & (table["mode"] == r["mode"])
        )
        lines.append(
            f"| {r['reference']} | {r['ratio']:g} | {r['mode']} | {r['converged']:.1%} "
            f"| [{r['converged_low']:.3f}, {r['converged_high']:.3f}] "
            f"| {r['median']:.3g} | {float(np.mean(sat[mask])):.1%} |"
        )
    (out / "saturation.md").write_text("\n".join(lines) + "\n")
    return table


def _saturation_figure(table: StudyTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table.summary("tail_rmse_position", by=("reference", "ratio", "mode"))
    fig, (ax_c, ax_s) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    for ref in dict.fromkeys(r["reference"] for r in rows):
        for mode, marker in (("scale", "o-"), ("clip", "s--")):
            mine = [r for r in rows if r["reference"] == ref and r["mode"] == mode]
            free = next(
                r for r in rows if r["reference"] == ref and r["mode"] == "none"
            )
            ratios = [r["ratio"] for r in mine] + [8.0]
            frac = [r["converged"] for r in mine] + [free["converged"]]
            ax_c.plot(ratios, frac, marker, label=f"{ref}, {mode}")
            sat = table["saturated_fraction"]
            fractions = [
                float(
                    np.mean(
                        sat[
                            (table["reference"] == ref)
                            & (table["mode"] == mode)
                            & (table["ratio"] == r["ratio"])
                        ]
                    )
                )
                for r in mine
            ]
            ax_s.plot(ratios[:-1], fractions, marker, label=f"{ref}, {mode}")
    ax_c.set_xscale("log", base=2)
    ax_s.set_xscale("log", base=2)
    ax_c.set_xlabel("limit / largest feed-forward (8 = no limit)")
    ax_c.set_ylabel("fraction converged")
    ax_s.set_xlabel("limit / largest feed-forward")
    ax_s.set_ylabel("fraction of saturated commands")
    ax_c.set_title(f"R9: convergence under actuator limits ({rows[0]['n']} robots)")
    for ax in (ax_c, ax_s):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def mismatch(
    out: Path,
    *,
    n: int = 13,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """R5: steady-state RMSE over wheel-radius and track errors, and wheel asymmetry.

    (a) A robot whose wheels have radius ``r`` and track ``l`` while the
    controller assumes ``r_hat`` and ``l_hat``: ``r / r_hat`` and ``l / l_hat`` on an
    ``n x n`` grid over [0.7, 1.3] (``quick``: 5 x 5), TaylorMPC (h = 0.1 s) at
    100 Hz from the reference's start with the paper-like pose noise (1e-3, seeded),
    RMSE over the second half of 20 s, on a circle (|omega_r| h = 0.1) and on the
    figure-eight. (b) Unequal radii
    ``(r_R - r_L) / r_hat`` in [-5 %, 5 %] (h = 0.5 s, 0.5 m/s): the drift of
    ``e_y`` on a straight line against ``v_r sin(h b / k_omega)`` (RELIABILITY
    P2) and the offset on a circle. `executor` is unused.
    """
    out.mkdir(parents=True, exist_ok=True)
    n = 5 if quick else n
    grid = np.linspace(0.7, 1.3, n)
    rows: dict[str, list[Any]] = {
        "panel": [],
        "reference": [],
        "radius_ratio": [],
        "track_ratio": [],
        "asymmetry": [],
        "value": [],
        "theory": [],
        "converged": [],
    }

    def add(*values: Any) -> None:
        for key, value in zip(rows, values, strict=True):
            rows[key].append(value)

    references = {
        "circle, omega_r h = 0.1": circle(radius=1.0, speed=1.0),
        "figure-eight": figure_eight(),
    }
    controllers: dict[str, Any] = {"TaylorMPC": TaylorMPC(h=H), "TS-FMPC": TSFMPC(h=H)}
    for (ref_name, ref), (ctrl_name, ctrl) in itertools.product(
        references.items(), controllers.items()
    ):
        if progress is not None:
            progress(f"mismatch: {ref_name}, {ctrl_name}, {n} x {n} plants")
        # every plant is one robot of a single batched run (per-robot gains);
        # equal wheels of radius r and track l: k_v = r, k_omega = r / l
        r_all, l_all = (v.ravel() for v in np.meshgrid(grid, grid, indexing="ij"))
        q0 = np.repeat(ref(0.0).q[None, :], len(r_all), axis=0)
        for rmse, r, ell in zip(
            _steady_rmse(ctrl, ref, q0, PlantMismatch(r_all, r_all / l_all), seed),
            r_all,
            l_all,
            strict=True,
        ):
            add(
                "radius-track",
                f"{ref_name}, {ctrl_name}",
                float(r),
                float(ell),
                0.0,
                rmse,
                math.nan,
                bool(np.isfinite(rmse)),
            )
    if progress is not None:
        progress("mismatch: unequal wheel radii")
    for asym in np.linspace(-0.05, 0.05, 5 if quick else 11):
        plant = PlantMismatch.from_wheels(
            0.05 * (1 - asym / 2),
            0.05 * (1 + asym / 2),
            0.3,
            nominal_radius=0.05,
            nominal_track=0.3,
        )
        b = plant.omega_per_v * 0.5
        theta = -0.5 * b / plant.k_omega
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the straight-line warning
            res = simulate(
                TaylorMPC(h=0.5),
                line(speed=0.5),
                line(speed=0.5)(0.0).q,
                t_final=40.0,
                dt=0.01,
                plant=plant,
                record_every=10,
            )
        late = res.t >= 20.0
        drift = float(np.polyfit(res.t[late], res.e[late, 1], 1)[0])
        add(
            "asymmetry",
            "straight line",
            1.0,
            1.0,
            float(asym),
            drift,
            0.5 * math.sin(theta),
            True,
        )
        ref = circle(radius=1.0, speed=0.5)
        res = simulate(
            TaylorMPC(h=0.5),
            ref,
            ref(0.0).q,
            t_final=40.0,
            dt=0.01,
            plant=plant,
            record_every=10,
        )
        add(
            "asymmetry",
            "circle, 0.5 m/s",
            1.0,
            1.0,
            float(asym),
            float(res.e[-1, 1]),
            math.nan,
            True,
        )
    table = StudyTable(
        {key: np.asarray(values) for key, values in rows.items()},
        {"study": "mismatch", "n": n, "quick": quick, "h": H, "dt": 0.01},
    )
    table.to_csv(out / "mismatch.csv")
    lines = _mismatch_figure(table, out / "mismatch.png")
    (out / "mismatch.md").write_text("\n".join(lines) + "\n")
    return table


def _steady_rmse(
    ctrl: Any, ref: Any, q0: FloatArray, plant: PlantMismatch, seed: int
) -> list[float]:
    """Position RMSE over the second half of 20 s at 100 Hz, one per robot.

    One batched run; if a robot diverges (which stops the batch) the robots are
    run one by one and the diverged ones get ``inf``.
    """
    kwargs: dict[str, Any] = {
        "t_final": 20.0,
        "dt": 0.01,
        "measurement_noise": 1e-3,
        "rng": seed,
        "record_every": 10,
        "ignore_errors": True,
    }
    res = simulate(ctrl, ref, q0, plant=plant, **kwargs)
    if res.success:
        late = res.t >= 10.0
        e = res.e[late]
        rmse = np.sqrt(np.mean(e[..., 0] ** 2 + e[..., 1] ** 2, axis=0))
        return [float(v) for v in rmse]
    if len(q0) == 1:
        return [math.inf]
    out: list[float] = []
    for i in range(len(q0)):
        gains = {
            k: float(np.asarray(v)[i]) if np.ndim(v) else float(v)
            for k, v in asdict(plant).items()
        }
        out += _steady_rmse(ctrl, ref, q0[i : i + 1], PlantMismatch(**gains), seed)
    return out


def _tolerated_box(ratios: FloatArray, ok: FloatArray) -> float:
    """Largest half-width d with every grid cell in [1 - d, 1 + d]^2 ok."""
    best = 0.0
    for d in sorted({abs(float(v) - 1.0) for v in ratios}):
        inside = (np.abs(ratios[:, None] - 1.0) <= d + 1e-12) & (
            np.abs(ratios[None, :] - 1.0) <= d + 1e-12
        )
        if np.all(ok[inside]):
            best = d
        else:
            break
    return best


def _mismatch_figure(table: StudyTable, path: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, grid_axes = plt.subplots(2, 3, figsize=(15, 8.4), layout="constrained")
    axes = grid_axes.ravel()
    axes[5].axis("off")
    lines = [
        "R5: TaylorMPC (h = 0.1 s, 100 Hz, pose noise 1e-3) with true wheel radius r "
        "and track l against the nominal ones; steady-state position RMSE (second "
        "half of 20 s).",
        "",
        "| reference, controller | nominal RMSE [m] | box with RMSE <= 2x nominal "
        "| box with RMSE <= 1 cm | worst RMSE in the grid [m] | diverged cells |",
        "|---|---|---|---|---|---|",
    ]
    panel = table["panel"] == "radius-track"
    values = table["value"][panel]
    low = float(np.log10(values[np.isfinite(values)].min()))
    high = float(np.log10(values[np.isfinite(values)].max()))
    cases = list(dict.fromkeys(table["reference"][panel].tolist()))
    for ax, ref in zip(axes[: len(cases)], cases, strict=True):
        m = panel & (table["reference"] == ref)
        r, ell = table["radius_ratio"][m], table["track_ratio"][m]
        ratios = np.unique(r)
        z = np.full((len(ratios), len(ratios)), np.nan)
        for a, b, v in zip(r, ell, table["value"][m], strict=True):
            z[np.searchsorted(ratios, a), np.searchsorted(ratios, b)] = v
        nominal = float(
            z[np.argmin(np.abs(ratios - 1.0))][np.argmin(np.abs(ratios - 1.0))]
        )
        finite = np.where(np.isfinite(z), z, np.nan)
        # one color scale for every panel, so that they compare at a glance
        image = ax.pcolormesh(
            ratios,
            ratios,
            np.log10(finite).T,
            shading="nearest",
            cmap="viridis",
            vmin=low,
            vmax=high,
        )
        diverged = ~np.isfinite(z)
        if diverged.any():
            ax.contourf(
                ratios,
                ratios,
                diverged.T.astype(float),
                levels=[0.5, 1.5],
                hatches=["//"],
                colors="none",
            )
        ok = np.isfinite(z) & (z <= 2.0 * nominal)
        ax.contour(ratios, ratios, ok.T.astype(float), levels=[0.5], colors="w")
        d = _tolerated_box(ratios, ok)
        within_cm = _tolerated_box(ratios, np.isfinite(z) & (z <= 0.01))
        ax.add_patch(Rectangle((1 - d, 1 - d), 2 * d, 2 * d, fill=False, ec="r"))
        fig.colorbar(image, ax=ax, label="log10 RMSE [m]")
        ax.set_xlabel("r / r_hat (wheel radius)")
        ax.set_ylabel("l / l_hat (track)")
        step = float(np.diff(ratios).min())

        def box_text(half: float, step: float = step) -> str:
            return f"+-{half:.0%}" if half > 0 else f"< +-{step:.0%} (grid step)"

        box = box_text(d)
        ax.set_title(f"{ref}\nwhite: RMSE = 2x nominal; red box: {box}", fontsize=9)
        lines.append(
            f"| {ref} | {nominal:.3g} | {box} | {box_text(within_cm)} "
            f"| {np.nanmax(finite):.3g} | {int(diverged.sum())} of {diverged.size} |"
        )
    ax = axes[4]
    asym = table["panel"] == "asymmetry"
    line_m = asym & (table["reference"] == "straight line")
    circle_m = asym & (table["reference"] != "straight line")
    ax.plot(
        100 * table["asymmetry"][line_m],
        1e3 * table["value"][line_m],
        "o",
        label="straight line: e_y drift [mm/s]",
    )
    ax.plot(
        100 * table["asymmetry"][line_m],
        1e3 * table["theory"][line_m],
        "-",
        label=r"theory $v_r \sin(h b / k_\omega)$",
    )
    ax.plot(
        100 * table["asymmetry"][circle_m],
        1e3 * table["value"][circle_m],
        "s--",
        label="circle: e_y offset [mm]",
    )
    ax.set_xlabel("(r_R - r_L) / r_hat [%]")
    ax.set_title("unequal wheels (h = 0.5 s, 0.5 m/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    err = np.abs(table["value"][line_m] - table["theory"][line_m])
    scale = np.abs(table["theory"][line_m]).max()
    lines += [
        "",
        "Unequal wheel radii, straight line: e_y drift against "
        f"v_r sin(h b / k_omega); largest difference {err.max():.2g} m/s "
        f"({err.max() / scale:.1%} of the largest drift).",
    ]
    return lines


STUDIES: dict[str, Callable[..., StudyTable]] = {
    "basin": basin,
    "sampling": sampling,
    "noise": noise,
    "saturation": saturation,
    "mismatch": mismatch,
}
