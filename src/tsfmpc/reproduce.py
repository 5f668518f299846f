"""Regenerate the paper's maneuvers: figures, RMSE table and a summary.

Called by ``tsfmpc reproduce``. Every number written comes from a simulation
run here; the metadata (library version, parameters, seed) goes beside it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .compensator import TSFMPC
from .metrics import summarize
from .simulate import SimulationResult, simulate
from .trajectories import ReferenceTrajectory, figure_eight, limacon
from .tsmpc import TaylorMPC

__all__ = ["MANEUVERS", "Maneuver", "reproduce"]

#: White noise on the measured pose (m, m, rad), per control sample: the paper
#: adds "white noise to the state variables" without a level; this one is ours.
NOISE_STD = (1e-3, 1e-3, 1e-3)
SEED = 2022
RMSE_DEFINITION = (
    "RMSE of the true position error sqrt(e_x^2 + e_y^2) over every simulation "
    "step with t >= t_steady (maneuver 1: 10 s, maneuver 2: 50 s; halved with --quick)"
)


@dataclass(frozen=True)
class Maneuver:
    """One of the paper's maneuvers with its initial pose and time windows."""

    name: str
    reference: Callable[[], ReferenceTrajectory]
    q0: tuple[float, float, float]
    t_final: float
    t_steady: float  # RMSE window start: after the transient
    figures: tuple[int, int, int]


MANEUVERS = (
    Maneuver("maneuver1", figure_eight, (0.0, 2.0, math.pi / 4), 20.0, 10.0, (4, 5, 6)),
    Maneuver("maneuver2", limacon, (-20.0, -5.0, math.pi / 3), 80.0, 50.0, (8, 9, 10)),
)

PAPER_TABLE1 = {
    "maneuver1": {"proposed": 0.0011, "[25]": 0.0018, "[27]": 0.0025},
    "maneuver2": {"proposed": 0.0096, "[25]": 0.0108, "[27]": 0.0110},
}


def reproduce(
    out: Path,
    *,
    quick: bool = False,
    h: float = 0.1,
    dt: float = 1e-3,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the maneuvers, save figures and tables in `out`, return the summary.

    Parameters
    ----------
    out : Path
        Output folder (created).
    quick : bool, optional
        Shorter runs and a coarser step, for smoke tests.
    h : float, optional
        Prediction time in s.
    dt : float, optional
        Integration and control step in s.
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    dict
        The table rows and the metadata written to ``table1.json``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import plotting

    say = progress or (lambda message: None)
    out.mkdir(parents=True, exist_ok=True)
    if quick:
        dt = 1e-2
    rows: list[dict[str, Any]] = []
    files: list[str] = []
    for m in MANEUVERS:
        ref = m.reference()
        t_final = m.t_final / (2 if quick else 1)
        t_steady = m.t_steady / (2 if quick else 1)
        results: dict[str, SimulationResult] = {}
        for label, ctrl in (("TaylorMPC", TaylorMPC(h=h)), ("TS-FMPC", TSFMPC(h=h))):
            say(f"{m.name}: {label}")
            res = simulate(
                ctrl,
                ref,
                m.q0,
                t_final=t_final,
                dt=dt,
                measurement_noise=NOISE_STD,
                rng=SEED,
            )
            results[label] = res
            metrics = summarize(res, t_start=t_steady)
            rows.append(
                {
                    "maneuver": m.name,
                    "controller": label,
                    "rmse_position_m": float(metrics.rmse_position),
                    "rmse_e_x_m": float(metrics.rmse_e[0]),
                    "rmse_e_y_m": float(metrics.rmse_e[1]),
                    "rmse_e_theta_rad": float(metrics.rmse_e[2]),
                    "paper_proposed": PAPER_TABLE1[m.name]["proposed"],
                }
            )
        main = results["TS-FMPC"]
        f_pos, f_path, f_err = m.figures
        axes = plotting.plot_positions(main)
        axes[0].set_title(f"Fig. {f_pos}: {m.name}, positions (TS-FMPC, h = {h} s)")
        files.append(
            _save(axes[0].figure, out / f"fig{f_pos}_{m.name}_positions.png", plt)
        )
        ax = plotting.plot_path(main)
        ax.set_title(f"Fig. {f_path}: {m.name}, path")
        files.append(_save(ax.figure, out / f"fig{f_path}_{m.name}_path.png", plt))
        axes = plotting.plot_errors(main)
        axes[0].set_title(f"Fig. {f_err}: {m.name}, tracking errors")
        files.append(
            _save(axes[0].figure, out / f"fig{f_err}_{m.name}_errors.png", plt)
        )
        say(f"{m.name}: h sweep")
        files.append(_h_sweep(m, ref, out, dt, t_final, plt))
    table = {
        "rows": rows,
        "metadata": {
            "version": __version__,
            "h": h,
            "dt": dt,
            "control_period": dt,
            "measurement_noise_std": list(NOISE_STD),
            "seed": SEED,
            "quick": quick,
            "rmse": "RMSE of the true position error sqrt(e_x^2 + e_y^2) over every "
            "simulation step with t >= t_steady (maneuver 1: 10 s, maneuver 2: "
            "50 s; halved with --quick)",
        },
    }
    (out / "table1.json").write_text(json.dumps(table, indent=2))
    md = [
        "| maneuver | controller | RMSE position [m] | paper (proposed) [m] |",
        "|---|---|---|---|",
    ]
    md += [
        f"| {r['maneuver']} | {r['controller']} | {r['rmse_position_m']:.3g} | "
        f"{r['paper_proposed']} |"
        for r in rows
    ]
    (out / "table1.md").write_text("\n".join(md) + "\n")
    summary = [
        "# tsfmpc reproduction",
        "",
        f"tsfmpc {__version__}; h = {h} s, "
        f"dt = control period = {dt} s, pose noise std {NOISE_STD}, seed {SEED}.",
        "",
        RMSE_DEFINITION + ".",
        "",
        *md,
        "",
        "## Figures",
        "",
    ]
    summary += [f"![{f}]({f})" for f in files]
    (out / "summary.md").write_text("\n".join(summary) + "\n")
    return table


def _h_sweep(
    m: Maneuver,
    ref: ReferenceTrajectory,
    out: Path,
    dt: float,
    t_final: float,
    plt: Any,
) -> str:
    """Fig. 7 (or its maneuver-2 twin): e_theta and control effort against h."""
    fig, (ax_e, ax_u) = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
    t_show = min(t_final, 5.0)
    for h in (0.05, 0.1, 0.2, 0.5):
        res = simulate(TaylorMPC(h=h), ref, m.q0, t_final=t_show, dt=dt)
        ax_e.plot(res.t, res.e[:, 2], label=f"h = {h} s")
        ax_u.plot(res.t[:-1], np.hypot(res.u[:, 0], res.u[:, 1]), label=f"h = {h} s")
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel(r"$e_\theta$ [rad]")
    ax_u.set_xlabel("t [s]")
    ax_u.set_ylabel(r"$|u| = \sqrt{v^2 + \omega^2}$")
    ax_u.set_yscale("log")
    for ax in (ax_e, ax_u):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"{m.name}: heading error and control effort for several h")
    name = f"fig{7 if m.name == 'maneuver1' else 11}_{m.name}_h_sweep.png"
    return _save(fig, out / name, plt)


def _save(fig: Any, path: Path, plt: Any) -> str:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name
