"""``tsfmpc study sampling``: the sampling-stability map, theory and simulation."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import SampledTaylorMPC, TaylorMPC, max_stable_ratio
from ..montecarlo import StudyTable
from ..references import circle
from ._report import Rows, Runs, quiet, write_report

__all__ = ["sampling"]

#: the variants of the law and their mid-sample passes
PASSES = {"plain": 0, "midpoint": 1}


def sampling(
    out: Path,
    *,
    n: int = 0,
    seed: int = 2022,
    quick: bool = False,
    executor: Executor | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyTable:
    """Map the largest stable ``Ts/h`` against ``|omega_r| h``, theory and loop.

    Theory: :func:`~tsfmpc.max_stable_ratio` for the paper's law, the
    mid-sample variant and the paper's law with ``k_omega`` in {0.8, 1.25}.
    Simulation: a bisection over ``Ts`` on the full nonlinear loop (1 cm lateral
    start on a circle; stable when it shrinks below 1 mm in 1000 samples,
    unstable when it does not or leaves 10 m).

    Parameters
    ----------
    out : Path
        Folder for ``sampling.csv``, ``.json``, ``.md`` and ``.png``.
    n : int, optional
        Unused (deterministic).
    seed : int, optional
        Unused (deterministic).
    quick : bool, optional
        A smoke run: 9 theory points and 2 bisections of 8 steps per variant
        (else 41, and 5 of 12).
    executor : concurrent.futures.Executor, optional
        Unused (the bisections are sequential).
    progress : callable, optional
        Called with a message per variant and bisection.

    Returns
    -------
    StudyTable
        Columns ``omega_h``, ``variant``, ``k_omega``, ``source`` (``theory``
        or ``simulation``) and ``bound`` (the largest stable ``Ts/h``).
    """
    out.mkdir(parents=True, exist_ok=True)
    runs = Runs(out, "sampling")  # an interrupted study resumes its finished runs
    say = progress or quiet
    grid = np.linspace(0.0, 2.0, 9 if quick else 41)
    cases = (("plain", 1.0), ("midpoint", 1.0), ("plain", 0.8), ("plain", 1.25))
    rows = Rows("omega_h", "variant", "k_omega", "source", "bound")
    for variant, k in cases:
        say(f"sampling: theory, {variant}, k_omega = {k}")
        for omega_h in grid:
            rows.add(
                omega_h=float(omega_h),
                variant=variant,
                k_omega=k,
                source="theory",
                bound=max_stable_ratio(
                    float(omega_h), passes=PASSES[variant], k_omega=k
                ),
            )
    builders = {
        "plain": lambda period: TaylorMPC(h=0.5),
        "midpoint": lambda period: SampledTaylorMPC(h=0.5, period=period),
    }
    for variant, build in builders.items():
        for omega_h in (0.25, 1.0) if quick else (0.1, 0.25, 0.5, 1.0, 1.5):
            say(f"sampling: bisection, {variant}, |w|h = {omega_h}")
            rows.add(
                omega_h=omega_h,
                variant=variant,
                k_omega=1.0,
                source="simulation",
                bound=_bisect_stable_ratio(build, omega_h, 8 if quick else 12, runs),
            )
    table = rows.table({"study": "sampling", "quick": quick, "h_simulation": 0.5})
    from ..plotting.studies import plot_sampling  # matplotlib only to draw

    write_report(out, "sampling", table, _markdown(table), plot_sampling(table))
    return table


def _bisect_stable_ratio(
    build: Callable[[float], Any], omega_h: float, iterations: int, runs: Runs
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
            res = runs.simulate(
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
        return bool(res.all_succeeded and np.abs(res.e[-1]).max() < 1e-3)

    lo, hi = 0.05, 2.5
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def _markdown(table: StudyTable) -> list[str]:
    sim = table["source"] == "simulation"
    lines = [
        "Largest stable Ts/h, linearized theory against a bisection on the "
        "nonlinear loop (h = 0.5 s, 1 cm lateral start on a circle, stable: "
        "below 1 mm after 1000 samples).",
        "",
        "| variant | \\|omega_r\\| h | theory | nonlinear bisection |",
        "|---|---|---|---|",
    ]
    for variant, omega_h, bound in zip(
        table["variant"][sim], table["omega_h"][sim], table["bound"][sim], strict=True
    ):
        theory = max_stable_ratio(float(omega_h), passes=PASSES[str(variant)])
        lines.append(f"| {variant} | {omega_h:g} | {theory:.3f} | {bound:.3f} |")
    return lines
