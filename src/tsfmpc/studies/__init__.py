"""The robustness studies behind ``tsfmpc study NAME`` (docs/robustness.md).

One module per study holds its computation and its Markdown summary; each
study runs its grid (through :func:`~tsfmpc.montecarlo.monte_carlo` where it
samples initial errors), writes ``NAME.csv`` with its JSON metadata, the figure
``NAME.png`` (drawn by :mod:`tsfmpc.plotting.studies`) and the summary
``NAME.md`` into its output folder, and returns the table. :data:`STUDIES` is
the registry the command line reads.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from ..montecarlo import StudyTable
from .basin import basin
from .compare import compare
from .mismatch import mismatch
from .nav2 import nav2
from .noise import noise
from .path_table import path_table
from .physics import physics
from .sampling import sampling
from .saturation import saturation

__all__ = [
    "STUDIES",
    "Study",
    "StudyFunction",
    "basin",
    "compare",
    "mismatch",
    "nav2",
    "noise",
    "path_table",
    "physics",
    "sampling",
    "saturation",
]


class StudyFunction(Protocol):
    """The signature every study shares (see :func:`basin`)."""

    def __call__(
        self,
        out: Path,
        *,
        n: int = ...,
        seed: int = ...,
        quick: bool = ...,
        executor: Executor | None = ...,
        progress: Callable[[str], None] | None = ...,
    ) -> StudyTable:
        """Run the study, write its files into `out` and return its table."""
        ...


@dataclass(frozen=True)
class Study:
    """A study of ``tsfmpc study NAME``: its function and a one-line description.

    Parameters
    ----------
    run : StudyFunction
        The study.
    description : str
        What it measures, for the command line's help.
    uses : frozenset of str, optional
        Which of ``n``, ``seed`` and ``executor`` the study uses (the others
        are accepted by its signature and ignored; the command line refuses
        their flags).
    """

    run: StudyFunction
    description: str
    uses: frozenset[str] = frozenset({"n", "seed", "executor"})


#: The studies by the name the command line takes.
STUDIES: dict[str, Study] = {
    "basin": Study(basin, "convergence from random initial errors"),
    "sampling": Study(
        sampling,
        "largest stable sample period, theory and loop",
        uses=frozenset(),  # deterministic, sequential bisections
    ),
    "noise": Study(
        noise,
        "tracking error against pose noise",
        uses=frozenset({"n", "seed"}),  # one batched run per cell
    ),
    "saturation": Study(saturation, "convergence under actuator limits"),
    "mismatch": Study(
        mismatch,
        "wheel-radius, track and wheel-asymmetry errors",
        uses=frozenset({"n", "seed"}),  # one batched run per case
    ),
    "compare": Study(compare, "every controller (NMPC too) on the same scenarios"),
    "paths": Study(
        path_table,
        "every controller on the paths a small robot drives (20 and 50 Hz)",
        uses=frozenset({"n", "seed"}),  # one batched run per cell
    ),
    "physics": Study(
        physics, "every controller on MuJoCo robots (the mujoco and nmpc extras)"
    ),
    "nav2": Study(
        nav2,
        "Nav2's RPP and MPPI with the trackers on Nav2's hard paths, on the path",
        uses=frozenset({"n", "seed", "executor"}),
    ),
}
